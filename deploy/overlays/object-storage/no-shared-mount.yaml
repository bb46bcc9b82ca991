# The API, the scheduler and the packager read and write the bucket: no volume.
- op: remove
  path: /spec/template/spec/containers/0/volumeMounts
- op: remove
  path: /spec/template/spec/volumes
