"""The packager: packages each release whose quotas are met, then marks it complete.

It takes the release's advisory lock (release, 0) on a dedicated connection, runs a last
reconciliation (every slot is done, so any folder without a row is removed and staging is
cleared), streams the sample and attempt rows out of PostgreSQL in the shapes of the embedded
state, and calls the library's :func:`~cadforge.release.packager.package_release` (manifest,
quality and scheduler reports, splits, Parquet, dataset card, Croissant; every file written
atomically and deterministically through :mod:`cadforge.fsio`, and fsynced with its folder before
``package_release`` returns, so nothing is marked complete before its files are durable; temporary
files of a killed run are removed). The split of every sample is written back to its row in the
transaction that marks the release complete. Killed at any point, a re-run gives the same files.
"""

from __future__ import annotations

import logging
import signal
import threading
import time
from pathlib import Path

from sqlalchemy import text

from services.common import store
from services.common.db import PACKAGE_LOCK_SLOT, engine_for, slot_lock
from services.common.reconcile import reconcile_release
from services.common.settings import PackagerSettings
from services.health import beat, beating

log = logging.getLogger("cadforge.packager")


class _Busy(Exception):
    pass


class Packager:
    def __init__(self, settings: PackagerSettings | None = None):
        self.settings = settings or PackagerSettings()
        self.engine = engine_for(self.settings.database_url)
        self.stop = threading.Event()

    def run(self) -> None:
        for sig in (signal.SIGTERM, signal.SIGINT):
            if threading.current_thread() is threading.main_thread():
                signal.signal(sig, lambda *_: self.stop.set())
        log.info("packager: storage %s", self.settings.storage)
        while not self.stop.is_set():
            beat("packager")
            try:
                self.tick()
            except Exception:
                log.exception("packager tick failed")
            self.stop.wait(self.settings.packager_poll_s)

    def tick(self) -> list[int]:
        with self.engine.connect() as conn:
            ids = [r[0] for r in conn.execute(text("SELECT id FROM releases WHERE status = 'packaging' ORDER BY id"))]
        return [rid for rid in ids if self.package(rid) is not None]

    def package(self, release_id: int, force: bool = False) -> dict | None:
        """Package one release (status packaging; ``force``: also a complete one, files only)."""
        with slot_lock(self.engine, release_id, PACKAGE_LOCK_SLOT) as conn:
            if conn is None:
                return None  # another packager has it
            with conn.begin():
                release = store.get_release(conn, release_id)
            if release["status"] != "packaging" and not (force and release["status"] == "complete"):
                return None
            started = time.perf_counter()
            try:
                with beating("packager"):
                    summary = self._package(conn, release, mark_complete=release["status"] == "packaging")
            except _Busy as exc:
                log.info("release %s: %s; trying again later", release_id, exc)
                return None
            except Exception as exc:
                log.exception("release %s: packaging failed", release_id)
                with conn.begin():
                    conn.execute(text("UPDATE releases SET status = 'failed', error = :e, updated_at = now() "
                                      "WHERE id = :r AND status = 'packaging'"),
                                 {"r": release_id, "e": f"packaging failed: {type(exc).__name__}: {exc}"[:2000]})
                raise
            log.info("release %s packaged in %.1f s: %s samples", release_id, time.perf_counter() - started,
                     summary.get("samples"))
            return summary

    def _package(self, conn, release: dict, mark_complete: bool) -> dict:
        from cadforge.release.packager import assign_splits, package_release

        rid = int(release["id"])
        root = store.release_dir(self.settings.storage, release["root"])
        report = reconcile_release(self.engine, release, self.settings.storage)
        if report.busy:
            raise _Busy(f"{report.busy} slot(s) are still locked by a worker")
        spec = store.spec_of(release)
        samples = store.sample_rows(self.engine, rid)
        attempts = store.attempt_rows(self.engine, rid)
        with conn.begin():
            targets = store.targets_of(conn, rid)
        summary = package_release(Path(root), spec, samples, attempts, targets, workers=self.settings.packager_threads)
        summary["reconciled"] = report.as_dict()
        splits = assign_splits(spec, samples)
        relpaths = [p for name in splits for p in splits[name]]
        names = [name for name in splits for _ in splits[name]]
        with conn.begin():
            conn.execute(text("UPDATE samples s SET split = v.split FROM unnest(CAST(:p AS text[]), CAST(:n AS text[])) "
                              "AS v(relpath, split) WHERE s.release_id = :r AND s.relpath = v.relpath"),
                         {"p": relpaths, "n": names, "r": rid})
            if mark_complete:
                conn.execute(text("UPDATE releases SET status = 'complete', completed_at = now(), updated_at = now(), "
                                  "packaged = CAST(:s AS jsonb), error = NULL WHERE id = :r AND status = 'packaging'"),
                             {"r": rid, "s": _json(summary)})
        return summary


def _json(value) -> str:
    import json

    return json.dumps(value, default=str)
