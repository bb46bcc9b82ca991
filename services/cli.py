"""Entry points of the services (wired into ``cadforge api|scheduler|worker|packager``).

Each reads its settings from the environment (``CADFORGE_*``, see
:mod:`services.common.settings`); arguments override them. ``python -m services.cli <command>``
runs the same functions without the ``cadforge`` wrapper.
"""

from __future__ import annotations

import logging
import os
from typing import Optional


def _logging(level: str) -> None:
    logging.basicConfig(level=getattr(logging, level.upper(), logging.INFO),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")


def api_command(host: Optional[str] = None, port: Optional[int] = None) -> None:
    """Serve the REST API and the dashboard with uvicorn (``CADFORGE_API_HOST``/``CADFORGE_API_PORT``)."""
    import uvicorn

    from services.api.app import create_app
    from services.common.settings import ApiSettings

    settings = ApiSettings()
    _logging(settings.log_level)
    uvicorn.run(create_app(settings), host=host or settings.api_host, port=port or settings.api_port,
                log_level=settings.log_level.lower(), access_log=False)


def scheduler_command(once: bool = False) -> None:
    """Run the scheduler loop (``once``: a single tick, for cron-style use and tests)."""
    from services.common.settings import SchedulerSettings
    from services.scheduler.service import Scheduler

    settings = SchedulerSettings()
    _logging(settings.log_level)
    scheduler = Scheduler(settings)
    if once:
        scheduler.tick()
    else:
        scheduler.run()


def worker_command(concurrency: Optional[int] = None, queue: Optional[str] = None, hostname: Optional[str] = None,
                   loglevel: Optional[str] = None, max_tasks_per_child: Optional[int] = None) -> None:
    """Start a Celery worker (prefork pool) consuming the release queue.

    Equivalent to ``celery -A services.worker.app worker --pool prefork -c N -Q QUEUE -n HOST``.
    """
    if concurrency is not None:
        os.environ["CADFORGE_CONCURRENCY"] = str(concurrency)
    if queue is not None:
        os.environ["CADFORGE_QUEUE"] = queue
    if max_tasks_per_child is not None:
        os.environ["CADFORGE_MAX_TASKS_PER_CHILD"] = str(max_tasks_per_child)
    from services.worker.app import app, settings

    argv = ["worker", "--pool", "prefork", "--concurrency", str(settings.concurrency), "--queues", settings.queue,
            "--loglevel", (loglevel or settings.log_level).upper(), "--without-gossip", "--without-mingle",
            "--max-tasks-per-child", str(settings.max_tasks_per_child)]
    if hostname:
        argv += ["--hostname", hostname]
    app.worker_main(argv=argv)


def packager_command(once: bool = False) -> None:
    """Run the packager loop (``once``: package what is ready, then return)."""
    from services.common.settings import PackagerSettings
    from services.packager.service import Packager

    settings = PackagerSettings()
    _logging(settings.log_level)
    packager = Packager(settings)
    if once:
        packager.tick()
    else:
        packager.run()


def migrate_command(revision: str = "head") -> None:
    """``alembic upgrade`` the database of ``CADFORGE_DATABASE_URL``."""
    from services.common.db import upgrade
    from services.common.settings import CommonSettings

    settings = CommonSettings()
    _logging(settings.log_level)
    upgrade(settings.database_url, revision)


COMMANDS = {"api": api_command, "scheduler": scheduler_command, "worker": worker_command,
            "packager": packager_command, "migrate": migrate_command}


def _typer_app():
    import typer

    app = typer.Typer(no_args_is_help=True, add_completion=False, help="cadforge services")

    @app.command("api")
    def api(host: Optional[str] = typer.Option(None, help="bind address (CADFORGE_API_HOST)"),
            port: Optional[int] = typer.Option(None, help="port (CADFORGE_API_PORT)")) -> None:
        """REST API and dashboard."""
        api_command(host, port)

    @app.command("scheduler")
    def scheduler(once: bool = typer.Option(False, help="one tick, then exit")) -> None:
        """Scheduler: plans, claims signatures, dispatches Celery tasks, hands off to the packager."""
        scheduler_command(once)

    @app.command("worker")
    def worker(concurrency: Optional[int] = typer.Option(None, help="pool processes (CADFORGE_CONCURRENCY)"),
               queue: Optional[str] = typer.Option(None, help="queue (CADFORGE_QUEUE)"),
               hostname: Optional[str] = typer.Option(None, help="Celery node name, e.g. w1@%h"),
               loglevel: Optional[str] = typer.Option(None, help="log level")) -> None:
        """Celery worker running candidates in the pipeline's sandbox."""
        worker_command(concurrency, queue, hostname, loglevel)

    @app.command("packager")
    def packager(once: bool = typer.Option(False, help="package what is ready, then exit")) -> None:
        """Packager: manifests, reports, splits, Parquet, card, Croissant; marks releases complete."""
        packager_command(once)

    @app.command("migrate")
    def migrate(revision: str = typer.Argument("head")) -> None:
        """alembic upgrade the database."""
        migrate_command(revision)

    return app


def main() -> None:  # pragma: no cover
    _typer_app()()


if __name__ == "__main__":  # pragma: no cover
    main()
