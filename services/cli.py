"""The service commands of the ``cadforge`` CLI: ``api``, ``scheduler``, ``worker``, ``packager``, ``migrate``.

The library never imports :mod:`services`: ``cadforge/cli.py`` (the one typer app) loads
:func:`register` through the ``cadforge.commands`` entry-point group of ``pyproject.toml``. Each
command reads its settings from the environment (``CADFORGE_*``, see :mod:`services.common.settings`);
options override them. ``python -m services.cli <command>`` runs the same app as ``cadforge <command>``.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable
from typing import Annotated, Optional

import typer


def _logging(level: str) -> None:
    logging.basicConfig(level=getattr(logging, level.upper(), logging.INFO),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")


def api(host: Annotated[Optional[str], typer.Option(help="bind address (env CADFORGE_API_HOST)")] = None,
        port: Annotated[Optional[int], typer.Option(help="port (env CADFORGE_API_PORT)")] = None) -> None:
    """Run the REST API and live dashboard (FastAPI + uvicorn)."""
    import uvicorn

    from services.api.app import create_app
    from services.common.settings import ApiSettings

    settings = ApiSettings()
    _logging(settings.log_level)
    uvicorn.run(create_app(settings), host=host or settings.api_host, port=port or settings.api_port,
                log_level=settings.log_level.lower(), access_log=False)


def scheduler(once: Annotated[bool, typer.Option(help="one planning pass, then exit")] = False) -> None:
    """Run the Postgres scheduler: plan, claim signatures, enqueue Celery tasks, hand off to the packager."""
    from services.common.settings import SchedulerSettings
    from services.scheduler.service import Scheduler

    settings = SchedulerSettings()
    _logging(settings.log_level)
    service = Scheduler(settings)
    if once:
        service.tick()
    else:
        service.run()


def worker(concurrency: Annotated[Optional[int], typer.Option(help="worker processes")] = None,
           queue: Annotated[Optional[str], typer.Option(help="Celery queue name")] = None,
           hostname: Annotated[Optional[str], typer.Option(help="Celery node name")] = None,
           loglevel: Annotated[Optional[str], typer.Option(help="log level")] = None,
           max_tasks_per_child: Annotated[Optional[int], typer.Option(help="recycle a process after N tasks")] = None) -> None:
    """Run a Celery worker that executes candidates in the pipeline's sandbox."""
    # equivalent to ``celery -A services.worker.app worker --pool prefork -c N -Q QUEUE -n HOST``; the
    # settings are read when services.worker.app is imported, so the options go through the environment
    for name, value in (("CADFORGE_CONCURRENCY", concurrency), ("CADFORGE_QUEUE", queue),
                        ("CADFORGE_MAX_TASKS_PER_CHILD", max_tasks_per_child)):
        if value is not None:
            os.environ[name] = str(value)
    from services.worker.app import app, settings

    argv = ["worker", "--pool", "prefork", "--concurrency", str(settings.concurrency), "--queues", settings.queue,
            "--loglevel", (loglevel or settings.log_level).upper(), "--without-gossip", "--without-mingle",
            "--max-tasks-per-child", str(settings.max_tasks_per_child)]
    if hostname:
        argv += ["--hostname", hostname]
    app.worker_main(argv=argv)


def packager(once: Annotated[bool, typer.Option(help="one pass, then exit")] = False) -> None:
    """Run the packager service: package releases whose quotas are met and mark them complete."""
    from services.common.settings import PackagerSettings
    from services.packager.service import Packager

    settings = PackagerSettings()
    _logging(settings.log_level)
    service = Packager(settings)
    if once:
        service.tick()
    else:
        service.run()


def migrate(revision: Annotated[str, typer.Option(help="Alembic revision")] = "head") -> None:
    """Apply the database migrations (Alembic)."""
    from services.common.db import upgrade
    from services.common.settings import CommonSettings

    settings = CommonSettings()
    _logging(settings.log_level)
    upgrade(settings.database_url, revision)


COMMANDS: dict[str, Callable[..., None]] = {"api": api, "scheduler": scheduler, "worker": worker, "packager": packager, "migrate": migrate}


def register(app: typer.Typer) -> None:
    """Add the service commands to the ``cadforge`` app (the ``cadforge.commands`` entry point)."""
    for name, command in COMMANDS.items():
        app.command(name)(command)


def main() -> None:  # pragma: no cover - ``python -m services.cli``
    from cadforge.cli import app

    if not any(info.name in COMMANDS for info in app.registered_commands):  # not installed: no entry points
        register(app)
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
