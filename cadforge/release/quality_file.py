"""``quality_report.json`` as a file several writers share: merged under the release's report lock.

The packager writes its own keys (:func:`merge_quality_report`); ``cadforge stats`` and ``cadforge enrich``
add theirs (:func:`update_quality_report`). Each write happens under an exclusive ``flock`` on
``.cadforge/quality_report.lock`` and keeps the keys it does not replace; the keys are written sorted, so
the file is the same whatever order they were added in.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from cadforge.fsio import read_json
from cadforge.release.layout import QUALITY_FILE
from cadforge.release.package_files import write_atomic

LOCK_FILE = ".cadforge/quality_report.lock"


@contextlib.contextmanager
def report_lock(root: Path) -> Iterator[None]:
    """Hold the release's exclusive quality-report lock (a ``flock`` on :data:`LOCK_FILE`)."""
    lock = root / LOCK_FILE
    lock.parent.mkdir(parents=True, exist_ok=True)
    with open(lock, "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _read_report(path: Path) -> dict[str, Any]:
    with contextlib.suppress(FileNotFoundError, ValueError):
        loaded = read_json(path)
        return loaded if isinstance(loaded, dict) else {}
    return {}


def merge_quality_report(root: Path, values: Mapping[str, Any], replace_keys: set[str]) -> None:
    """Merge ``values`` into quality_report.json under the lock: keys written by other code survive."""
    path = root / QUALITY_FILE
    with report_lock(root):
        current = _read_report(path)
        for key in replace_keys:
            current.pop(key, None)
        current.update(values)
        write_atomic(path, json.dumps(current, indent=2, sort_keys=True, ensure_ascii=False, allow_nan=False) + "\n")


def update_quality_report(root: Path, key: str, value: Any) -> dict[str, Any]:
    """Set one top-level key of ``<root>/quality_report.json`` (atomic; other keys are kept).

    The report's keys are written sorted, so the file is the same whatever order keys were added
    in. Re-packaging replaces the packager's own keys and keeps keys added here. Returns the report.
    """
    if not isinstance(key, str) or not key:
        raise ValueError("the key must be a non-empty string")
    json.dumps(value, allow_nan=False)  # refuse what the report could not hold, before touching it
    root = Path(root)
    merge_quality_report(root, {key: value}, replace_keys={key})
    report: dict[str, Any] = read_json(root / QUALITY_FILE)
    return report
