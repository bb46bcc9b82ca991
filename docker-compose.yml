# The whole service on one Docker host:
#   export CADFORGE_API_KEYS=change-me
#   docker compose up --build --scale worker=8
# Dashboard and API on http://localhost:8000 (POST /releases needs X-API-Key: $CADFORGE_API_KEYS).
# Releases land in the `releases` volume, mounted at /data/releases in every service.
name: cadforge

x-cadforge: &cadforge
  image: cadforge:latest
  build: .
  restart: unless-stopped
  environment: &cadforge-env
    CADFORGE_DATABASE_URL: postgresql+psycopg://cadforge:cadforge@postgres:5432/cadforge
    CADFORGE_BROKER_URL: redis://redis:6379/0
    CADFORGE_QUEUE: cadforge
    CADFORGE_STORAGE: /data/releases
    CADFORGE_LOG_LEVEL: INFO
  volumes:
    - releases:/data/releases
  depends_on: &cadforge-deps
    postgres:
      condition: service_healthy
    redis:
      condition: service_healthy
    migrations:
      condition: service_completed_successfully

services:
  postgres:
    image: postgres:16
    restart: unless-stopped
    environment:
      POSTGRES_USER: cadforge
      POSTGRES_PASSWORD: cadforge
      POSTGRES_DB: cadforge
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U cadforge -d cadforge"]
      interval: 5s
      timeout: 5s
      retries: 20

  redis:
    image: redis:7
    restart: unless-stopped
    command: ["redis-server", "--save", "", "--appendonly", "no"]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 5s
      retries: 20

  migrations:
    <<: *cadforge
    restart: "no"
    command: ["alembic", "upgrade", "head"]
    volumes: []
    depends_on:
      postgres:
        condition: service_healthy

  api:
    <<: *cadforge
    command: ["cadforge", "api", "--host", "0.0.0.0", "--port", "8000"]
    environment:
      <<: *cadforge-env
      CADFORGE_API_KEYS: ${CADFORGE_API_KEYS:?set CADFORGE_API_KEYS to the API key(s)}
      CADFORGE_MAX_SAMPLES: "1000000"
    ports:
      - "8000:8000"
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request, sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=5).status != 200)"]
      interval: 10s
      timeout: 10s
      retries: 5

  scheduler:
    <<: *cadforge
    command: ["cadforge", "scheduler"]
    environment:
      <<: *cadforge-env
      CADFORGE_QUEUE_DEPTH: "32"
    healthcheck:
      test: ["CMD", "python", "-m", "services.health", "scheduler", "--max-age", "120"]
      interval: 30s
      timeout: 10s
      retries: 3

  worker:
    <<: *cadforge
    command: ["cadforge", "worker", "--concurrency", "1", "--hostname", "worker@%h"]
    environment:
      <<: *cadforge-env
      CADFORGE_SOFT_TIME_LIMIT_S: "600"
      CADFORGE_TIME_LIMIT_S: "660"
      CADFORGE_VISIBILITY_TIMEOUT_S: "900"
      CADFORGE_MAX_TASKS_PER_CHILD: "200"
    stop_grace_period: 11m
    healthcheck:
      test: ["CMD-SHELL", "celery -A services.worker.app inspect ping --destination worker@$$HOSTNAME --timeout 10"]
      interval: 60s
      timeout: 30s
      retries: 3
    deploy:
      resources:
        limits:
          cpus: "1.5"
          memory: 5g
        reservations:
          cpus: "1"
          memory: 2g

  packager:
    <<: *cadforge
    command: ["cadforge", "packager"]
    environment:
      <<: *cadforge-env
      CADFORGE_PACKAGER_THREADS: "4"
    healthcheck:
      test: ["CMD", "python", "-m", "services.health", "packager", "--max-age", "120"]
      interval: 30s
      timeout: 10s
      retries: 3

volumes:
  pgdata:
  releases:
