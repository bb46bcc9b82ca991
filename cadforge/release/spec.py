"""The release specification (validated with pydantic; unknown fields are refused)."""

from __future__ import annotations

import datetime
import json
import math
from typing import Annotated, Optional

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

MAX_SAMPLES = 10_000_000
# bounds of one candidate's work, so that a worker can honour any valid spec (shown in the API's OpenAPI schema)
MIN_POINTS, MAX_POINTS = 16, 65_536
MIN_IMAGE, MAX_IMAGE = 64, 2048
MIN_TIMEOUT_S, MAX_TIMEOUT_S = 1.0, 300.0
MIN_MEMORY_MB, MAX_MEMORY_MB = 256, 8192
MAX_ATTEMPTS = 100
MAX_TEMPLATES = 1000
TemplateName = Annotated[str, Field(min_length=1, max_length=64)]
DEFAULT_QUOTAS = (3.0, 17.0, 55.0, 25.0)
DEFAULT_SPLITS = (80.0, 10.0, 10.0)
DEFAULT_VERSION = "1.0.0"
PUBLISHING_FIELDS = ("url", "date_published", "version")


class ReleaseSpec(BaseModel):
    """What a release contains. Equal specs (and library versions) give identical releases."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(default="cadforge-release", pattern=r"^[A-Za-z0-9][A-Za-z0-9_.\-]{0,63}$")
    samples: int = Field(ge=1, le=MAX_SAMPLES)
    seed: int = Field(default=0, ge=0, le=2**31 - 1)
    quotas: tuple[float, float, float, float] = Field(default=DEFAULT_QUOTAS, description="L1-L4 percentages")
    splits: tuple[float, float, float] = Field(default=DEFAULT_SPLITS, description="train/validation/test percentages")
    template_disjoint_splits: bool = False
    templates: Optional[list[TemplateName]] = Field(default=None, max_length=MAX_TEMPLATES,
                                                    description="only these template families")
    point_count: int = Field(default=2048, ge=MIN_POINTS, le=MAX_POINTS, description="points of each sample's cloud")
    image_size: int = Field(default=512, ge=MIN_IMAGE, le=MAX_IMAGE, description="pixels per side of each of the "
                            "sample's rendered views")
    max_attempts: int = Field(default=8, ge=1, le=MAX_ATTEMPTS, description="candidates per slot before it is exhausted")
    timeout_s: float = Field(default=120.0, ge=MIN_TIMEOUT_S, le=MAX_TIMEOUT_S, description="wall-clock limit per candidate "
                             "(CPU: twice that); below the worker's default soft time limit of 600 s")
    memory_mb: int = Field(default=3072, ge=MIN_MEMORY_MB, le=MAX_MEMORY_MB,
                           description="per-candidate memory headroom above the worker")
    # publishing metadata (Croissant url/datePublished/version); None: not stated, left out of the canonical JSON
    url: Optional[str] = Field(default=None, max_length=2048, pattern=r"^https?://[^\s]+$",
                               description="the dataset's landing page (Croissant url)")
    date_published: Optional[datetime.date] = Field(default=None, description="publication date (Croissant datePublished)")
    version: Optional[str] = Field(default=None, pattern=r"^\d+\.\d+\.\d+$",
                                   description="the release's version, MAJOR.MINOR.PATCH (Croissant version; default 1.0.0)")

    @field_validator("quotas", "splits")
    @classmethod
    def _percentages(cls, value: tuple[float, ...]) -> tuple[float, ...]:
        if any(not math.isfinite(v) or v < 0 for v in value):
            raise ValueError("percentages must be finite and non-negative")
        if abs(sum(value) - 100.0) > 1e-6:
            raise ValueError(f"percentages must sum to 100, got {sum(value):g}")
        return tuple(float(v) for v in value)

    @model_validator(mode="after")
    def _templates_exist(self) -> ReleaseSpec:
        from cadforge.templates import all_templates

        known = {t.name: t for t in all_templates()}
        if self.templates is not None:
            unknown = [t for t in self.templates if t not in known]
            if unknown:
                raise ValueError(f"unknown template(s): {', '.join(unknown)}")
        chosen = self.templates if self.templates is not None else list(known)
        for level, share in enumerate(self.quotas, start=1):
            if share > 0 and not any(known[t].level == level for t in chosen):
                raise ValueError(f"level L{level} has a quota of {share:g}% but no template of that level is selected")
        return self

    def canonical_json(self) -> str:
        """Stable JSON text of the spec (the release's identity)."""
        data = self.model_dump(mode="json")
        for key in PUBLISHING_FIELDS:  # unset publishing fields stay out, so older specs keep their identity
            if data[key] is None:
                del data[key]
        return json.dumps(data, sort_keys=True, separators=(",", ":"))
