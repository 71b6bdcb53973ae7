apiVersion: apps/v1
kind: Deployment
metadata:
  name: gta1
  # The checks of checkov (run in CI by tests/deploy.rs) that these manifests do not follow, and why.
  annotations:
    checkov.io/skip1: CKV_K8S_43=The image is built by the operator (deploy/build-image.sh); pin its digest in your overlay's images entry once it is pushed
    checkov.io/skip2: CKV_K8S_15=The image tag is a version (immutable); Always would make every restart depend on the registry
    checkov.io/skip3: CKV_K8S_35=gta1 reads its keys from GTA1_API_KEY (several keys comma-separated); it never logs or echoes the variable
    checkov.io/skip4: CKV_K8S_21=The namespace is the operator's choice (kubectl apply -n NAME, or namespace in an overlay); a base does not fix it
spec:
  replicas: 3
  # A new pod is Ready (model loaded and warmed up) before an old one is drained.
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
  template:
    metadata:
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8000"
        prometheus.io/path: /metrics
    spec:
      # preStop 3 s + drain delay 10 s + request timeout 600 s, and margin (tests/deploy.rs checks the sum;
      # the GPU overlay sets 140 for its 120 s timeout).
      terminationGracePeriodSeconds: 620
      # gta1 never calls the Kubernetes API: no service-account token in the pod.
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
      - name: gta1
        image: gta1:0.1.0
        imagePullPolicy: IfNotPresent
        ports:
        - name: http
          containerPort: 8000
          protocol: TCP
        envFrom:
        - configMapRef:
            name: gta1-config
        env:
        # kubectl create secret generic gta1-api-key --from-literal=key=$(openssl rand -hex 24)
        - name: GTA1_API_KEY
          valueFrom:
            secretKeyRef:
              name: gta1-api-key
              key: key
        # The downloads may need a token for gated repositories (optional).
        - name: HF_TOKEN
          valueFrom:
            secretKeyRef:
              name: gta1-hf-token
              key: token
              optional: true
        # Liveness is answered from the first second, while the model downloads and loads.
        livenessProbe:
          httpGet:
            path: /live
            port: http
          periodSeconds: 10
          timeoutSeconds: 5
          failureThreshold: 3
        # Download + load + warm-up: up to 30 minutes before the pod is given up on.
        startupProbe:
          httpGet:
            path: /health
            port: http
          periodSeconds: 5
          timeoutSeconds: 5
          failureThreshold: 360
        # Ready only when warmed up and not draining: the picker and the Service route to Ready pods only.
        readinessProbe:
          httpGet:
            path: /health
            port: http
          periodSeconds: 2
          timeoutSeconds: 2
          failureThreshold: 1
          successThreshold: 1
        lifecycle:
          # Endpoint removal races the SIGTERM: give the endpoints controller a moment before gta1 drains.
          preStop:
            sleep:
              seconds: 3
        resources:
          requests:
            cpu: "2"
            memory: 20Gi
          limits:
            memory: 24Gi
        securityContext:
          allowPrivilegeEscalation: false
          readOnlyRootFilesystem: true
          capabilities:
            drop: ["ALL"]
        volumeMounts:
        - name: hf-cache
          mountPath: /data/hf
        - name: tmp
          mountPath: /tmp
      volumes:
      # The Hugging Face cache (HF_HOME=/data/hf in the image). An emptyDir downloads the model once per
      # pod; replace it with a ReadWriteMany PersistentVolumeClaim to download once per cluster.
      - name: hf-cache
        emptyDir:
          sizeLimit: 40Gi
      - name: tmp
        emptyDir:
          sizeLimit: 1Gi
