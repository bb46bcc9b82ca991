# Celery workers, one pool process each (scale out with pods); KEDA sets the replica count from
# the length of the Redis list (worker-scaledobject.yaml). A pod stopped by a scale-in finishes
# its running task (warm shutdown) within the grace period, which exceeds the hard time limit.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: cadforge-worker
spec:
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: cadforge-worker
  template:
    metadata:
      labels:
        app.kubernetes.io/name: cadforge-worker
    spec:
      terminationGracePeriodSeconds: 700
      containers:
        - name: worker
          image: cadforge
          command: ["cadforge", "worker", "--concurrency", "1", "--hostname", "worker@$(POD_NAME)"]
          env:
            - name: POD_NAME
              valueFrom: {fieldRef: {fieldPath: metadata.name}}
          envFrom:
            - configMapRef: {name: cadforge-config}
            - secretRef: {name: cadforge-secrets}
          livenessProbe:
            exec: {command: ["sh", "-c", "celery -A services.worker.app inspect ping --destination worker@$POD_NAME --timeout 20"]}
            initialDelaySeconds: 60
            periodSeconds: 120
            timeoutSeconds: 40
            failureThreshold: 3
          resources:
            requests: {cpu: "1", memory: 2Gi}
            limits: {cpu: "2", memory: 5Gi}
          volumeMounts:
            - name: releases
              mountPath: /data/releases
      volumes:
        - name: releases
          persistentVolumeClaim: {claimName: cadforge-releases}
