# gta1 on CPU nodes: one replica per 8 cores (GTA1-7B in f32 or bf16 needs ~20 GiB).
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
