# kubectl apply -k docker/k8s   (NOT applied to a cluster here: see docs/deployment.md)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - statefulset.yaml
  - proxy.yaml
