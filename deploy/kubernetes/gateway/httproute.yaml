apiVersion: gateway.networking.k8s.io/v1
kind: HTTPRoute
metadata:
  name: gta1
spec:
  # The cluster's inference Gateway (Envoy Gateway, kgateway, Istio, GKE), created by its operator.
  parentRefs:
  - group: gateway.networking.k8s.io
    kind: Gateway
    name: inference-gateway
  rules:
  - matches:
    - path:
        type: PathPrefix
        value: /
    backendRefs:
    - group: inference.networking.k8s.io
      kind: InferencePool
      name: gta1
    timeouts:
      # Above gta1's GTA1_REQUEST_TIMEOUT (600 s on CPU, 120 s on GPU), so gta1 answers its own 504 first.
      request: 630s
