"""The storage reconciler: staging leftovers, and committed sample folders that have no row.

A worker commits a folder (rename) and then records it; killed in between, it leaves a complete
folder without a row. Such a folder is adopted only if every file hash in its metadata verifies
and it is the folder of the slot's live attempt with the signature that attempt claimed;
anything else without a row (a corrupt or stale folder, a stray file) is removed. Every action
on a slot's folder happens under the slot's advisory lock, which a running worker holds, so the
reconciler never touches an attempt in progress.

The storage (``CADFORGE_STORAGE``) may be a bucket (:mod:`cadforge.release.storage`): a sample is then
uploaded under its final key, ``metadata.json`` last, and an uploaded prefix without a row is adopted or
removed the same way; staging folders are on each worker's local disk (there is none to clear here).
"""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from sqlalchemy import Connection, Engine

from cadforge.release.engine import STAGING_FOLDER_RE, Adoption, remove_path
from cadforge.release.engine import adopt_or_remove as adopt_folder
from cadforge.release.layout import STAGING_DIR
from cadforge.release.storage import LocalStorage, ReleaseStorage, list_files, storage_for
from services.common.store.locks import slot_lock

from .store import attempts as attempt_rows
from .store.release_store import PgReleaseStore

log = logging.getLogger("cadforge.reconcile")
RESTART_GRACE_S = 660.0
"""Default of :func:`reconcile_release`'s ``restart_grace_s`` (the workers' default hard time limit)."""


@dataclass
class ReconcileReport:
    adopted: int = 0
    removed: int = 0
    staging_removed: int = 0
    busy: int = 0

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


def adopt_or_remove(conn: Connection, attempt: dict[str, Any], folder: Path | str, worker: str = "reconciler",
                    storage: ReleaseStorage | None = None) -> Adoption:
    """Adopt ``folder`` for the live attempt ``attempt`` (a row) if it verifies, else remove it.

    ``folder``: a local sample folder, or with ``storage`` (the release's) its relpath there. The caller
    holds the slot's lock on ``conn`` (outside a transaction). Returns ``"adopted"`` or ``"removed"``
    (``"recorded"``: the slot turned out to hold a sample; nothing was touched).
    """
    done = adopt_folder(PgReleaseStore(conn, int(attempt["release_id"])), folder, int(attempt["slot"]),
                        attempt_rows.planned_of(attempt), worker, storage=storage)
    if done == "adopted":
        log.info("adopted %s (attempt %s)", folder, attempt["id"])
    elif done == "removed":
        log.info("removed %s: it does not verify or is not the live attempt's folder", folder)
    return done


def _staging(engine: Engine, rid: int, root: Path, restart_grace_s: float, report: ReconcileReport) -> None:
    """Remove the staging leftovers of attempts whose slot lock is free (none in doubt after a restart)."""
    staging = root / STAGING_DIR
    if not staging.is_dir():
        return
    with engine.connect() as conn:
        in_doubt = attempt_rows.slots_in_doubt(conn, rid, restart_grace_s)
    for entry in sorted(staging.iterdir()):
        m = STAGING_FOLDER_RE.match(entry.name)
        if m is None:
            remove_path(entry)
            report.staging_removed += 1
            continue
        if int(m.group(1)) in in_doubt:
            report.busy += 1
            continue
        with slot_lock(engine, rid, int(m.group(1))) as conn:
            if conn is None:
                report.busy += 1
                continue
            remove_path(entry)
            report.staging_removed += 1


def reconcile_release(engine: Engine, release: dict[str, Any], storage: Path | str,
                      restart_grace_s: float = RESTART_GRACE_S) -> ReconcileReport:
    """One pass over a release (a folder, or a bucket's prefix): staging leftovers, then shard entries
    without a sample row.

    A staging folder of an attempt that was running when the database restarted is left alone for
    ``restart_grace_s`` (the restart freed its slot lock, but its worker may still be writing it).
    """
    report = ReconcileReport()
    rid = int(release["id"])
    root = storage_for(storage, release["root"])
    if isinstance(root, LocalStorage):
        if not root.root.is_dir():
            return report
        _staging(engine, rid, root.root, restart_grace_s, report)
    with engine.connect() as conn:
        recorded = attempt_rows.recorded_relpaths(conn, rid)
    for slot, folder in root.unrecorded(recorded):
        if slot is None:
            root.remove(folder)
            report.removed += 1
            continue
        with slot_lock(engine, rid, slot) as conn:
            if conn is None:
                report.busy += 1
                continue
            with conn.begin():
                has_sample, live = attempt_rows.live_attempt(conn, rid, slot)
            if has_sample:
                continue  # recorded meanwhile
            done = adopt_or_remove(conn, live, folder, storage=root) if live is not None else None
            if done == "adopted":
                report.adopted += 1
            elif done != "recorded":  # a recorded folder (a sample row appeared meanwhile) is kept
                root.remove(folder)
                report.removed += 1
    return report


def orphans(engine: Engine, release: dict[str, Any], storage: Path | str) -> dict[str, list[str]]:
    """Partial folders (staging entries; on a bucket: sample prefixes without ``metadata.json``) and orphans
    (shard entries without a row; rows without a folder)."""
    rid = int(release["id"])
    root = storage_for(storage, release["root"])
    with engine.connect() as conn:
        recorded = attempt_rows.recorded_relpaths(conn, rid)
    on_disk = {f"{shard}/{name}" for shard, is_dir, children in root.shard_entries() if is_dir for name, _ in children}
    if isinstance(root, LocalStorage):
        staging = root.root / STAGING_DIR
        partial = sorted(p.name for p in staging.iterdir()) if staging.is_dir() else []
    else:
        partial = sorted(rel for rel in on_disk if "metadata.json" not in list_files(root.path(rel)))
    return {"partial": partial, "unrecorded": sorted(on_disk - recorded), "missing": sorted(recorded - on_disk)}
