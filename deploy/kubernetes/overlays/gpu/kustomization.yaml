# gta1 on NVIDIA GPU nodes: one GPU per replica (GTA1-7B in bf16 needs ~17 GiB of GPU memory). The image is
# built with `--features cuda` (deploy/Dockerfile.cuda); the NVIDIA device plugin provides nvidia.com/gpu.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
- ../../base
images:
- name: gta1
  newName: gta1
  newTag: 0.1.0-cuda
configMapGenerator:
- name: gta1-config
  behavior: merge
  literals:
  - GTA1_DEVICE=cuda
  # A GPU answers in seconds: a shorter timeout frees a stuck request sooner.
  - GTA1_REQUEST_TIMEOUT=120
patches:
- target:
    kind: Deployment
    name: gta1
  patch: |-
    - op: replace
      path: /spec/template/spec/containers/0/resources
      value:
        requests:
          cpu: "4"
          memory: 24Gi
          nvidia.com/gpu: "1"
        limits:
          cpu: "8"
          memory: 32Gi
          nvidia.com/gpu: "1"
    - op: replace
      path: /spec/template/spec/terminationGracePeriodSeconds
      value: 140
    - op: add
      path: /spec/template/spec/tolerations
      value:
      - key: nvidia.com/gpu
        operator: Exists
        effect: NoSchedule
