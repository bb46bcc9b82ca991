# One-shot schema migration (alembic upgrade head); re-run it (delete and apply) after an upgrade.
apiVersion: batch/v1
kind: Job
metadata:
  name: cadforge-migrations
spec:
  backoffLimit: 10
  template:
    metadata:
      labels:
        app.kubernetes.io/name: cadforge-migrations
    spec:
      restartPolicy: OnFailure
      containers:
        - name: migrations
          image: cadforge
          command: ["alembic", "upgrade", "head"]
          envFrom:
            - configMapRef: {name: cadforge-config}
            - secretRef: {name: cadforge-secrets}
          resources:
            requests: {cpu: 100m, memory: 256Mi}
            limits: {cpu: 500m, memory: 512Mi}
