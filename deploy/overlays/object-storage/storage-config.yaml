# The bucket (an fsspec URL) and its endpoint; workers stage on their emptyDir (worker-work-dir.yaml).
apiVersion: v1
kind: ConfigMap
metadata:
  name: cadforge-config
data:
  CADFORGE_STORAGE: s3://cadforge-releases/releases
  CADFORGE_WORK_DIR: /work
  AWS_ENDPOINT_URL: http://seaweedfs-s3.storage.svc:8333
  AWS_REGION: us-east-1
