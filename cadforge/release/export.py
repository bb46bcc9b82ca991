"""``cadforge export RELEASE --to {hf,webdataset} OUT``: one entry, :func:`export_release`, for both formats.

The output folder appears whole or not at all: everything is written into a temporary sibling
``<OUT>.tmp-*`` that is fsynced and renamed to ``OUT`` at the end (removed on any failure). An ``OUT`` that
exists and is not an empty folder is refused (:class:`ExportError`) and left as it is.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from cadforge.errors import ReleaseError
from cadforge.fsio import fsync_path, fsync_tree
from cadforge.release.storage import ReleasePath, release_path

FORMATS = ("hf", "webdataset")
DEFAULT_MAX_SHARD_BYTES = 500 * 1000 * 1000
"""About 500 MB a shard (the Hub's advice for Parquet and tar shards)."""

_UNITS = {"": 1, "b": 1, "kb": 10**3, "mb": 10**6, "gb": 10**9, "tb": 10**12,
          "kib": 2**10, "mib": 2**20, "gib": 2**30, "tib": 2**40, "k": 10**3, "m": 10**6, "g": 10**9}


class ExportError(ReleaseError, ValueError):
    """An export that cannot start: unknown format, bad size, an existing non-empty output folder."""


@dataclass(frozen=True)
class ExportResult:
    """What :func:`export_release` wrote: format, folder, rows (samples), shard paths (relative), bytes, seconds."""

    to: str
    out: Path
    rows: int
    shards: list[str]
    files: int
    total_bytes: int
    seconds: float


def parse_size(text: str | int) -> int:
    """``"500MB"`` -> 500000000, ``"64MiB"`` -> 67108864, ``"1000"`` -> 1000 (bytes); :class:`ExportError` otherwise."""
    if isinstance(text, int):
        value, unit = float(text), ""
    else:
        match = re.fullmatch(r"\s*(\d+(?:\.\d+)?)\s*([A-Za-z]*)\s*", text)
        if not match or match.group(2).lower() not in _UNITS:
            raise ExportError(f"shard size {text!r} is not a size (examples: 500MB, 64MiB, 1000000)")
        value, unit = float(match.group(1)), match.group(2).lower()
    size = int(value * _UNITS[unit])
    if size <= 0:
        raise ExportError(f"shard size {text!r} must be positive")
    return size


def _check_out(out: Path) -> None:
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ExportError(f"{out} already exists and is not an empty folder; choose a new output folder "
                          "(nothing was written)")


def _publish(temp: Path, out: Path) -> None:
    """Move the finished temporary folder to ``out`` (an empty ``out`` is replaced), durably."""
    fsync_tree(temp)
    _check_out(out)
    if out.is_dir():
        out.rmdir()
    os.replace(temp, out)
    fsync_path(out.parent)


def export_release(release: Path | str | ReleasePath, to: str, out: Path, max_shard_bytes: int = DEFAULT_MAX_SHARD_BYTES,
                   workers: int = 2) -> ExportResult:
    """Export the packaged ``release`` folder as ``to`` (``hf`` or ``webdataset``) into the new folder ``out``.

    Raises :class:`ExportError` for a bad request (nothing written), ``FileNotFoundError`` for a missing
    release, and the format's error (a :class:`~cadforge.errors.ReleaseError`) for a sample that cannot be
    exported as recorded; ``out`` is untouched on every failure. ``release`` may be a URL (``s3://bucket/prefix``).
    """
    release, out = release_path(release), Path(out)
    if to not in FORMATS:
        raise ExportError(f"unknown export format {to!r} (expected one of {', '.join(FORMATS)})")
    if max_shard_bytes <= 0:
        raise ExportError(f"max_shard_bytes must be positive, got {max_shard_bytes}")
    if not release.is_dir():
        raise FileNotFoundError(f"{release}: no such release folder")
    if isinstance(release, Path) and (out.resolve() == release.resolve() or release.resolve() in out.resolve().parents):
        raise ExportError(f"{out} is inside the release folder; export to a folder outside it")
    _check_out(out)
    started = time.perf_counter()
    out.parent.mkdir(parents=True, exist_ok=True)
    temp = Path(tempfile.mkdtemp(prefix=f"{out.name}.tmp-", dir=out.parent))
    try:
        rows, shards = _write(release, to, temp, max_shard_bytes, workers)
        files = [p for p in temp.rglob("*") if p.is_file()]
        total = sum(p.stat().st_size for p in files)
        _publish(temp, out)
    except BaseException:
        with contextlib.suppress(OSError):
            shutil.rmtree(temp)
        raise
    return ExportResult(to=to, out=out, rows=rows, shards=shards, files=len(files), total_bytes=total,
                        seconds=round(time.perf_counter() - started, 3))


def _write(release: ReleasePath, to: str, folder: Path, max_shard_bytes: int, workers: int) -> tuple[int, list[str]]:
    if to == "hf":
        from cadforge.release.export_hf import write_hf_export

        hf = write_hf_export(release, folder, max_shard_bytes=max_shard_bytes, workers=workers)
        return hf.rows, [sh.path for sh in hf.shards]
    from cadforge.release.export_webdataset import write_webdataset

    wds = write_webdataset(release, folder, max_shard_bytes=max_shard_bytes)
    return wds.samples, [p.relative_to(folder).as_posix() for p in wds.shards]
