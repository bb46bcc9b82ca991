apiVersion: v1
kind: Service
metadata:
  name: cadforge-postgres
spec:
  selector:
    app.kubernetes.io/name: cadforge-postgres
  ports:
    - name: postgres
      port: 5432
      targetPort: 5432
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: cadforge-postgres
spec:
  serviceName: cadforge-postgres
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: cadforge-postgres
  template:
    metadata:
      labels:
        app.kubernetes.io/name: cadforge-postgres
    spec:
      containers:
        - name: postgres
          image: postgres:16
          ports:
            - name: postgres
              containerPort: 5432
          env:
            - name: POSTGRES_DB
              value: cadforge
            - name: POSTGRES_USER
              valueFrom: {secretKeyRef: {name: cadforge-secrets, key: POSTGRES_USER}}
            - name: POSTGRES_PASSWORD
              valueFrom: {secretKeyRef: {name: cadforge-secrets, key: POSTGRES_PASSWORD}}
            - name: PGDATA
              value: /var/lib/postgresql/data/pgdata
          readinessProbe:
            exec: {command: ["pg_isready", "-U", "cadforge", "-d", "cadforge"]}
            periodSeconds: 5
          livenessProbe:
            exec: {command: ["pg_isready", "-U", "cadforge", "-d", "cadforge"]}
            periodSeconds: 20
            failureThreshold: 6
          resources:
            requests: {cpu: "1", memory: 2Gi}
            limits: {cpu: "4", memory: 8Gi}
          volumeMounts:
            - name: data
              mountPath: /var/lib/postgresql/data
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 50Gi
