# Kubernetes manifests of the cadforge service (kubectl apply -k deploy/, which is this folder).
# Workers scale on the Redis list of the queue with KEDA (keda.sh must be installed in the cluster);
# the releases volume is ReadWriteMany (set storageClassName in pvc.yaml to an RWX class: NFS, CephFS, EFS...).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: cadforge
labels:
  - pairs:
      app.kubernetes.io/part-of: cadforge
    includeSelectors: false
resources:
  - namespace.yaml
  - configmap.yaml
  - secret.yaml
  - pvc.yaml
  - postgres.yaml
  - redis.yaml
  - migrations-job.yaml
  - api.yaml
  - scheduler.yaml
  - worker.yaml
  - packager.yaml
  - worker-scaledobject.yaml
images:
  - name: cadforge
    newName: cadforge
    newTag: latest
