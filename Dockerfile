# One image for every service of docker-compose.yml and deploy/ (the command picks the service):
#   cadforge api | cadforge scheduler | cadforge worker | cadforge packager | alembic upgrade head
FROM python:3.11-slim-bookworm

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 \
    CADFORGE_STORAGE=/data/releases CADFORGE_HEARTBEAT_DIR=/tmp

# OpenCASCADE (cadquery-ocp wheels) needs these shared libraries even without a display
RUN apt-get update \
 && apt-get install -y --no-install-recommends libgl1 libglib2.0-0 libxrender1 libxext6 libsm6 libfontconfig1 \
        libfreetype6 libxi6 libxxf86vm1 \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /app
COPY pyproject.toml README.md alembic.ini ./
COPY cadforge ./cadforge
COPY services ./services
COPY migrations ./migrations
RUN pip install -e '.[service]' && python -c "import cadquery, services.worker.tasks" >/dev/null && cadforge scheduler --help >/dev/null

RUN useradd --create-home --uid 10001 cadforge && mkdir -p /data/releases && chown cadforge:cadforge /data/releases
USER cadforge
VOLUME ["/data/releases"]
EXPOSE 8000
CMD ["cadforge", "api", "--host", "0.0.0.0", "--port", "8000"]
