"""The Celery application (Redis broker, no result backend) and the broker queue's length."""

from __future__ import annotations

import base64
import json
import os
import re
import socket
import uuid
from typing import TYPE_CHECKING, Any

from celery import Celery

from .settings import CommonSettings, WorkerSettings

if TYPE_CHECKING:
    from redis import Redis

TASK_NAME = "cadforge.run_attempt"
"""The one task: ``run_attempt(attempt_id)``; messages carry the attempt id only."""


def make_celery(settings: CommonSettings, include: tuple[str, ...] = ()) -> Celery:
    """A Celery app configured for at-least-once delivery that the database makes exactly-once.

    acks_late + task_reject_on_worker_lost: a task whose worker dies is delivered again, and the
    attempt's ``deliveries`` counter in PostgreSQL caps how often; prefetch 1: a worker holds only
    the task it runs; soft/hard time limits below the Redis visibility timeout, so Redis never
    re-delivers a task that is still allowed to run.
    """
    worker = settings if isinstance(settings, WorkerSettings) else None
    app = Celery("cadforge", broker=settings.broker_url, include=list(include))
    conf: dict[str, Any] = dict(
        broker_connection_retry_on_startup=True,
        broker_connection_max_retries=None,
        broker_pool_limit=4,
        task_ignore_result=True,
        task_store_errors_even_if_ignored=False,
        result_backend=None,
        task_serializer="json",
        accept_content=["json"],
        task_default_queue=settings.queue,
        task_create_missing_queues=True,
        task_acks_late=True,
        task_reject_on_worker_lost=True,
        task_acks_on_failure_or_timeout=True,
        worker_prefetch_multiplier=1,
        worker_disable_prefetch=True,
        worker_cancel_long_running_tasks_on_connection_loss=False,
        worker_hijack_root_logger=False,
        worker_send_task_events=False,
        task_send_sent_event=False,
        task_routes={TASK_NAME: {"queue": settings.queue}},
        broker_transport_options={"visibility_timeout": int(worker.visibility_timeout_s) if worker else 900},
    )
    if worker is not None:
        conf.update(task_soft_time_limit=worker.soft_time_limit_s, task_time_limit=worker.time_limit_s,
                    worker_max_tasks_per_child=worker.max_tasks_per_child, worker_concurrency=worker.concurrency)
    app.conf.update(conf)
    return app


_TASK_ID = re.compile(r"^attempt-(\d+)-")
MAX_SCAN = 100_000


def task_id(attempt_id: int, nonce: uuid.UUID | None = None) -> str:
    """The Celery task id of one publication of an attempt (``attempt-<id>-<nonce>``)."""
    return f"attempt-{int(attempt_id)}-{(nonce or uuid.uuid4()).hex[:12]}"


UNACKED_KEY = "unacked"
"""kombu's Redis hash of delivered, unacknowledged messages (reserved or running)."""


def waiting_attempt_ids(redis_client: Redis, queue: str) -> set[int] | None:
    """Attempt ids of the broker's messages for ``queue``: waiting in its list or delivered and not
    yet acknowledged; None when they cannot be read.

    Both are about as long as the scheduler's queue depth plus the running workers, so reading
    them is cheap; an entry that is not a kombu JSON message of our task makes the answer unknown.
    """
    if redis_client.llen(queue) > MAX_SCAN or redis_client.hlen(UNACKED_KEY) > MAX_SCAN:
        return None
    ids: set[int] = set()
    for raw in redis_client.lrange(queue, 0, MAX_SCAN):
        aid = _attempt_of(raw)
        if aid is None:
            return None
        ids.add(aid)
    for raw in redis_client.hvals(UNACKED_KEY):
        try:
            message, _exchange, routing_key = json.loads(raw)
        except (ValueError, TypeError):
            return None
        if routing_key != queue:
            continue
        aid = _attempt_of(json.dumps(message))
        if aid is None:
            return None
        ids.add(aid)
    return ids


def _attempt_of(raw: bytes | str) -> int | None:
    try:
        message = json.loads(raw)
        headers = message["headers"]
        match = _TASK_ID.match(str(headers.get("id", "")))
        if match:
            return int(match.group(1))
        if headers.get("task") == TASK_NAME and message.get("content-type") == "application/json":
            body = message["body"]
            if message.get("properties", {}).get("body_encoding") == "base64":
                body = base64.b64decode(body)
            args = json.loads(body)[0]
            return int(args[0])
    except (ValueError, KeyError, TypeError, IndexError, AttributeError):
        return None
    return None


_ID, _TID, _BODY, _TAG = "@@aid@@", "@@tid@@", "@@body@@", "@@tag@@"  # the template's slots (never JSON-escaped)
_BODY_JSON = json.dumps([[0], {}, {"callbacks": None, "errbacks": None, "chain": None, "chord": None}]).replace(
    "[[0]", f"[[{_ID}]", 1)


class TaskPublisher:
    """Publishes ``run_attempt(attempt_id)`` messages for many attempts with one Redis command.

    Each message is the one Celery's ``send_task`` writes for the task (Celery's message protocol 2 in
    kombu's Redis envelope, as :func:`waiting_attempt_ids` reads it; JSON body, no result), pushed on
    the queue's list in the order given, so workers receive them as if sent one by one. Building them
    here costs ~0.05 ms per message where ``send_task`` costs ~1.4 ms and a round trip each.
    """

    def __init__(self, redis_client: Redis, queue: str):
        self.redis, self.queue = redis_client, queue
        self.origin = f"gen{os.getpid()}@{socket.gethostname()}"
        self.reply_to = str(uuid.uuid4())
        self._template = self._build(_ID, _TID, _BODY, _TAG)  # every message but its id, task id, body and tag

    def _build(self, attempt_id: int | str, tid: str, body: str, tag: str) -> str:
        headers: dict[str, Any] = {"lang": "py", "task": TASK_NAME, "id": tid, "shadow": None, "eta": None, "expires": None,
                   "group": None, "group_index": None, "retries": 0, "timelimit": [None, None], "root_id": tid,
                   "parent_id": None, "argsrepr": f"[{attempt_id}]", "kwargsrepr": "{}", "origin": self.origin,
                   "ignore_result": None, "replaced_task_nesting": 0, "stamped_headers": None, "stamps": {}}
        return json.dumps({
            "body": body, "content-encoding": "utf-8",
            "content-type": "application/json", "headers": headers,
            "properties": {"correlation_id": tid, "reply_to": self.reply_to, "delivery_mode": 2,
                           "delivery_info": {"exchange": "", "routing_key": self.queue}, "priority": 0,
                           "body_encoding": "base64", "delivery_tag": tag}})

    def message(self, attempt_id: int) -> str:
        """The message of one publication of ``attempt_id``: the publisher's template with this id, a fresh
        task id and delivery tag, and the base64 body ``[[attempt_id], {}, {...}]``."""
        aid, nonce = int(attempt_id), uuid.uuid4()
        body = base64.b64encode(_BODY_JSON.replace(_ID, str(aid)).encode()).decode()
        return (self._template.replace(_TID, task_id(aid, nonce)).replace(_ID, str(aid))
                .replace(_BODY, body).replace(_TAG, str(nonce)))

    def publish(self, attempt_ids: list[int]) -> None:
        """Push one message per attempt (raises the broker's error; then nothing or all of them was sent)."""
        if attempt_ids:
            self.redis.lpush(self.queue, *[self.message(a) for a in attempt_ids])


def queue_length(redis_client: Redis, queue: str) -> int:
    """Messages waiting in the broker list of ``queue`` (what the KEDA ScaledObject scales on)."""
    return int(redis_client.llen(queue))


def redis_client(url: str) -> Redis:
    import redis

    return redis.Redis.from_url(url, socket_timeout=5, socket_connect_timeout=5, health_check_interval=30)
