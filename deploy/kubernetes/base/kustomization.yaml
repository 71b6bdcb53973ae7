# gta1 replicas as plain Kubernetes objects: `kubectl apply -k deploy/kubernetes/overlays/cpu` (or gpu).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
- pairs:
    app.kubernetes.io/name: gta1
  includeSelectors: true
resources:
- deployment.yaml
- service.yaml
- networkpolicy.yaml
generatorOptions:
  annotations:
    checkov.io/skip1: CKV_K8S_21=The namespace is the operator's choice (kubectl apply -n NAME, or namespace in an overlay); a base does not fix it
configMapGenerator:
- name: gta1-config
  literals:
  # The checkpoint (a hub id, downloaded into the HF cache volume, or a path) and its profile.
  - GTA1_MODEL=HelloKKMe/GTA1-7B
  - GTA1_PROFILE=gta1-7b
  # SIGTERM -> /health 503 at once, serve 10 s more (the picker and kube-proxy drop the pod), then finish
  # the requests in flight within the request timeout. terminationGracePeriodSeconds covers all three.
  - GTA1_DRAIN_DELAY=10
  # 600 s: a full-depth 1080p call on CPU cores takes minutes (the 2-of-28-layer benchmark alone is 132.6 s
  # on 2 Zen 3 cores, docs/performance.md); the GPU overlay sets 120 s. terminationGracePeriodSeconds covers it.
  - GTA1_REQUEST_TIMEOUT=600
  # The endpoint picker scrapes /metrics every 50 ms without credentials.
  - GTA1_PUBLIC_METRICS=true
  # Requests arrive through the gateway with its host name; the API key guards the API. Put your gateway's
  # host name here instead of * to keep the DNS-rebinding guard.
  - GTA1_ALLOWED_HOSTS=*
  - GTA1_LOG_JSON=true
  # Listen on the pod's interfaces (gta1's own default is loopback only); the NetworkPolicy and the API key
  # decide who gets in.
  - GTA1_HOST=0.0.0.0
