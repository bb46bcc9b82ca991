# Kubernetes manifests of the cadforge service (kubectl apply -k deploy/): the base, with the releases on a
# ReadWriteMany volume (base/pvc.yaml). Releases in object storage instead, no shared volume:
# kubectl apply -k deploy/overlays/object-storage/.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - base
