apiVersion: apps/v1
kind: Deployment
metadata:
  name: cadforge-packager
spec:
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: cadforge-packager
  template:
    metadata:
      labels:
        app.kubernetes.io/name: cadforge-packager
    spec:
      containers:
        - name: packager
          image: cadforge
          command: ["cadforge", "packager"]
          env:
            - name: CADFORGE_PACKAGER_THREADS
              value: "4"
          envFrom:
            - configMapRef: {name: cadforge-config}
            - secretRef: {name: cadforge-secrets}
          livenessProbe:
            exec: {command: ["python", "-m", "services.health", "packager", "--max-age", "120"]}
            initialDelaySeconds: 30
            periodSeconds: 30
          resources:
            requests: {cpu: "1", memory: 2Gi}
            limits: {cpu: "4", memory: 4Gi}
          volumeMounts:
            - name: releases
              mountPath: /data/releases
      volumes:
        - name: releases
          persistentVolumeClaim: {claimName: cadforge-releases}
