"""The typed values that travel between the release modules (and across process boundaries, pickled).

* :class:`Candidate`      one attempt at filling a slot (the planner's output, a worker's input);
* :class:`SampleSummary`  what the store records of an accepted sample (from the producer, or from a
                          committed folder's ``metadata.json`` when the folder is adopted);
* :class:`AttemptOutcome` what running a candidate gave: an accepted summary or a failure reason.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Candidate:
    """One attempt at filling a slot."""

    slot: int
    attempt: int
    level: int
    template: str
    seed: int


@dataclass(frozen=True)
class Planned:
    """A candidate whose construction signature is claimed for its slot (ready to run; a service attempt
    row planned before signatures were recorded has none)."""

    candidate: Candidate
    signature: str | None


@dataclass(frozen=True)
class SampleSummary:
    """An accepted sample as the release state records it."""

    sample_id: str
    relpath: str
    level: int
    template: str
    category: str
    hashes: dict[str, str]
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def signature(self) -> str:
        return self.hashes["signature"]

    @classmethod
    def from_metadata(cls, meta: dict[str, Any]) -> SampleSummary:
        """The summary of a committed sample folder, read from its ``metadata.json`` document."""
        return cls(sample_id=meta["sample_id"], relpath=meta["relpath"], level=int(meta["level"]),
                   template=meta["template"], category=meta["category"], hashes=dict(meta["hashes"]),
                   timings=dict(meta.get("timings", {})))


@dataclass(frozen=True)
class AttemptOutcome:
    """The outcome of running one candidate: ``summary`` when accepted, else ``reason`` and ``message``.

    ``wall_s``, ``worker`` and ``staging`` (the folder to commit) are set by the parent that ran it.
    """

    summary: SampleSummary | None = None
    reason: str = ""
    message: str = ""
    wall_s: float | None = None
    worker: str | None = None
    staging: str | None = None

    @property
    def accepted(self) -> bool:
        return self.summary is not None

    @classmethod
    def failed(cls, reason: str, message: str, wall_s: float | None = None, worker: str | None = None) -> AttemptOutcome:
        return cls(reason=reason, message=message[:2000], wall_s=wall_s, worker=worker)

    def ran(self, wall_s: float | None, worker: str | None, staging: str | None) -> AttemptOutcome:
        """This outcome with where and how long it ran."""
        return dataclasses.replace(self, wall_s=wall_s, worker=worker, staging=staging)
