"""Request and response models of the API."""

from __future__ import annotations

from typing import Any, Optional

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from cadforge.release.spec import ReleaseSpec
from services.common.store.views import ReleaseRow


class ReleaseRequest(ReleaseSpec):
    """The body of ``POST /releases``: the library's :class:`ReleaseSpec` (unknown fields refused),
    with non-finite numbers refused and unknown template names reported on the ``templates`` field."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False,
                              json_schema_extra={"examples": [{"name": "demo", "samples": 100, "seed": 0,
                                                               "quotas": [3, 17, 55, 25], "splits": [80, 10, 10]}]})

    @field_validator("templates")
    @classmethod
    def _known_templates(cls, value: Optional[list[str]]) -> Optional[list[str]]:
        if value is None:
            return value
        from cadforge.templates import all_templates

        known = {t.name for t in all_templates()}
        unknown = [t for t in value if t not in known]
        if unknown:
            raise ValueError(f"unknown template(s): {', '.join(unknown[:10])}; known: {', '.join(sorted(known))}")
        if len(set(value)) != len(value):
            raise ValueError("templates must not repeat")
        return value

    @model_validator(mode="after")
    def _no_empty_split(self) -> ReleaseRequest:
        """A non-zero split share that rounds to no sample is refused (422 naming the split), as
        ``cadforge generate`` refuses it: the packaged release would fail ``cadforge verify``."""
        from cadforge.release.splits import check_split_sizes

        check_split_sizes(self)  # EmptySplitError is a ValueError: pydantic reports it on the body
        return self

    def to_spec(self) -> ReleaseSpec:
        return ReleaseSpec.model_validate(self.model_dump())


class ReleaseCreated(BaseModel):
    id: int
    status: str
    url: str


class LevelProgress(BaseModel):
    level: int
    target: int
    accepted: int
    share: float = Field(description="accepted / target")


class ThroughputPoint(BaseModel):
    t: float = Field(description="seconds since the release started (bucket start)")
    samples: int
    rate: float = Field(description="samples/s within the bucket")


class RecentSample(BaseModel):
    sample_id: str
    level: int
    template: str
    image: str = Field(description="URL of its isometric view")


class ReleaseSummary(ReleaseRow):
    pass  # the store's row (its fields); no docstring, so the OpenAPI schema has no description


class ReleaseDetail(ReleaseSummary):
    spec: dict[str, Any]
    levels: list[LevelProgress]
    rate: float = Field(description="accepted samples/s over the rate window")
    eta_s: Optional[float] = Field(None, description="seconds to go at the current rate")
    elapsed_s: Optional[float] = None
    attempts: dict[str, int]
    failures: dict[str, int] = Field(description="failures by reason (lost deliveries as worker_lost)")
    active_workers: list[str]
    queued: int
    throughput: list[ThroughputPoint]
    recent: list[RecentSample]
    error: Optional[str] = None
    files: list[str] = Field(default_factory=list, description="packaged files, once complete")


class ReleaseList(BaseModel):
    releases: list[ReleaseSummary]


class Health(BaseModel):
    status: str
    database: bool
    broker: bool
