"""Prometheus metrics: HTTP counters of this process, and release/queue gauges read from the database at scrape."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass

from prometheus_client import CollectorRegistry, Counter, Histogram
from prometheus_client.core import GaugeMetricFamily, Metric
from redis import Redis
from sqlalchemy import Engine

from services.common.store import views

log = logging.getLogger("cadforge.api")


class StateCollector:
    """Gauges of the shared state: releases by status, samples, attempts by status, failures, queue lengths."""

    def __init__(self, engine: Engine, redis_client: Redis, queue: str):
        self.engine, self.redis, self.queue = engine, redis_client, queue

    def collect(self) -> Iterator[Metric]:
        releases = GaugeMetricFamily("cadforge_releases", "releases by status", labels=["status"])
        samples = GaugeMetricFamily("cadforge_samples_accepted", "accepted samples of releases by status",
                                    labels=["status"])
        attempts = GaugeMetricFamily("cadforge_attempts", "attempts by status", labels=["status"])
        failures = GaugeMetricFamily("cadforge_failures", "failures by reason", labels=["reason"])
        queued = GaugeMetricFamily("cadforge_queue_depth", "attempts queued in the database, not yet started")
        broker = GaugeMetricFamily("cadforge_broker_queue_length", "messages waiting in the broker list",
                                   labels=["queue"])
        try:
            with self.engine.connect() as conn:
                counts = views.state_counts(conn)
            for family, values in ((releases, counts.releases), (samples, counts.accepted), (attempts, counts.attempts),
                                   (failures, counts.failures)):
                for label, n in values.items():
                    family.add_metric([label], n)
            queued.add_metric([], counts.attempts.get("queued", 0))
        except Exception as exc:  # a scrape never fails on the database
            log.warning("metrics: database unavailable: %s", exc)
        yield from (releases, samples, attempts, failures, queued)
        try:
            broker.add_metric([self.queue], int(self.redis.llen(self.queue)))
        except Exception as exc:
            log.warning("metrics: broker unavailable: %s", exc)
        yield broker


@dataclass(frozen=True)
class HttpMetrics:
    """The registry served at ``/metrics`` and the HTTP counters the request middleware updates."""

    registry: CollectorRegistry
    requests: Counter
    latency: Histogram


def make_registry(engine: Engine, redis_client: Redis, queue: str) -> HttpMetrics:
    registry = CollectorRegistry(auto_describe=False)
    requests = Counter("cadforge_http_requests", "HTTP requests", ["method", "route", "status"], registry=registry)
    latency = Histogram("cadforge_http_request_seconds", "HTTP request latency", ["method", "route"], registry=registry)
    registry.register(StateCollector(engine, redis_client, queue))
    return HttpMetrics(registry, requests, latency)
