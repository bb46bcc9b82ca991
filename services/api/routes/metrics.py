"""``/metrics``: Prometheus metrics (the registry of :mod:`services.api.metrics`)."""

from __future__ import annotations

from fastapi import APIRouter, Response
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

from ..deps import MetricsDep

router = APIRouter()


@router.get("/metrics", response_class=Response, responses={200: {"content": {"text/plain": {}}}})
def metrics(http: MetricsDep) -> Response:
    """Prometheus metrics."""
    return Response(generate_latest(http.registry), media_type=CONTENT_TYPE_LATEST)
