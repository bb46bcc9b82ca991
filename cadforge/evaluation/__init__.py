"""Evaluation toolkit: the text-to-program benchmark, safe on untrusted model output.

* :func:`evaluate` runs predictions (program text, feature trees or training IR) through the
  gates of :mod:`~cadforge.evaluation.gates` inside the OS sandbox of
  :mod:`~cadforge.evaluation.sandbox_os`, computes geometry and program metrics and writes a
  deterministic report (:mod:`~cadforge.evaluation.report`), resumable row by row.
* :func:`evaluate_edits` runs the editability probe on a release's programs (or predictions).
* :func:`evaluate_command` / :func:`evaluate_edits_command` are the CLI bodies.

Everything a prediction's code can reach is the sandbox; the evaluator only ever reads JSON
from it. Python-level checks (the static gates) are lint, not a boundary.
"""

from cadforge.errors import InputError, SandboxUnavailable
from cadforge.evaluation.commands import evaluate_command, evaluate_edits_command
from cadforge.evaluation.editability_eval import evaluate_edits
from cadforge.evaluation.gates import FAILURE_CLASSES, GATES, classify_error, static_gates
from cadforge.evaluation.geometry_metrics import cloud_metrics, normalization, summarize
from cadforge.evaluation.program_metrics import (
           code_similarity,
           compare,
           lcs_pairs,
           multiset_prf,
           parametric_coverage,
           parse_program,
)
from cadforge.evaluation.references import load_references, read_predictions
from cadforge.evaluation.report import build_report, render_markdown
from cadforge.evaluation.runner import RunResult, evaluate
from cadforge.evaluation.sandbox_os import SandboxConfig, SandboxServer, probe_sandbox

__all__ = ["FAILURE_CLASSES", "GATES", "InputError", "RunResult", "SandboxConfig", "SandboxServer",
           "SandboxUnavailable", "build_report", "classify_error", "cloud_metrics", "code_similarity", "compare",
           "evaluate", "evaluate_command", "evaluate_edits", "evaluate_edits_command", "lcs_pairs", "load_references",
           "multiset_prf", "normalization", "parametric_coverage", "parse_program", "probe_sandbox",
           "read_predictions", "render_markdown", "static_gates", "summarize"]
