# The service with its releases in object storage, no shared volume (kubectl apply -k deploy/overlays/object-storage/):
# workers stage each sample on their own emptyDir and upload it under its final key of the bucket (metadata.json
# last); the scheduler's reconciler, the packager and the API read and write the bucket. The ReadWriteMany volume
# of the base (pvc.yaml) is not created and no pod mounts it. Set CADFORGE_STORAGE and AWS_ENDPOINT_URL in
# storage-config.yaml and the keys in storage-secret.yaml (S3, MinIO, SeaweedFS, GCS through its S3 API).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - ../../base
patches:
  - path: storage-config.yaml
  - path: storage-secret.yaml
  - path: no-releases-volume.yaml
  - target: {kind: Deployment, name: cadforge-worker}
    path: worker-work-dir.yaml
  - target: {kind: Deployment, name: "cadforge-(api|scheduler|packager)"}
    path: no-shared-mount.yaml
