apiVersion: v1
kind: Service
metadata:
  name: gta1
spec:
  type: ClusterIP
  ports:
  - name: http
    port: 8000
    targetPort: http
    protocol: TCP
