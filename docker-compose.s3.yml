# The service with its releases in object storage instead of a shared volume (an override of
# docker-compose.yml; Docker Compose 2.24 or later, for !reset):
#   export CADFORGE_API_KEYS=change-me
#   docker compose -f docker-compose.yml -f docker-compose.s3.yml up --build --scale worker=8
# Releases land in the bucket `cadforge` of a SeaweedFS S3 server (its data in the `s3data` volume), under
# s3://cadforge/releases/release-NNNNNN/. No cadforge service mounts a shared folder: workers stage each sample
# on their own disk and upload it under its final key (metadata.json last); the packager streams from and to
# the bucket; the API serves files from it. Any S3-compatible store works: set CADFORGE_STORAGE and the AWS_*
# variables (boto3/s3fs read them) to yours and drop the seaweedfs and bucket services. The example S3 server
# accepts any key (no -s3.config): give it an identities file before exposing it.
x-s3-env: &s3-env
  CADFORGE_STORAGE: s3://cadforge/releases
  AWS_ENDPOINT_URL: http://seaweedfs:8333
  AWS_ACCESS_KEY_ID: cadforge
  AWS_SECRET_ACCESS_KEY: ${AWS_SECRET_ACCESS_KEY:-change-me-s3-secret}
  AWS_REGION: us-east-1

x-s3-deps: &s3-deps
  bucket:
    condition: service_completed_successfully

services:
  seaweedfs:
    image: chrislusf/seaweedfs:latest
    restart: unless-stopped
    command: ["server", "-dir=/data", "-ip=seaweedfs", "-ip.bind=0.0.0.0", "-filer", "-s3", "-s3.port=8333"]
    volumes:
      - s3data:/data

  bucket:  # creates the bucket once the S3 server answers (the other services wait for it)
    image: cadforge:latest
    build: .
    restart: "no"
    environment: *s3-env
    command: ["python", "-c", "import time, s3fs\nfor _ in range(120):\n    try:\n        fs = s3fs.S3FileSystem(skip_instance_cache=True)\n        fs.exists('cadforge') or fs.mkdir('cadforge')\n        break\n    except Exception as exc:\n        print('waiting for the S3 server:', exc, flush=True)\n        time.sleep(2)\nelse:\n    raise SystemExit('the S3 server did not answer')"]
    depends_on:
      - seaweedfs

  api:
    environment: *s3-env
    volumes: !reset []
    depends_on: *s3-deps

  scheduler:
    environment: *s3-env
    volumes: !reset []
    depends_on: *s3-deps

  worker:
    environment: *s3-env
    volumes: !reset []
    depends_on: *s3-deps

  packager:
    environment: *s3-env
    volumes: !reset []
    depends_on: *s3-deps

volumes:
  s3data:
