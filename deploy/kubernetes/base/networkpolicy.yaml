# Only the gateway, the endpoint picker and the metrics scraper reach the gta1 pods, on port 8000: give
# their pods the label `gta1.io/access: "true"` (any namespace). The kubelet's probes come from the node
# and are not affected. Pod-to-pod traffic from anything else is dropped, so a compromised workload in the
# cluster cannot call the model or read /metrics directly. Egress stays open: the pods download the
# checkpoint from the Hugging Face hub (or a mirror) on their first start.
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: gta1
  annotations:
    checkov.io/skip1: CKV_K8S_21=The namespace is the operator's choice (kubectl apply -n NAME, or namespace in an overlay); a base does not fix it
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: gta1
  policyTypes: ["Ingress"]
  ingress:
  - from:
    - namespaceSelector: {}
      # matchExpressions, not matchLabels: kustomize's `labels` (base/kustomization.yaml) adds the app label
      # to every matchLabels of a NetworkPolicy, which would admit only gta1's own pods.
      podSelector:
        matchExpressions:
        - { key: gta1.io/access, operator: In, values: ["true"] }
    ports:
    - { port: 8000, protocol: TCP }
