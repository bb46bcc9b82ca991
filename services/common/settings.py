"""Settings of every service, read from the environment (``CADFORGE_*``) with pydantic-settings.

One class per service; they share the connection settings of :class:`CommonSettings`:

==========================  =============================================  =================================
variable                    meaning                                        default
==========================  =============================================  =================================
CADFORGE_DATABASE_URL       SQLAlchemy URL of PostgreSQL (psycopg 3)       postgresql+psycopg://postgres@127.0.0.1:5432/cadforge
CADFORGE_BROKER_URL         Celery broker (Redis)                          redis://127.0.0.1:6379/0
CADFORGE_QUEUE              Celery queue (a Redis list of that name)       cadforge
CADFORGE_STORAGE            release storage: a folder mounted on every     ./releases
                            service, or an fsspec URL (s3://bucket/prefix;
                            AWS_ENDPOINT_URL, AWS_ACCESS_KEY_ID,
                            AWS_SECRET_ACCESS_KEY, AWS_REGION): workers
                            then upload samples, no shared mount
==========================  =============================================  =================================
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict


class CommonSettings(BaseSettings):
    """Connection settings every service needs."""

    model_config = SettingsConfigDict(env_prefix="CADFORGE_", extra="ignore")

    database_url: str = "postgresql+psycopg://postgres@127.0.0.1:5432/cadforge"
    broker_url: str = "redis://127.0.0.1:6379/0"
    queue: str = Field(default="cadforge", pattern=r"^[A-Za-z0-9_.:\-]{1,200}$")
    storage: str = "releases"
    log_level: str = "INFO"

    @field_validator("storage", mode="before")
    @classmethod
    def _storage_text(cls, value: object) -> object:
        """A path (``Path``) or a URL, kept as text (``cadforge.release.storage.storage_for`` reads it)."""
        return str(value) if isinstance(value, Path) else value


class ApiSettings(CommonSettings):
    """``cadforge api``: the REST API and the dashboard."""

    api_host: str = "127.0.0.1"
    api_port: int = Field(default=8000, ge=1, le=65535)
    api_keys: str = Field(default="", description="comma-separated keys accepted on mutating routes")
    max_samples: int = Field(default=1_000_000, ge=1, le=10_000_000, description="cap on POST /releases samples")
    rate_window_s: float = Field(default=60.0, gt=0, description="window of the samples/s rate and its ETA")
    api_max_body_bytes: int = Field(default=1_048_576, ge=1024, le=1 << 30, description="request bodies above this "
                                    "are 413, refused by Content-Length or while they are read")
    api_rate_per_s: float = Field(default=1.0, ge=0, le=1e6, description="mutating requests per second per API key "
                                  "(per client address without a valid key), token bucket; 0: no limit")
    api_rate_burst: int = Field(default=20, ge=1, le=1_000_000, description="bucket size: requests allowed at once")
    api_require_key_for_reads: bool = Field(default=False, description="every route needs a key but /healthz, the "
                                            "dashboard's page and assets, and the OpenAPI document")

    @property
    def keys(self) -> list[str]:
        return [k.strip() for k in self.api_keys.split(",") if k.strip()]


class SchedulerSettings(CommonSettings):
    """``cadforge scheduler``: plans, claims signatures and keeps the queue at a bounded depth."""

    queue_depth: int = Field(default=64, ge=1, le=100_000, description="queued (not yet started) tasks at most")
    poll_s: float = Field(default=0.5, gt=0, le=60, description="idle tick interval (a tick that dispatched runs again at once)")
    lost_grace_s: float = Field(default=10.0, gt=0, description="a queued task absent from an empty broker list "
                                                        "for this long is re-published")
    requeue_after_s: float = Field(default=1800.0, gt=0, description="re-publish a task queued this long regardless")
    reconcile_s: float = Field(default=60.0, gt=0, description="interval of the storage reconciler per release")
    restart_grace_s: float = Field(default=660.0, gt=0, description="after a database restart (which frees every slot lock), "
                                   "an attempt running since before it counts as lost only this long after it "
                                   "(the workers' hard time limit)")
    claim_signatures_in: Literal["worker", "scheduler"] = Field(
        default="worker", description="where a candidate's construction signature is computed and claimed: by the "
        "worker that runs it, holding its slot's lock (scales out with the workers; ~3 ms of Python per candidate), "
        "or by the scheduler while it plans (a duplicate is then never dispatched)")


class WorkerSettings(CommonSettings):
    """``cadforge worker``: Celery workers running candidates in the pipeline's sandbox."""

    concurrency: int = Field(default=1, ge=1, le=512)
    soft_time_limit_s: float = Field(default=600.0, gt=0, description="SoftTimeLimitExceeded: recorded as a timeout")
    time_limit_s: float = Field(default=660.0, gt=0, description="hard limit: the pool child is killed, the task redelivered")
    visibility_timeout_s: float = Field(default=900.0, gt=0, description="Redis re-delivers an unacknowledged task after this")
    max_tasks_per_child: int = Field(default=200, ge=1)
    max_deliveries: int = Field(default=3, ge=1, le=100, description="deliveries of one attempt before it counts as a crash")
    commit_delay_s: float = Field(default=0.05, ge=0, le=10, description="an accepted sample waits this long at most for the "
                                  "worker's next candidate, committed while that runs; 0: commit inside the task")
    work_dir: str = Field(default="", description="local folder of the candidates' staging when CADFORGE_STORAGE is a URL "
                          "(a folder per worker process, stale ones removed at start); empty: <tmp>/cadforge-work")

    @model_validator(mode="after")
    def _limits_ordered(self) -> WorkerSettings:
        if not self.soft_time_limit_s < self.time_limit_s < self.visibility_timeout_s:
            raise ValueError("need soft_time_limit_s < time_limit_s < visibility_timeout_s "
                             f"(got {self.soft_time_limit_s}, {self.time_limit_s}, {self.visibility_timeout_s})")
        return self


class PackagerSettings(CommonSettings):
    """``cadforge packager``: packages releases whose quotas are met and marks them complete."""

    packager_poll_s: float = Field(default=2.0, gt=0, le=600)
    packager_threads: int = Field(default=4, ge=1, le=64, description="threads reading sample folders")


SETTINGS_CLASSES: dict[str, type[CommonSettings]] = {"api": ApiSettings, "scheduler": SchedulerSettings, "worker": WorkerSettings,
                    "packager": PackagerSettings}


OTHER_VARIABLES = {"CADFORGE_HEARTBEAT_DIR", "CADFORGE_WORKER_PRELOAD"}
"""Read outside the settings classes (services.health, services.worker.tasks)."""


def environment_variables() -> set[str]:
    """Every ``CADFORGE_*`` variable a service reads (the deploy files are checked against it)."""
    names: set[str] = set(OTHER_VARIABLES)
    for cls in SETTINGS_CLASSES.values():
        prefix = cls.model_config.get("env_prefix", "")
        names.update(f"{prefix}{field}".upper() for field in cls.model_fields)
    return names
