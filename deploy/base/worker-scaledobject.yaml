# KEDA: workers follow the Redis list of the queue (its length is bounded by CADFORGE_QUEUE_DEPTH).
apiVersion: keda.sh/v1alpha1
kind: ScaledObject
metadata:
  name: cadforge-worker
spec:
  scaleTargetRef:
    name: cadforge-worker
  minReplicaCount: 0
  maxReplicaCount: 64
  pollingInterval: 10
  cooldownPeriod: 300
  triggers:
    - type: redis
      metadata:
        address: cadforge-redis.cadforge.svc.cluster.local:6379
        listName: cadforge
        listLength: "2"
        activationListLength: "0"
        databaseIndex: "0"
