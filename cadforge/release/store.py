"""The release store protocol: what planning, recording and adoption need of a release's state.

Two implementations: :class:`cadforge.release.sqlite_store.SqliteReleaseStore` (``cadforge generate``,
one writer) and ``services.common.store.release_store.PgReleaseStore`` (the service, many writers).
The engine (:mod:`cadforge.release.engine`) drives either one.
"""

from __future__ import annotations

from typing import Literal, Protocol

from cadforge.release.records import Candidate, SampleSummary

Recorded = Literal["accepted", "duplicate", "quota_full", "duplicate_signature"]
"""What recording an accepted sample did: recorded; nothing (the attempt is final or the slot holds a
sample already); nothing (the level's quota is met); a ``duplicate_signature`` failure recorded instead
(another sample holds its signature: a race only the many-writer store can lose)."""


class ReleaseStore(Protocol):
    """The state of one release, as the engine reads and changes it (every call is one transaction)."""

    duplicate_message: str
    """The message of a ``duplicate_signature`` failure; formatted with ``short`` (12 hex digits) and ``holder``."""

    def claim_signature(self, slot: int, signature: str) -> int:
        """Claim a construction signature for ``slot``; returns the slot that holds it (``slot`` when claimed)."""
        ...

    def record_unplanned(self, candidate: Candidate, signature: str | None, reason: str, message: str) -> None:
        """A candidate that failed while being planned (never run): its attempt and failure rows."""
        ...

    def exhaust(self, slot: int, next_attempt: int) -> None:
        """Mark ``slot`` exhausted: every attempt up to ``next_attempt`` failed."""
        ...

    def record_failure(self, candidate: Candidate, signature: str | None, reason: str, message: str,
                       wall_s: float | None, worker: str | None, max_attempts: int) -> bool:
        """Record a failed attempt, release its signature claim (unless the failure is that claim) and move
        its slot on (exhausted at ``max_attempts``); False when nothing changed (the attempt was final)."""
        ...

    def record_sample(self, candidate: Candidate, summary: SampleSummary, wall_s: float | None,
                      worker: str | None) -> Recorded:
        """Record an accepted, committed sample with its attempt and slot rows (see :data:`Recorded`)."""
        ...

    def recorded_relpaths(self) -> set[str]:
        """The relpaths of every recorded sample."""
        ...
