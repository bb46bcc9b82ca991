"""The Celery worker: ``celery -A services.worker.app worker`` (or ``cadforge worker``)."""
