"""Hand-off: a running release whose quotas are met goes to ``packaging`` (the packager's), one whose
open slots are all exhausted to ``incomplete``."""

from __future__ import annotations

import logging

from sqlalchemy import Engine

from services.common.store import scheduling, slots
from services.common.store.releases import hand_off_if_quotas_met

log = logging.getLogger("cadforge.scheduler")


def handoff(engine: Engine, release_id: int) -> str | None:
    """running -> packaging when every quota is met; -> incomplete when no slot can still be filled."""
    with engine.begin() as conn:
        if hand_off_if_quotas_met(conn, release_id):
            log.info("release %s: quotas met, handed to the packager", release_id)
            return "packaging"
        if slots.has_open(conn, release_id):  # an index probe: no count of a large release's slots each tick
            return None
        exhausted = slots.exhausted_count(conn, release_id)
        if exhausted and scheduling.mark_incomplete(conn, release_id, f"{exhausted} slot(s) exhausted their attempts"):
            log.warning("release %s incomplete: %d slot(s) exhausted", release_id, exhausted)
            return "incomplete"
    return None
