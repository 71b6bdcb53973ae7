# The llm-d router (endpoint picker) for gta1, for its Helm chart llm-d-router-gateway
# (github.com/llm-d/llm-d-router, config/charts/llm-d-router-gateway):
#
#   helm install gta1 <chart> -f deploy/llm-d/values.yaml      # the release name makes the Service gta1-epp
#
# The InferencePool and the HTTPRoute are the plain objects of deploy/kubernetes/gateway (not the chart's).
router:
  modelServers:
    # gta1 exports vLLM's metric names (vllm:num_requests_waiting, vllm:num_requests_running,
    # vllm:kv_cache_usage_perc, vllm:cache_config_info), so the picker reads it as a vLLM server.
    type: vllm
    protocol: http
    targetPorts:
    - number: 8000
    matchLabels:
      app.kubernetes.io/name: gta1
  inferencePool:
    create: false
  epp:
    replicas: 1
    metricsDataSource:
      scheme: http
      path: /metrics
    # The default plugins: queue depth, KV usage, prefix affinity (the image_url strings: byte-identical
    # screenshots go to one pod) and session affinity on x-session-id. See docs/deploy.md.
    pluginsConfigFile: default-plugins.yaml
httpRoute:
  create: false
provider:
  name: none
