"""``/releases``: create, list, progress of one, cancel.

:data:`writes` needs an API key always; :data:`reads` only with ``CADFORGE_API_REQUIRE_KEY_FOR_READS``
(``create_app`` includes each with its guard).
"""

from __future__ import annotations

import math
from datetime import datetime, timedelta, timezone
from typing import Annotated, Any, Optional

from fastapi import APIRouter, HTTPException, Query, Response
from fastapi.exceptions import RequestValidationError
from sqlalchemy import Connection

from cadforge.geometry.view_set import VIEW_NAMES
from services.common import store
from services.common.store import views

from ..deps import NOT_FOUND, ConnDep, EngineDep, ReleaseId, SettingsDep, release_or_404
from ..schemas import (
    LevelProgress,
    RecentSample,
    ReleaseCreated,
    ReleaseDetail,
    ReleaseList,
    ReleaseRequest,
    ReleaseSummary,
    ThroughputPoint,
)

ISO_VIEW = next(v for v in VIEW_NAMES if "iso" in v)

writes = APIRouter()
reads = APIRouter()


@writes.post("/releases", status_code=201, response_model=ReleaseCreated,
             responses={422: {"description": "invalid spec; the message names the field"}})
def create(body: ReleaseRequest, response: Response, settings: SettingsDep, engine: EngineDep) -> ReleaseCreated:
    """Create a release from its spec; the scheduler starts it."""
    if body.samples > settings.max_samples:
        raise RequestValidationError([{"type": "less_than_equal", "loc": ("body", "samples"),
                                       "msg": f"Input should be less than or equal to {settings.max_samples} "
                                              "(the service's cap)", "input": body.samples,
                                       "ctx": {"le": settings.max_samples}}])
    with engine.begin() as conn:
        rid = store.create_release(conn, body.to_spec())
    response.headers["Location"] = f"/releases/{rid}"
    return ReleaseCreated(id=rid, status="pending", url=f"/releases/{rid}")


@reads.get("/releases", response_model=ReleaseList)
def list_releases(conn: ConnDep, limit: Annotated[int, Query(ge=1, le=1000)] = 100,
                  status: Annotated[Optional[str], Query(pattern=r"^[a-z]{1,20}$")] = None) -> ReleaseList:
    """Releases, newest first."""
    return ReleaseList(releases=[ReleaseSummary.model_validate(r, from_attributes=True)
                                 for r in views.list_releases(conn, status, limit)])


@reads.get("/releases/{release_id}", response_model=ReleaseDetail, responses=NOT_FOUND)
def detail(release_id: ReleaseId, conn: ConnDep, settings: SettingsDep) -> ReleaseDetail:
    """Status, per-level progress, rate, ETA, failures by reason, active workers, throughput, recent samples."""
    return release_detail(conn, release_id, settings.rate_window_s)


@writes.post("/releases/{release_id}/cancel", response_model=ReleaseSummary,
             responses={**NOT_FOUND, 409: {"description": "the release is finished"}})
def cancel(release_id: ReleaseId, engine: EngineDep, settings: SettingsDep) -> ReleaseSummary:
    """Cancel a pending or running release (queued tasks are dropped; workers finish what they run)."""
    with engine.begin() as conn:
        release_or_404(conn, release_id)
        if store.cancel_release(conn, release_id) is None:
            status = store.get_release(conn, release_id)["status"]
            raise HTTPException(409, f"release {release_id} is {status}; only pending or running releases "
                                     "can be cancelled")
    with engine.connect() as conn:
        d = release_detail(conn, release_id, settings.rate_window_s)
    return ReleaseSummary(**{k: getattr(d, k) for k in ReleaseSummary.model_fields})


def _rate_and_eta(release: dict[str, Any], accepted: int, recent_n: int, elapsed: float | None,
                  window_s: float) -> tuple[float, float | None]:
    """Accepted samples/s (over the window while it runs, over its whole run once finished) and the ETA."""
    span = min(window_s, elapsed) if elapsed else None
    rate = recent_n / span if span and span > 0 else 0.0
    if release["status"] not in ("pending", "running") and elapsed:
        rate = accepted / elapsed if elapsed > 0 else 0.0
    remaining = release["samples"] - accepted
    eta = remaining / rate if rate > 0 and remaining > 0 and release["status"] == "running" else (0.0 if remaining == 0 else None)
    return rate, eta


def _throughput(conn: Connection, release_id: int, started: datetime, elapsed: float | None) -> list[ThroughputPoint]:
    bucket = max(2.0, math.ceil((elapsed or 1.0) / 40.0))
    return [ThroughputPoint(t=float(b) * bucket, samples=n, rate=round(n / bucket, 4))
            for b, n in views.samples_per_bucket(conn, release_id, started, bucket)]


def release_detail(conn: Connection, release_id: int, window_s: float = 60.0) -> ReleaseDetail:
    """Everything ``GET /releases/{id}`` and the dashboard show, from the database."""
    r = release_or_404(conn, release_id)
    levels = [LevelProgress(level=c.level, target=c.target, accepted=c.accepted,
                            share=round(c.accepted / c.target, 6) if c.target else 1.0)
              for c in views.level_counts(conn, release_id)]
    accepted = sum(level.accepted for level in levels)
    now = datetime.now(timezone.utc)
    started = r["started_at"]
    end = r["quotas_met_at"] or r["completed_at"] or now
    elapsed = (end - started).total_seconds() if started else None
    window_end = end if r["status"] not in ("pending", "running") else now
    recent_n = views.samples_since(conn, release_id, window_end - timedelta(seconds=window_s))
    rate, eta = _rate_and_eta(r, accepted, recent_n, elapsed, window_s)
    attempts = views.attempt_counts(conn, release_id)
    throughput = _throughput(conn, release_id, started, elapsed) if started and accepted else []
    recent = [RecentSample(sample_id=s.sample_id, level=s.level, template=s.template,
                           image=f"/releases/{release_id}/files/{s.relpath}/images/canonical/{ISO_VIEW}")
              for s in views.recent_samples(conn, release_id)]
    files = list((r["packaged"] or {}).get("files", [])) if r["status"] == "complete" else []
    return ReleaseDetail(
        id=r["id"], name=r["name"], status=r["status"], samples=r["samples"], accepted=accepted,
        created_at=r["created_at"], started_at=started, completed_at=r["completed_at"], spec=r["spec"],
        levels=levels, rate=round(rate, 4), eta_s=round(eta, 1) if eta is not None else None,
        elapsed_s=round(elapsed, 3) if elapsed is not None else None, attempts=attempts,
        failures=views.failure_counts(conn, release_id), active_workers=views.active_workers(conn, release_id),
        queued=attempts.get("queued", 0), throughput=throughput, recent=recent, error=r["error"], files=files)
