# No ReadWriteMany volume: nothing mounts it.
$patch: delete
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: cadforge-releases
