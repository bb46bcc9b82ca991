"""The storage reconciler: staging leftovers, and committed sample folders that have no row.

A worker commits a folder (rename) and then records it; killed in between, it leaves a complete
folder without a row. Such a folder is adopted only if every file hash in its metadata verifies
and it is the folder of the slot's live attempt with the signature that attempt claimed;
anything else without a row (a corrupt or stale folder, a stray file) is removed. Every action
on a slot's folder happens under the slot's advisory lock, which a running worker holds, so the
reconciler never touches an attempt in progress.
"""

from __future__ import annotations

import logging
import re
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path

from sqlalchemy import Connection, Engine, text

from cadforge.release.embedded import verified_metadata
from cadforge.release.layout import STAGING_DIR, sample_relpath

from . import store
from .db import slot_lock
from .models import FINAL_ATTEMPT_STATUSES

log = logging.getLogger("cadforge.reconcile")
_SAMPLE_RE = re.compile(r"^cf_(\d{7,})$")
_STAGING_RE = re.compile(r"^cf_(\d{7,})\.a\d+$")
RESTART_GRACE_S = 660.0
"""Default of :func:`reconcile_release`'s ``restart_grace_s`` (the workers' default hard time limit)."""


@dataclass
class ReconcileReport:
    adopted: int = 0
    removed: int = 0
    staging_removed: int = 0
    busy: int = 0

    def as_dict(self) -> dict:
        return asdict(self)


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


def adopt_or_remove(conn: Connection, attempt: dict, root: Path, folder: Path) -> str:
    """Adopt ``folder`` for the live attempt ``attempt`` if it verifies, else remove it.

    The caller holds the slot's lock on ``conn`` (outside a transaction). Returns ``"adopted"``
    or ``"removed"`` (``"recorded"``: the slot turned out to hold a sample; nothing was touched).
    """
    slot = attempt["slot"]
    meta = verified_metadata(folder)
    relpath = sample_relpath(slot)
    fits = (meta is not None and meta.get("index") == slot and meta.get("relpath") == relpath
            and meta.get("attempt") == attempt["attempt"] and meta.get("template") == attempt["template"]
            and attempt.get("signature") in (None, meta.get("hashes", {}).get("signature")))
    if fits:
        summary = {"sample_id": meta["sample_id"], "relpath": relpath, "level": meta["level"],
                   "template": meta["template"], "category": meta["category"], "hashes": meta["hashes"],
                   "timings": meta.get("timings", {})}
        with conn.begin():
            live = store.lock_attempt(conn, attempt["id"])
            if live is not None and live["status"] not in FINAL_ATTEMPT_STATUSES and live["slot_status"] != "done":
                outcome = store.record_accepted(conn, live, summary, "reconciler", None,
                                                f"{live['root']}/{relpath}")
                if outcome == "accepted":
                    log.info("adopted %s (attempt %s)", relpath, attempt["id"])
                    return "adopted"
                if outcome == "duplicate":
                    return "recorded"  # the slot holds a sample (this folder): never remove it
    log.info("removing %s: %s", folder, "it does not verify" if meta is None else "not the live attempt's folder")
    _remove(folder)
    return "removed"


def reconcile_release(engine: Engine, release: dict, storage: Path,
                      restart_grace_s: float = RESTART_GRACE_S) -> ReconcileReport:
    """One pass over a release folder: staging leftovers, then shard folders without a sample row.

    A staging folder of an attempt that was running when the database restarted is left alone for
    ``restart_grace_s`` (the restart freed its slot lock, but its worker may still be writing it).
    """
    report = ReconcileReport()
    rid = int(release["id"])
    root = store.release_dir(storage, release["root"])
    if not root.is_dir():
        return report
    staging = root / STAGING_DIR
    if staging.is_dir():
        with engine.connect() as conn:
            in_doubt = store.slots_in_doubt(conn, rid, restart_grace_s)
        for entry in sorted(staging.iterdir()):
            m = _STAGING_RE.match(entry.name)
            if m is None:
                _remove(entry)
                report.staging_removed += 1
                continue
            if int(m.group(1)) in in_doubt:
                report.busy += 1
                continue
            with slot_lock(engine, rid, int(m.group(1))) as conn:
                if conn is None:
                    report.busy += 1
                    continue
                _remove(entry)
                report.staging_removed += 1
    with engine.connect() as conn:
        recorded = {r[0] for r in conn.execute(text("SELECT relpath FROM samples WHERE release_id = :r"), {"r": rid})}
    for shard in sorted(root.glob("shard_*")):
        if not shard.is_dir():
            _remove(shard)
            report.removed += 1
            continue
        for folder in sorted(shard.iterdir()):
            rel = f"{shard.name}/{folder.name}"
            if rel in recorded:
                continue
            m = _SAMPLE_RE.match(folder.name)
            if m is None or not folder.is_dir() or sample_relpath(int(m.group(1))) != rel:
                _remove(folder)
                report.removed += 1
                continue
            slot = int(m.group(1))
            with slot_lock(engine, rid, slot) as conn:
                if conn is None:
                    report.busy += 1
                    continue
                with conn.begin():
                    row = conn.execute(text(
                        "SELECT s.status AS slot_status, s.attempt_id, "
                        "  EXISTS (SELECT 1 FROM samples x WHERE x.release_id = s.release_id AND x.slot = s.slot) AS has "
                        "FROM slots s WHERE s.release_id = :r AND s.slot = :s"), {"r": rid, "s": slot}).mappings().first()
                    live = None
                    if row is not None and row["has"]:
                        continue  # recorded meanwhile
                    if row is not None and row["attempt_id"] is not None:
                        live = conn.execute(text("SELECT a.*, r.root FROM attempts a JOIN releases r ON r.id = a.release_id "
                                                 "WHERE a.id = :id"), {"id": row["attempt_id"]}).mappings().first()
                        live = dict(live) if live and live["status"] not in FINAL_ATTEMPT_STATUSES else None
                if live is not None and adopt_or_remove(conn, live, root, folder) == "adopted":
                    report.adopted += 1
                    continue
                _remove(folder)
                report.removed += 1
    return report


def orphans(engine: Engine, release: dict, storage: Path) -> dict:
    """Partial folders (staging entries) and orphans (shard entries without a row; rows without a folder)."""
    rid = int(release["id"])
    root = store.release_dir(storage, release["root"])
    with engine.connect() as conn:
        recorded = {r[0] for r in conn.execute(text("SELECT relpath FROM samples WHERE release_id = :r"), {"r": rid})}
    on_disk = {f"{f.parent.name}/{f.name}" for f in root.glob("shard_*/*")}
    staging = root / STAGING_DIR
    return {"partial": sorted(p.name for p in staging.iterdir()) if staging.is_dir() else [],
            "unrecorded": sorted(on_disk - recorded), "missing": sorted(recorded - on_disk)}
