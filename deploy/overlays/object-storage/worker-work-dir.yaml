# Workers mount no shared volume: the releases volume gives way to a local emptyDir for staging (CADFORGE_WORK_DIR).
- op: replace
  path: /spec/template/spec/volumes
  value:
    - name: work
      emptyDir: {sizeLimit: 20Gi}
- op: replace
  path: /spec/template/spec/containers/0/volumeMounts
  value:
    - name: work
      mountPath: /work
