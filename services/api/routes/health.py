"""``/healthz``: 200 while the database answers, the broker's state alongside (503 when the database is down)."""

from __future__ import annotations

import logging

from fastapi import APIRouter, Response

from services.common.store import views

from ..deps import EngineDep, RedisDep
from ..schemas import Health

log = logging.getLogger("cadforge.api")
router = APIRouter()


@router.get("/healthz", response_model=Health, responses={503: {"description": "the database is unreachable"}})
def healthz(response: Response, engine: EngineDep, redis: RedisDep) -> Health:
    """200 while the database answers (the broker's state is reported alongside)."""
    database = broker = False
    try:
        with engine.connect() as conn:
            database = views.database_answers(conn)
    except Exception as exc:
        log.warning("healthz: database: %s", exc)
    try:
        broker = bool(redis.ping())
    except Exception as exc:
        log.warning("healthz: broker: %s", exc)
    if not database:
        response.status_code = 503
    return Health(status="ok" if database and broker else "degraded" if database else "down",
                  database=database, broker=broker)
