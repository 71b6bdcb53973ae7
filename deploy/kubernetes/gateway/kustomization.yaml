# The InferencePool of the gta1 pods and the HTTPRoute that sends the gateway's traffic to it. The endpoint
# picker it names (gta1-epp) is the llm-d router installed with deploy/llm-d/values.yaml.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
- inferencepool.yaml
- httproute.yaml
