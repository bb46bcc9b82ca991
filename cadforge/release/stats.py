"""``cadforge stats``: a packaged release's statistics, recorded in its quality report and shown.

The statistics are computed by :mod:`cadforge.release.stats_compute` (which documents every key),
from what :mod:`cadforge.release.stats_reading` reads of the release, and shown by
:mod:`cadforge.release.stats_report` (tables and figures).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from cadforge.errors import ManifestError
from cadforge.release.layout import MANIFEST_FILE, QUALITY_FILE
from cadforge.release.quality_file import update_quality_report
from cadforge.release.stats_compute import compute_stats
from cadforge.release.stats_report import plot_stats, print_stats
from cadforge.release.storage import ReleasePath, read_json, release_path

STATS_KEY = "statistics"


# writing ------------------------------------------------------------------------------------------
def write_stats(root: Path | ReleasePath, stats: dict[str, Any]) -> dict[str, Any]:
    """Merge ``stats`` into ``<root>/quality_report.json`` under the key ``statistics`` (atomic).

    Uses :func:`cadforge.release.quality_file.update_quality_report` (lock + durable write; other keys
    are kept). On a bucket (a URL) the report is read, merged and written back as one object (an object
    appears whole; there is no lock: two concurrent writers of one release's report keep the last one's
    keys). Returns the merged report.
    """
    if isinstance(root, (str, Path)):
        return update_quality_report(Path(root), STATS_KEY, stats)
    path = root / QUALITY_FILE
    try:
        loaded = read_json(path)
    except FileNotFoundError:
        loaded = {}
    report: dict[str, Any] = loaded if isinstance(loaded, dict) else {}
    report[STATS_KEY] = stats
    path.write_text(json.dumps(report, indent=2, sort_keys=True, ensure_ascii=False, allow_nan=False) + "\n",
                    encoding="utf-8")
    return report


# the command ------------------------------------------------------------------------------------
def stats_command(location: Path | str, plot: Path | None = None, as_json: bool = False) -> int:
    """``cadforge stats DIR [--plot DIR] [--json]``: compute, record in the quality report, show.

    Prints rich tables (or, with ``as_json``, only the statistics as JSON on stdout), merges them
    into ``quality_report.json`` under ``statistics`` and, with ``plot``, writes the four figures
    there. ``root`` may be a URL (``s3://bucket/prefix``). Returns 0, or 2 (with a message on stderr)
    when ``root`` holds no dataset manifest.
    """
    from rich.console import Console

    from cadforge.console import stdout_console

    root = release_path(location)
    err = Console(stderr=True)
    if not (root / MANIFEST_FILE).is_file():
        print(f"error: {root} holds no {MANIFEST_FILE} (not a packaged cadforge release)", file=sys.stderr)
        return 2
    try:
        stats = compute_stats(root)
    except (ManifestError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        write_stats(root, stats)
        wrote = f"statistics merged into {root / QUALITY_FILE}"
    except OSError as exc:
        wrote = None
        err.print(f"[yellow]warning: could not update {root / QUALITY_FILE}: {exc}[/yellow]")
    paths = plot_stats(root, stats, Path(plot)) if plot is not None else []
    if as_json:
        sys.stdout.write(json.dumps(stats, indent=2, ensure_ascii=False, allow_nan=False) + "\n")
        sys.stdout.flush()
        for p in paths:
            err.print(f"wrote {p}")
    else:
        console = stdout_console(log_width=140)
        print_stats(stats, console)
        if wrote:
            console.print(f"[dim]{wrote}[/dim]")
        for p in paths:
            console.print(f"wrote {p}")
    return 0
