apiVersion: v1
kind: Service
metadata:
  name: cadforge-redis
spec:
  selector:
    app.kubernetes.io/name: cadforge-redis
  ports:
    - name: redis
      port: 6379
      targetPort: 6379
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: cadforge-redis
spec:
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: cadforge-redis
  template:
    metadata:
      labels:
        app.kubernetes.io/name: cadforge-redis
    spec:
      containers:
        - name: redis
          image: redis:7
          # nothing persisted: the scheduler re-publishes what a restart loses (state is in PostgreSQL)
          command: ["redis-server", "--save", "", "--appendonly", "no"]
          ports:
            - name: redis
              containerPort: 6379
          readinessProbe:
            exec: {command: ["redis-cli", "ping"]}
            periodSeconds: 5
          livenessProbe:
            exec: {command: ["redis-cli", "ping"]}
            periodSeconds: 20
          resources:
            requests: {cpu: 250m, memory: 256Mi}
            limits: {cpu: "1", memory: 1Gi}
