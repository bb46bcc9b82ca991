apiVersion: v1
kind: ConfigMap
metadata:
  name: cadforge-config
data:
  CADFORGE_BROKER_URL: redis://cadforge-redis:6379/0
  CADFORGE_QUEUE: cadforge
  CADFORGE_STORAGE: /data/releases
  CADFORGE_LOG_LEVEL: INFO
  CADFORGE_HEARTBEAT_DIR: /tmp
  # the scheduler keeps at most this many tasks queued; KEDA targets 2 per worker, so up to 64 workers
  CADFORGE_QUEUE_DEPTH: "128"
  CADFORGE_SOFT_TIME_LIMIT_S: "600"
  CADFORGE_TIME_LIMIT_S: "660"
  CADFORGE_VISIBILITY_TIMEOUT_S: "900"
  CADFORGE_MAX_TASKS_PER_CHILD: "200"
  CADFORGE_MAX_DELIVERIES: "3"
  CADFORGE_MAX_SAMPLES: "1000000"
