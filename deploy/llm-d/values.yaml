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
    # The chart's default scorers (queue depth, KV usage, prefix affinity) plus session affinity on
    # x-session-id: GTA1's agent sends its instruction before the screenshot, so the prompt prefix that
    # identifies a screenshot starts after text that differs per request; the session id keeps one
    # screenshot's requests on one pod. See docs/deploy.md.
    pluginsConfigFile: gta1-plugins.yaml
    pluginsCustomConfig:
      gta1-plugins.yaml: |
        apiVersion: llm-d.ai/v1alpha1
        kind: EndpointPickerConfig
        plugins:
        - type: queue-scorer
        - type: kv-cache-utilization-scorer
        - type: prefix-cache-scorer
        - type: session-affinity-scorer
          parameters:
            strategy: session_id
            sessionIdConfig:
              sources:
              - header: x-session-id
              evictionTtlSeconds: 300
        - type: metrics-data-source
          parameters:
            scheme: http
            path: /metrics
        - type: core-metrics-extractor
        schedulingProfiles:
        - name: default
          plugins:
          - pluginRef: session-affinity-scorer
            weight: 5
          - pluginRef: prefix-cache-scorer
            weight: 3
          - pluginRef: queue-scorer
            weight: 2
          - pluginRef: kv-cache-utilization-scorer
            weight: 2
httpRoute:
  create: false
provider:
  name: none
