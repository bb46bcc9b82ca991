"""The packager: packages each release whose quotas are met, then marks it complete.

It takes the release's advisory lock (release, 0) on a dedicated connection, runs a last
reconciliation (every slot is done, so any folder without a row is removed and staging is
cleared), streams the sample and attempt rows out of PostgreSQL in the shapes of the embedded
state, and calls the library's :func:`~cadforge.release.packager.package_samples` (manifest,
quality and scheduler reports, splits, Parquet, dataset card, Croissant; every file written
atomically and deterministically through :mod:`cadforge.fsio`, and fsynced with its folder before
it returns, so nothing is marked complete before its files are durable; temporary files of a
killed run are removed). The split of every sample is written back to its row in the transaction
that marks the release complete. Killed at any point, a re-run gives the same files.
On a bucket (``CADFORGE_STORAGE=s3://...``) the samples are read from it one by one and the packaged files
are uploaded, the manifest last (:func:`~cadforge.release.packager.package_into`).
SQL: :mod:`services.common.store.packaging`.
"""

from __future__ import annotations

import json
import logging
import signal
import threading
import time
from dataclasses import dataclass
from typing import Any

from sqlalchemy import Connection

from cadforge.errors import CadforgeError
from cadforge.release.package_rows import PackagedAttempt, PackagedSample
from services.common import store
from services.common.db import engine_for
from services.common.reconcile import ReconcileReport, reconcile_release
from services.common.settings import PackagerSettings
from services.common.store import packaging
from services.common.store.locks import PACKAGE_LOCK_SLOT, slot_lock
from services.health import beat, beating

log = logging.getLogger("cadforge.packager")


class _Busy(CadforgeError):
    """A worker still holds a slot of the release: package it at a later tick."""


@dataclass(frozen=True)
class PackagedRelease:
    """One packaging run: the library's summary (counts, files written) and the last reconciliation."""

    release_id: int
    summary: dict[str, Any]
    reconciled: ReconcileReport

    @property
    def samples(self) -> int:
        return int(self.summary["samples"])

    def stored(self) -> dict[str, Any]:
        """The ``packaged`` column of the release row (the API lists its ``files``)."""
        return {**self.summary, "reconciled": self.reconciled.as_dict()}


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
        """Package every release in ``packaging``; returns the ids this call packaged."""
        with self.engine.connect() as conn:
            ids = packaging.releases_to_package(conn)
        return [rid for rid in ids if self.package(rid) is not None]

    def package(self, release_id: int, force: bool = False) -> PackagedRelease | None:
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
                    done = self._package(conn, release, mark_complete=release["status"] == "packaging")
            except _Busy as exc:
                log.info("release %s: %s; trying again later", release_id, exc)
                return None
            except Exception as exc:
                log.exception("release %s: packaging failed", release_id)
                with conn.begin():
                    packaging.mark_packaging_failed(conn, release_id, f"packaging failed: {type(exc).__name__}: {exc}")
                raise
            log.info("release %s packaged in %.1f s: %s samples", release_id, time.perf_counter() - started,
                     done.samples)
            return done

    def _package(self, conn: Connection, release: dict[str, Any], mark_complete: bool) -> PackagedRelease:
        from cadforge.release.packager import package_into
        from cadforge.release.splits import assign_splits
        from cadforge.release.storage import storage_for

        rid = int(release["id"])
        root = storage_for(self.settings.storage, release["root"])
        report = reconcile_release(self.engine, release, self.settings.storage)
        if report.busy:
            raise _Busy(f"{report.busy} slot(s) are still locked by a worker")
        spec = store.spec_of(release)
        samples = [PackagedSample.from_row(r) for r in store.sample_rows(self.engine, rid)]
        attempts = [PackagedAttempt.from_row(a) for a in store.attempt_rows(self.engine, rid)]
        with conn.begin():
            targets = store.targets_of(conn, rid)
        summary = package_into(root, spec, samples, attempts, targets, workers=self.settings.packager_threads)
        done = PackagedRelease(rid, summary, report)
        with conn.begin():
            packaging.record_splits(conn, rid, assign_splits(spec, samples))
            if mark_complete:
                packaging.mark_complete(conn, rid, json.dumps(done.stored(), default=str))
        return done
