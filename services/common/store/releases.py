"""Release rows (``releases``, ``quotas``): create, read, start, cancel, hand off to packaging.

Every function that changes state runs inside the caller's transaction (a ``Connection`` in a
``begin()`` block) and conditions its updates on the current status, so a duplicate or late
caller changes nothing.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from sqlalchemy import Connection, text

from cadforge.errors import ReleaseNotFound
from cadforge.release.planner import level_targets, planner_for
from cadforge.release.spec import ReleaseSpec
from services.common.store.locks import notify_release


def release_dir(storage: Path, root: str) -> Path:
    return Path(storage) / root


def create_release(conn: Connection, spec: ReleaseSpec) -> int:
    """Insert a pending release with its per-level quotas; returns its id."""
    spec_json = spec.canonical_json()
    rid = conn.execute(text(
        "INSERT INTO releases (name, spec, spec_json, samples, status, root) "
        "VALUES (:name, CAST(:spec AS jsonb), :spec_json, :samples, 'pending', '') RETURNING id"),
        {"name": spec.name, "spec": spec_json, "spec_json": spec_json, "samples": spec.samples}).scalar_one()
    conn.execute(text("UPDATE releases SET root = :root WHERE id = :id"), {"root": f"release-{rid:06d}", "id": rid})
    targets = level_targets(spec.samples, spec.quotas)
    conn.execute(text("INSERT INTO quotas (release_id, level, target) VALUES (:r, :l, :t)"),
                 [{"r": rid, "l": lvl, "t": n} for lvl, n in targets.items()])
    notify_release(conn, rid)
    return int(rid)


def get_release(conn: Connection, release_id: int) -> dict[str, Any]:
    row = conn.execute(text("SELECT * FROM releases WHERE id = :id"), {"id": release_id}).mappings().first()
    if row is None:
        raise ReleaseNotFound(release_id)
    return dict(row)


def start_release(conn: Connection, release_id: int) -> bool:
    """pending -> running: create the slots (levels from the deterministic planner). False if already started."""
    row = conn.execute(text("UPDATE releases SET status = 'running', started_at = now(), updated_at = now() "
                            "WHERE id = :id AND status = 'pending' RETURNING spec_json"), {"id": release_id}).first()
    if row is None:
        return False
    planner = planner_for(row[0])
    conn.execute(text("INSERT INTO slots (release_id, slot, level) "
                      "SELECT :r, t.slot, t.level FROM unnest(CAST(:levels AS smallint[])) WITH ORDINALITY AS t(level, slot)"),
                 {"r": release_id, "levels": list(planner.slot_levels)})
    return True


def cancel_release(conn: Connection, release_id: int) -> str | None:
    """Cancel a pending or running release; returns the new status, or None when it cannot be cancelled."""
    row = conn.execute(text("UPDATE releases SET status = 'cancelled', updated_at = now() "
                            "WHERE id = :id AND status IN ('pending', 'running') RETURNING status"),
                       {"id": release_id}).first()
    if row is None:
        return None
    notify_release(conn, release_id)
    conn.execute(text("UPDATE attempts SET status = 'cancelled', outcome = 'cancelled', finished_at = now() "
                      "WHERE release_id = :id AND status = 'queued'"), {"id": release_id})
    return str(row[0])


# hand-off to packaging ----------------------------------------------------------------------------
def hand_off_if_quotas_met(conn: Connection, release_id: int) -> bool:
    """running -> packaging when every level's quota is met; True when this call moved it."""
    return conn.execute(text(
        "UPDATE releases SET status = 'packaging', quotas_met_at = now(), updated_at = now() "
        "WHERE id = :r AND status = 'running' AND (SELECT sum(accepted) = sum(target) AND sum(target) > 0 "
        "FROM quotas WHERE release_id = :r) RETURNING id"), {"r": release_id}).first() is not None


def targets_of(conn: Connection, release_id: int) -> dict[int, int]:
    return {int(lvl): int(t) for lvl, t in conn.execute(
        text("SELECT level, target FROM quotas WHERE release_id = :r ORDER BY level"), {"r": release_id})}


def spec_of(release: Mapping[str, Any]) -> ReleaseSpec:
    return ReleaseSpec.model_validate_json(release["spec_json"])
