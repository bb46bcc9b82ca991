"""Engines, transactions and advisory locks (PostgreSQL through psycopg 3)."""

from __future__ import annotations

import os
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from sqlalchemy import Connection, Engine, create_engine, text

_engines: dict[tuple[int, str], Engine] = {}
_lock = threading.Lock()

DISPATCH_LOCK = 0x6366_6F72_6765  # "cforge": one bigint key serialising dispatch across schedulers
PACKAGE_LOCK_SLOT = 0             # (release_id, 0) is the packager's lock; slots are >= 1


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


@contextmanager
def slot_lock(engine: Engine, release_id: int, slot: int) -> Iterator[Connection | None]:
    """Hold the session advisory lock of one slot on a dedicated connection, or yield None when it is held.

    Whoever holds it may run the slot's attempt, commit or remove its folder, or adopt it. The lock
    dies with the connection, so a worker killed with -9 frees it at once (the scheduler's test for
    a lost task).
    """
    with engine.connect() as conn:
        got = conn.execute(text("SELECT pg_try_advisory_lock(:r, :s)"), {"r": int(release_id), "s": int(slot)}).scalar()
        conn.commit()
        if not got:
            yield None
            return
        try:
            yield conn
        finally:
            try:
                conn.rollback()
                conn.execute(text("SELECT pg_advisory_unlock(:r, :s)"), {"r": int(release_id), "s": int(slot)})
                conn.commit()
            except Exception:  # the connection is gone: so is the lock
                conn.invalidate()


def try_xact_slot_lock(conn: Connection, release_id: int, slot: int) -> bool:
    """The slot's advisory lock for the rest of the current transaction (False: someone holds it)."""
    return bool(conn.execute(text("SELECT pg_try_advisory_xact_lock(:r, :s)"),
                             {"r": int(release_id), "s": int(slot)}).scalar())


def alembic_config(url: str | None = None):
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
