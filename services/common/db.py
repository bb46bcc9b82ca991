"""Engines and migrations (PostgreSQL through psycopg 3); the locks and notifications are in
:mod:`services.common.store.locks`."""

from __future__ import annotations

import logging
import os
import threading
from pathlib import Path
from typing import TYPE_CHECKING

from sqlalchemy import Engine, create_engine

if TYPE_CHECKING:
    from alembic.config import Config

log = logging.getLogger("cadforge.db")

_engines: dict[tuple[int, str], Engine] = {}
_lock = threading.Lock()



def engine_for(url: str) -> Engine:
    """One engine per process and URL (a forked child builds its own, never reusing the parent's sockets)."""
    key = (os.getpid(), url)
    with _lock:
        engine = _engines.get(key)
        if engine is None:
            engine = create_engine(url, pool_pre_ping=True, pool_size=5, max_overflow=5, pool_recycle=1800,
                                   connect_args={"application_name": f"cadforge-{os.getpid()}"})
            _engines[key] = engine
        return engine


def dispose_all() -> None:
    with _lock:
        for (pid, _), engine in list(_engines.items()):
            if pid == os.getpid():
                engine.dispose()
        _engines.clear()


def alembic_config(url: str | None = None) -> Config:
    """The Alembic configuration of ``alembic.ini`` at the repository root (``url`` overrides the settings)."""
    from alembic.config import Config

    root = Path(__file__).resolve().parents[2]
    cfg = Config(str(root / "alembic.ini"))
    cfg.set_main_option("script_location", str(root / "migrations"))
    cfg.attributes["configure_logger"] = False
    if url:
        cfg.attributes["url"] = url
    return cfg


def upgrade(url: str, revision: str = "head") -> None:
    """``alembic upgrade head`` against ``url``."""
    from alembic import command

    command.upgrade(alembic_config(url), revision)
