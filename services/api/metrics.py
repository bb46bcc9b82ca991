"""Prometheus metrics: HTTP counters of this process, and release/queue gauges read from the database at scrape."""

from __future__ import annotations

import logging

from prometheus_client import CollectorRegistry, Counter, Histogram
from prometheus_client.core import GaugeMetricFamily
from sqlalchemy import text

log = logging.getLogger("cadforge.api")


class StateCollector:
    """Gauges of the shared state: releases by status, samples, attempts by status, failures, queue lengths."""

    def __init__(self, engine, redis_client, queue: str):
        self.engine, self.redis, self.queue = engine, redis_client, queue

    def collect(self):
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
                for status, n in conn.execute(text("SELECT status, count(*) FROM releases GROUP BY status")):
                    releases.add_metric([status], n)
                for status, n in conn.execute(text(
                        "SELECT r.status, coalesce(sum(q.accepted), 0) FROM releases r JOIN quotas q "
                        "ON q.release_id = r.id GROUP BY r.status")):
                    samples.add_metric([status], float(n))
                n_queued = 0
                for status, n in conn.execute(text("SELECT status, count(*) FROM attempts GROUP BY status")):
                    attempts.add_metric([status], n)
                    n_queued = n if status == "queued" else n_queued
                queued.add_metric([], n_queued)
                for reason, n in conn.execute(text("SELECT reason, count(*) FROM failures GROUP BY reason")):
                    failures.add_metric([reason], n)
        except Exception as exc:  # a scrape never fails on the database
            log.warning("metrics: database unavailable: %s", exc)
        yield from (releases, samples, attempts, failures, queued)
        try:
            broker.add_metric([self.queue], int(self.redis.llen(self.queue)))
        except Exception as exc:
            log.warning("metrics: broker unavailable: %s", exc)
        yield broker


def make_registry(engine, redis_client, queue: str):
    registry = CollectorRegistry(auto_describe=False)
    requests = Counter("cadforge_http_requests", "HTTP requests", ["method", "route", "status"], registry=registry)
    latency = Histogram("cadforge_http_request_seconds", "HTTP request latency", ["method", "route"], registry=registry)
    registry.register(StateCollector(engine, redis_client, queue))
    return registry, requests, latency
