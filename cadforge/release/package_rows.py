"""The rows packaging reads: a release's accepted samples and its attempts, as typed values.

Both routes hand :func:`cadforge.release.packager.package_release` plain rows (``ReleaseState.samples()`` /
``attempts()`` on the embedded route, the store's ``sample_rows`` / ``attempt_rows`` on the service route);
they are turned into :class:`PackagedSample` and :class:`PackagedAttempt` once, at that boundary, and every
packaging module reads their attributes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class PackagedSample:
    """One accepted sample as the release state records it."""

    slot: int
    sample_id: str
    relpath: str
    level: int
    template: str
    category: str
    seed: int | None
    attempt: int | None
    hashes: Mapping[str, str | None]
    timings: Mapping[str, Any]

    @classmethod
    def from_row(cls, row: Mapping[str, Any]) -> PackagedSample:
        return cls(slot=row["slot"], sample_id=row["sample_id"], relpath=row["relpath"], level=row["level"],
                   template=row["template"], category=row["category"], seed=row.get("seed"),
                   attempt=row.get("attempt"), hashes=row["hashes"], timings=row.get("timings") or {})

    def hash(self, key: str) -> str | None:
        """The recorded hash ``key`` (``program``, ``signature``, ...), None where the state has none."""
        return self.hashes.get(key)


@dataclass(frozen=True)
class PackagedAttempt:
    """One attempt at a slot (accepted or failed) as the release state records it."""

    slot: int
    attempt: int
    template: str
    seed: int
    outcome: str
    message: str | None
    wall_s: float | None

    @classmethod
    def from_row(cls, row: Mapping[str, Any]) -> PackagedAttempt:
        wall = row.get("wall_s")
        return cls(slot=row["slot"], attempt=row["attempt"], template=row["template"], seed=row["seed"],
                   outcome=row["outcome"], message=row.get("message"),
                   wall_s=wall if isinstance(wall, (int, float)) else None)

    @property
    def accepted(self) -> bool:
        return self.outcome == "accepted"
