# The release storage, mounted read-write on every worker, the packager, the scheduler and the API.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: cadforge-releases
spec:
  accessModes:
    - ReadWriteMany
  # storageClassName: nfs-client   # an RWX-capable class of your cluster
  resources:
    requests:
      storage: 500Gi
