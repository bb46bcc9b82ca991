apiVersion: v1
kind: Service
metadata:
  name: cadforge-api
spec:
  selector:
    app.kubernetes.io/name: cadforge-api
  ports:
    - name: http
      port: 80
      targetPort: 8000
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: cadforge-api
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: cadforge-api
  template:
    metadata:
      labels:
        app.kubernetes.io/name: cadforge-api
    spec:
      containers:
        - name: api
          image: cadforge
          command: ["cadforge", "api", "--host", "0.0.0.0", "--port", "8000"]
          ports:
            - name: http
              containerPort: 8000
          envFrom:
            - configMapRef: {name: cadforge-config}
            - secretRef: {name: cadforge-secrets}
          readinessProbe:
            httpGet: {path: /healthz, port: 8000}
            periodSeconds: 5
          livenessProbe:
            httpGet: {path: /healthz, port: 8000}
            periodSeconds: 20
            failureThreshold: 6
          resources:
            requests: {cpu: 250m, memory: 512Mi}
            limits: {cpu: "1", memory: 1Gi}
          volumeMounts:
            - name: releases
              mountPath: /data/releases
              readOnly: true
      volumes:
        - name: releases
          persistentVolumeClaim: {claimName: cadforge-releases}
