# Two schedulers are safe (advisory and row locks): one keeps dispatching while the other restarts.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: cadforge-scheduler
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: cadforge-scheduler
  template:
    metadata:
      labels:
        app.kubernetes.io/name: cadforge-scheduler
    spec:
      containers:
        - name: scheduler
          image: cadforge
          command: ["cadforge", "scheduler"]
          envFrom:
            - configMapRef: {name: cadforge-config}
            - secretRef: {name: cadforge-secrets}
          livenessProbe:
            exec: {command: ["python", "-m", "services.health", "scheduler", "--max-age", "120"]}
            initialDelaySeconds: 30
            periodSeconds: 30
          resources:
            requests: {cpu: 250m, memory: 512Mi}
            limits: {cpu: "1", memory: 1Gi}
          volumeMounts:
            - name: releases
              mountPath: /data/releases
      volumes:
        - name: releases
          persistentVolumeClaim: {claimName: cadforge-releases}
