"""The worker's Celery app: ``celery -A services.worker.app worker --pool prefork -c 1 -Q <queue>``.

Configured from :class:`~services.common.settings.WorkerSettings` (``CADFORGE_*``); the task
module is imported in the main process, which pre-imports the CAD kernel once so that pool
children (and the sandbox children they fork per candidate) start warm.
"""

from __future__ import annotations

from services.common.broker import make_celery
from services.common.settings import WorkerSettings

settings = WorkerSettings()
app = make_celery(settings, include=("services.worker.tasks",))
