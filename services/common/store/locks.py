"""Advisory locks and release notifications (PostgreSQL): the slot locks that let one holder run, commit,
remove or adopt a slot's attempt, the dispatch lock, and ``NOTIFY``/``LISTEN`` on new or cancelled releases."""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

from sqlalchemy import Connection, Engine, make_url, text

from services.common.store.attempts import DELIVERY

if TYPE_CHECKING:
    import psycopg

log = logging.getLogger("cadforge.db")

DISPATCH_LOCK = 0x6366_6F72_6765  # "cforge": one bigint key serialising dispatch across schedulers
PACKAGE_LOCK_SLOT = 0             # (release_id, 0) is the packager's lock; slots are >= 1
RELEASES_CHANNEL = "cadforge_releases"  # NOTIFY'd (payload: the id) when a release is created or cancelled


@contextmanager
def slot_lock(engine: Engine, release_id: int, slot: int) -> Iterator[Connection | None]:
    """Hold the session advisory lock of one slot on a dedicated connection, or yield None when it is held.

    Whoever holds it may run the slot's attempt, commit or remove its folder, or adopt it. The lock
    dies with the connection, so a worker killed with -9 frees it at once (the scheduler's test for
    a lost task).
    """
    with _session_lock(engine, "SELECT pg_try_advisory_lock(:r, :s)", {"r": int(release_id), "s": int(slot)}) as conn:
        yield conn if isinstance(conn, Connection) else None


@contextmanager
def attempt_slot_lock(engine: Engine, attempt_id: int) -> Iterator[Connection | bool | None]:
    """:func:`slot_lock` of an attempt's slot, found and taken in one statement (the worker's hot path).

    Yields the connection (outside a transaction, as :func:`slot_lock`), False when another session holds
    the lock, None when there is no such attempt.
    """
    with _session_lock(engine, "SELECT pg_try_advisory_lock(CAST(release_id AS integer), slot) FROM attempts WHERE id = :id",
                       {"id": int(attempt_id)}) as conn:
        yield conn


@contextmanager
def delivery_lock(engine: Engine, attempt_id: int, restart_grace_s: float
                  ) -> Iterator[tuple[Connection | bool | None, dict[str, Any] | None]]:
    """:func:`attempt_slot_lock` and the attempt's row, in one statement (:data:`attempts.DELIVERY`, whose
    docstring says what the row may miss): yields (the connection, False or None as there), the row)."""
    row: dict[str, Any] = {}
    with _session_lock(engine, DELIVERY, {"id": int(attempt_id), "grace": float(restart_grace_s)}, row) as conn:
        yield conn, (row or None)


@contextmanager
def _session_lock(engine: Engine, statement: str, params: dict[str, int | float],
                  row: dict[str, Any] | None = None) -> Iterator[Connection | bool | None]:
    """Run ``statement`` (a ``pg_try_advisory_lock`` query, outside a transaction: one round trip; the lock's
    result first, the rest of its one row copied into ``row``); yield the connection, outside a transaction,
    if it took the lock, else its result (False: held elsewhere; None: no row). Every session lock is
    released at exit (one round trip)."""
    with engine.connect() as conn:
        with autocommit(conn):
            found = conn.execute(text(statement), params).mappings().first()
        got: bool | None = None if found is None else next(iter(found.values()))
        if row is not None and found is not None:
            row.update(found)
            row.pop(next(iter(found.keys())))
        if not got:
            yield got
            return
        try:
            yield conn
        finally:
            try:
                conn.rollback()
                with autocommit(conn):
                    conn.execute(text("SELECT pg_advisory_unlock_all()"))
            except Exception:  # the connection is gone: so is the lock
                conn.invalidate()


@contextmanager
def autocommit(conn: Connection) -> Iterator[Connection]:
    """Each statement of the block is a transaction of its own, with no BEGIN and COMMIT round trips (for
    work that is one statement). ``conn`` must be outside a transaction; it leaves the block outside one,
    with its isolation level as before (both switches are client-side: no round trip)."""
    conn.execution_options(isolation_level="AUTOCOMMIT")
    try:
        yield conn
    finally:
        conn.rollback()  # ends the block's autobegun transaction (nothing is sent in autocommit)
        conn.execution_options(isolation_level=conn.default_isolation_level or "READ COMMITTED")


def notify_release(conn: Connection, release_id: int) -> None:
    """Wake the schedulers listening on :data:`RELEASES_CHANNEL` when the current transaction commits."""
    conn.execute(text("SELECT pg_notify(:ch, :id)"), {"ch": RELEASES_CHANNEL, "id": str(int(release_id))})


class Listener:
    """``LISTEN`` on one channel over a dedicated autocommit connection, reconnecting after errors."""

    def __init__(self, url: str, channel: str = RELEASES_CHANNEL):
        self.conninfo = make_url(url).set(drivername="postgresql").render_as_string(hide_password=False)
        self.channel = channel
        self._conn: psycopg.Connection[Any] | None = None

    def wait(self, timeout: float) -> bool:
        """Block until a notification arrives (True) or ``timeout`` seconds pass (False).

        Without a connection (the database is down) it sleeps the timeout and tries again next time.
        """
        started = time.monotonic()
        try:
            conn = self.open()
            got = any(True for _ in conn.notifies(timeout=timeout, stop_after=1))
            while got and any(True for _ in conn.notifies(timeout=0, stop_after=1)):
                pass  # drain a burst: one wake-up serves them all
            return got
        except Exception as exc:  # noqa: BLE001 - the next tick reports a dead database
            log.debug("listener on %s: %s", self.channel, exc)
            self.close()
            time.sleep(max(0.0, timeout - (time.monotonic() - started)))
            return False

    def open(self) -> psycopg.Connection[Any]:
        """Connect and ``LISTEN`` unless connected already (raises when the database is unreachable)."""
        import psycopg

        if self._conn is None or self._conn.closed:
            self._conn = psycopg.connect(self.conninfo, autocommit=True, connect_timeout=5)
            self._conn.execute(f'LISTEN "{self.channel}"')
        return self._conn

    def close(self) -> None:
        conn, self._conn = self._conn, None
        if conn is not None:
            try:
                conn.close()
            except Exception:  # noqa: BLE001
                pass


def try_xact_slot_lock(conn: Connection, release_id: int, slot: int) -> bool:
    """The slot's advisory lock for the rest of the current transaction (False: someone holds it)."""
    return bool(conn.execute(text("SELECT pg_try_advisory_xact_lock(:r, :s)"),
                             {"r": int(release_id), "s": int(slot)}).scalar())
