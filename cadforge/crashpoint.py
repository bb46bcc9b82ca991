"""A test-only crash hook: ``CADFORGE_CRASH_AT=<point>:<n>`` kills the process at a named point.

Production code calls :func:`crash_point` at the steps where a crash matters (a sample's
commit, the packaging of a release). With the variable unset (always, outside tests) a call
is one dictionary look-up. With ``CADFORGE_CRASH_AT=commit.renamed:3`` the process sends itself
SIGKILL the third time it reaches ``commit.renamed``: no handler, no ``finally``, no flush runs,
as in a power cut of the process (the page cache survives; ``tests/release/test_crash_points.py``
checks the fsyncs separately). Several points may be given, comma-separated. The variable is read
once, here, when the first point is reached, and only the importing process (not its forks) obeys it,
or the process that called :func:`rearm` (a Celery worker's pool child, where the distributed worker commits).

The points: ``commit.staged`` (a sample's staging folder is written), ``commit.fsynced`` (its files
and folders are fsynced), ``commit.aside`` (an old folder at the slot's path is renamed aside),
``commit.renamed`` / ``commit.exchanged`` (the new folder is in place, its parent not yet fsynced),
``commit.synced`` (the parent is fsynced, the state not yet recorded), ``commit.recorded`` (the
state records it); ``fsio.written`` (a durable write is fsynced but not yet renamed),
``package.parquet`` (the Parquet tables are in place), ``package.file`` (after each packaged file),
``package.done`` (all packaged files durable, the release not yet marked complete).
"""

from __future__ import annotations

import os
import signal

ENV = "CADFORGE_CRASH_AT"

_targets: dict[str, int] | None = None
_counts: dict[str, int] = {}
_PID = os.getpid()
"""The process that imported this module: points never fire in its forked children (pool workers and
their sandboxed candidates inherit the environment, but only the process that commits is under test)."""


def parse(value: str) -> dict[str, int]:
    """``"a:2,b"`` -> ``{"a": 2, "b": 1}``; a bad entry is a ValueError naming it."""
    out: dict[str, int] = {}
    for item in filter(None, (part.strip() for part in value.split(","))):
        name, _, n = item.partition(":")
        try:
            count = int(n) if n else 1
        except ValueError:
            raise ValueError(f"{ENV}: {item!r} is not <point>:<n>") from None
        if not name or count < 1:
            raise ValueError(f"{ENV}: {item!r} is not <point>:<n> with n >= 1")
        out[name] = count
    return out


def rearm() -> None:
    """Make the calling process the one under test, its counts from zero: a Celery pool child, which commits
    the worker's samples but is a fork of the process that imported this module (called at its start)."""
    global _PID, _targets
    _PID, _targets = os.getpid(), None
    _counts.clear()


def crash_point(name: str) -> None:
    """SIGKILL this process if ``name`` is reached for the n-th time that ``CADFORGE_CRASH_AT`` names."""
    global _targets
    if os.getpid() != _PID:
        return
    if _targets is None:
        _targets = parse(os.environ.get(ENV, ""))
    if not _targets or name not in _targets:
        return
    _counts[name] = _counts.get(name, 0) + 1
    if _counts[name] == _targets[name]:
        os.kill(os.getpid(), signal.SIGKILL)
