# gta1 on CPU nodes: one replica per 8 cores. GTA1-7B with bf16 weights peaks at 17.0 GiB with all 28 layers,
# 7.9 GiB with GTA1_QUANTIZE=int8 (docs/performance.md); f32 weights alone are 31 GiB and do not fit the 24 GiB
# limit (gta1 checks at start and refuses with the size needed). The request timeout is the base's 600 s: a
# full-depth 1080p call takes minutes on a few cores (docs/performance.md).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
- ../../base
images:
- name: gta1
  newName: gta1
  newTag: 0.1.0
configMapGenerator:
- name: gta1-config
  behavior: merge
  literals:
  - GTA1_DEVICE=cpu
patches:
- target:
    kind: Deployment
    name: gta1
  patch: |-
    - op: replace
      path: /spec/template/spec/containers/0/resources
      value:
        requests:
          cpu: "8"
          memory: 20Gi
        limits:
          cpu: "8"
          memory: 24Gi
