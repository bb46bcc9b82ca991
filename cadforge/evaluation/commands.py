"""Bodies of ``cadforge evaluate`` and ``cadforge evaluate-edits`` (wired in :mod:`cadforge.cli`).

Exit codes: 0 done; 1 ``evaluate-edits`` on reference programs below the release bar (99%
moved, no dead parameter); 2 bad input (a missing or malformed release or split; a predictions
file that is empty, not UTF-8 JSON lines or has no parsable row: nothing is written); 3 the OS
sandbox is unavailable and ``--unsafe-no-sandbox`` was not given.

``evaluate`` names each bad predictions row on stderr with its line number (the first 20, then
a count) and prints a summary line: rows parsed, failed to parse, duplicates, unknown ids and
reference samples without a prediction.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path

from cadforge.errors import InputError, SandboxUnavailable
from cadforge.evaluation.references import InputSummary
from cadforge.evaluation.sandbox_os import SandboxConfig

SANDBOX_REFUSED = 3
REFUSAL = ("refusing to run predictions without the OS sandbox: {reason}. Install bubblewrap (Debian: "
           "apt-get install bubblewrap) or pass --unsafe-no-sandbox to run them with process isolation only.")


def _err(message: str) -> None:
    print(f"error: {message}", file=sys.stderr)


def _print_inputs(summary: InputSummary) -> None:
    for line in summary.lines():
        print(line, file=sys.stderr, flush=True)


def _config(unsafe_no_sandbox: bool, timeout_s: float, memory_mb: int) -> SandboxConfig:
    if unsafe_no_sandbox:
        print("warning: --unsafe-no-sandbox: predictions run with process isolation and rlimits only, "
              "not inside the OS sandbox", file=sys.stderr)
    return SandboxConfig(isolation="none" if unsafe_no_sandbox else "bwrap", timeout_s=timeout_s, memory_mb=memory_mb)


def evaluate_command(release: Path, predictions: Path, split: str = "test", out: Path = Path("report.json"),
                     workers: int = 1, fmt: str = "program", unsafe_no_sandbox: bool = False,
                     timeout_s: float = 60.0, memory_mb: int = 4096, progress: bool = True,
                     echo: Callable[[str], None] = print) -> int:
    """``cadforge evaluate``: run the benchmark, write ``out``, print the tables and the rate."""
    from cadforge.evaluation.report import render_markdown
    from cadforge.evaluation.runner import evaluate, print_progress

    if timeout_s <= 0 or memory_mb < 1500:
        _err("--timeout must be positive and --memory-mb at least 1500")
        return 2
    try:
        result = evaluate(Path(release), Path(predictions), Path(out), split=split, fmt=fmt, workers=workers,
                          config=_config(unsafe_no_sandbox, timeout_s, memory_mb),
                          progress=print_progress if progress else None, on_inputs=_print_inputs)
    except InputError as exc:
        _err(str(exc))
        return 2
    except SandboxUnavailable as exc:
        _err(REFUSAL.format(reason=exc))
        return SANDBOX_REFUSED
    echo(render_markdown(result.report))
    rate, steady = result.per_worker_rate, result.steady_per_worker_rate
    echo(json.dumps({"report": str(result.report_path), "rows": str(result.rows_path), "evaluated": result.evaluated,
                     "reused": result.reused, "seconds": round(result.seconds, 3), "workers": result.workers,
                     "server_startup_s": round(result.startup_s, 3),
                     "predictions_per_second_per_worker": None if rate is None else round(rate, 3),
                     "predictions_per_second_per_worker_after_startup": None if steady is None else round(steady, 3),
                     "sandbox": result.sandbox}))
    return 0


def evaluate_edits_command(release: Path, split: str = "test", out: Path = Path("edits_report.json"),
                           workers: int = 1, unsafe_no_sandbox: bool = False, predictions: Path | None = None,
                           fmt: str = "program", timeout_s: float = 600.0, memory_mb: int = 4096,
                           limit: int | None = None, progress: bool = True,
                           echo: Callable[[str], None] = print) -> int:
    """``cadforge evaluate-edits``: probe parameter edits; print the summary."""
    from cadforge.evaluation.editability_eval import evaluate_edits
    from cadforge.evaluation.runner import print_progress

    try:
        report = evaluate_edits(Path(release), Path(out), split=split, workers=workers,
                                config=_config(unsafe_no_sandbox, timeout_s, memory_mb), predictions=predictions,
                                fmt=fmt, limit=limit, progress=print_progress if progress else None)
    except InputError as exc:
        _err(str(exc))
        return 2
    except SandboxUnavailable as exc:
        _err(REFUSAL.format(reason=exc))
        return SANDBOX_REFUSED
    s = report["summary"]
    echo(json.dumps({"report": str(out), "subject": report["subject"], "samples": s["samples"],
                     "moved_rate": s["moved_rate"], "no_change_rate": s["no_change_rate"],
                     "broke_rate": s["broke_rate"], "dead_parameters": s["dead_parameters"],
                     "parametric_coverage": s["parametric_coverage"], "meets_release_bar": report["meets_release_bar"],
                     **report["_run"]}, indent=2))
    if predictions is None and not report["meets_release_bar"]:
        _err(f"reference programs below the release bar: moved {s['moved_rate']}, "
             f"{len(s['dead_parameters'])} dead parameter(s), {s['failed_to_load']} failed to load")
        return 1
    return 0
