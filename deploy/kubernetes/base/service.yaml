apiVersion: v1
kind: Service
metadata:
  name: gta1
  annotations:
    checkov.io/skip1: CKV_K8S_21=The namespace is the operator's choice (kubectl apply -n NAME, or namespace in an overlay); a base does not fix it
spec:
  type: ClusterIP
  ports:
  - name: http
    port: 8000
    targetPort: http
    protocol: TCP
