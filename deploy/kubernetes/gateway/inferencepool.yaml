apiVersion: inference.networking.k8s.io/v1
kind: InferencePool
metadata:
  name: gta1
spec:
  # The pods of deploy/kubernetes/base (its common label).
  selector:
    matchLabels:
      app.kubernetes.io/name: gta1
  targetPorts:
  - number: 8000
  appProtocol: http
  endpointPickerRef:
    # `helm install gta1 ...` names the picker's Service gta1-epp.
    name: gta1-epp
    port:
      number: 9002
    # If the picker is down, the gateway still routes (to any pod) instead of failing every request.
    failureMode: FailOpen
