"""The benchmark report: headline table in the paper's order, per-level table, failure taxonomy.

The report is deterministic: rows sorted by sample id, no timings, no host paths (timings
stay in ``<out>.rows.jsonl``). Rates are shares of all samples of the split (a sample without
a prediction fails every gate); program metrics are means over all samples; Chamfer
statistics are over the samples whose point cloud was sampled (``CD n``).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from cadforge import fsio
from cadforge.evaluation.gates import FAILURE_CLASSES, GATES, HARNESS_CLASSES
from cadforge.evaluation.geometry_metrics import CHAMFER_FORMULA, FSCORE_FORMULA, FSCORE_TAU, summarize
from cadforge.evaluation.program_metrics import SIMILARITY_MAX_CHARS, SIMILARITY_WORK

REPORT_SCHEMA = "cadforge-eval-report/2"
EXAMPLES = 5
ROW_FIELDS = ("sample_id", "level", "gates", "failed_gate", "failure_class", "harness_class", "message", "code_similarity",
              "code_similarity_note",
              "op_precision", "op_recall", "op_f1", "op_lcs", "pred_ops", "ref_ops", "arg_matched", "arg_agree",
              "arg_accuracy", "arg_keywords", "arg_keywords_agree", "arg_value_accuracy", "params_total",
              "params_agree", "param_accuracy", "parametric_coverage", "param_refs", "param_literals", "chamfer",
              "chamfer_pred_to_ref", "chamfer_ref_to_pred", "fscore",
              "fscore_precision", "fscore_recall", "solid")

DEFINITIONS = {
    "gates": "in order: " + " -> ".join(GATES) + "; a prediction failing a gate fails every later gate",
    "rates": "share of all samples of the split (a sample without a prediction fails every gate)",
    "chamfer": CHAMFER_FORMULA,
    "chamfer_convention": "0.5 * d(P->R) + 0.5 * d(R->P) with d the mean SQUARED nearest-neighbour distance; "
                          "equal to the paper's 'mean of the two directed mean squared nearest-neighbour distances'",
    "fscore": FSCORE_FORMULA,
    "code_similarity": "difflib.SequenceMatcher(None, prediction, reference).ratio() on the raw texts, mean over "
                       "all samples (tree/IR predictions: against the reference's feature_tree.json/training_ir.txt); "
                       f"texts longer than {SIMILARITY_MAX_CHARS:,} characters are clipped (matches in the clipped texts over "
                       f"the full lengths; row note 'clipped') and a matching past {SIMILARITY_WORK:,} candidate "
                       "positions is skipped "
                       "(value null, counted as 0; row note 'skipped')",
    "operations": "the dialect's method names: part.<method>(...) calls from the Python syntax tree, in source order "
                  "(tree predictions: their nodes' method; IR: their tokens, OP_SKETCH told apart by profile_type); "
                  "precision/recall/F1 of their multiset overlap, mean over all samples (both empty: 1)",
    "op_lcs": "longest common subsequence of the call-name sequences / reference length, mean over all samples",
    "arg_accuracy": "over all samples: LCS-matched calls whose positional and keyword arguments all agree / matched "
                    "calls (pooled); numbers compare numerically, params['x'] by name, variables through the matching",
    "arg_value_accuracy": "keyword arguments of matched calls with equal values / keywords on either side (pooled); "
                          "name= (a free-text label, absent from the IR) is not compared",
    "param_accuracy": "parameters declared with the same value, range and expression on both sides / parameters on "
                      "either side (pooled)",
    "parametric_coverage": "per prediction, params[...] references / (references + numeric literals) in its "
                           "part.<method>(...) calls (cadforge.cad.coverage); mean over the predictions that parse "
                           "(tree/IR: the program rendered from them)",
    "failure_classes": "first match wins: syntax, unknown attribute, unexpected keyword, unresolved selector (the "
                       "real harness's classes, in its order), then a finer split of its 'other'; "
                       "harness_failures counts the rows in the harness's five classes",
    "point_count": "points per cloud; the prediction is sampled with the reference sample's seed",
}


def _mean(values: Iterable[Any]) -> float | None:
    vals = [float(v) for v in values if v is not None]
    return sum(vals) / len(vals) if vals else None


def _ratio(num: int, den: int) -> float | None:
    return num / den if den else None


def _pooled(rows: list[dict[str, Any]], num: str, den: str) -> float | None:
    d = sum(r.get(den) or 0 for r in rows)
    return _ratio(sum(r.get(num) or 0 for r in rows), d)


def _cd_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for r in rows if r.get("gates", {}).get("point_cloud") and r.get("chamfer") is not None]


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Aggregate metrics of a set of rows."""
    n = len(rows)
    gates = {g: _ratio(sum(1 for r in rows if r["gates"].get(g)), n) for g in GATES}
    cd = _cd_rows(rows)
    return {"n": n, "gate_rates": gates,
            "gate_counts": {g: sum(1 for r in rows if r["gates"].get(g)) for g in GATES},
            "chamfer": summarize(r["chamfer"] for r in cd), "fscore": _mean(r.get("fscore") for r in cd),
            "code_similarity": _mean(r.get("code_similarity") or 0.0 for r in rows),
            "code_similarity_clipped": sum(1 for r in rows if r.get("code_similarity_note") == "clipped"),
            "code_similarity_skipped": sum(1 for r in rows if r.get("code_similarity_note") == "skipped"),
            "op_precision": _mean(r.get("op_precision") or 0.0 for r in rows),
            "op_recall": _mean(r.get("op_recall") or 0.0 for r in rows),
            "op_f1": _mean(r.get("op_f1") or 0.0 for r in rows),
            "op_lcs": _mean(r.get("op_lcs") or 0.0 for r in rows),
            "arg_accuracy": _pooled(rows, "arg_agree", "arg_matched"),
            "arg_value_accuracy": _pooled(rows, "arg_keywords_agree", "arg_keywords"),
            "param_accuracy": _pooled(rows, "params_agree", "params_total"),
            "parametric_coverage": _mean(r.get("parametric_coverage") for r in rows),
            "parametric_coverage_n": sum(1 for r in rows if r.get("parametric_coverage") is not None)}


def headline(s: dict[str, Any]) -> list[dict[str, Any]]:
    """The paper's table, in its order, then the metrics it does not have."""
    g, cd = s["gate_rates"], s["chamfer"]
    items = [("Test samples", s["n"], "count"), ("Python syntax-valid rate", g["syntax"], "pct"),
             ("Required part definition rate", g["part_defined"], "pct"), ("Load rate", g["load"], "pct"),
             ("Build rate", g["build"], "pct"), ("Kernel solid-valid rate", g["solid_valid"], "pct"),
             ("STEP-export-valid rate", g["step_valid"], "pct"), ("Chamfer-evaluated samples", cd["n"], "count"),
             ("Mean Chamfer Distance", cd["mean"], "cd"), ("Median Chamfer Distance", cd["median"], "cd"),
             ("P90 Chamfer Distance", cd["p90"], "cd"), ("P95 Chamfer Distance", cd["p95"], "cd"),
             ("Maximum Chamfer Distance", cd["max"], "cd"),
             ("Mean source-code similarity", s["code_similarity"], "pct"),
             ("Operation precision", s["op_precision"], "pct"), ("Operation recall", s["op_recall"], "pct"),
             ("Operation F1", s["op_f1"], "pct"), ("Operation LCS ratio", s["op_lcs"], "pct"),
             ("Point-cloud rate", g["point_cloud"], "pct"),
             (f"F-score @ {FSCORE_TAU:g} (mean over CD n)", s["fscore"], "pct"),
             ("Argument accuracy (matched calls)", s["arg_accuracy"], "pct"),
             ("Argument value accuracy (keywords)", s["arg_value_accuracy"], "pct"),
             ("Parameter accuracy", s["param_accuracy"], "pct"),
             ("Parametric coverage (mean over parsed predictions)", s["parametric_coverage"], "pct")]
    return [{"metric": m, "value": v, "display": _fmt(v, kind), "in_paper": i < 18}
            for i, (m, v, kind) in enumerate(items)]


def _fmt(value: Any, kind: str) -> str:
    if value is None:
        return "-"
    if kind == "count":
        return f"{int(value):,}"
    if kind == "pct":
        return f"{100 * value:.2f}%"
    return f"{value:.6f}"


def _level_name(level: object) -> str:
    return f"L{level}" if isinstance(level, int) else "unknown"


def by_level(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The per-level table (test n, build, STEP valid, code sim., op F1, CD n, mean/median CD)."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault(_level_name(r.get("level")), []).append(r)
    out = []
    for name in sorted(groups, key=lambda k: (k == "unknown", k)):
        s = summary(groups[name])
        out.append({"level": name, "test_n": s["n"], "build": s["gate_rates"]["build"],
                    "step_valid": s["gate_rates"]["step_valid"], "code_similarity": s["code_similarity"],
                    "op_f1": s["op_f1"], "cd_n": s["chamfer"]["n"], "mean_cd": s["chamfer"]["mean"],
                    "median_cd": s["chamfer"]["median"]})
    return out


def taxonomy(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """``{gate: {"failed": n, "classes": {class: {"count", "examples"}}}}`` (sorted example ids)."""
    out: dict[str, dict[str, Any]] = {}
    for gate in GATES:
        failed = sorted((r for r in rows if r.get("failed_gate") == gate), key=lambda r: r["sample_id"])
        classes: dict[str, dict[str, Any]] = {}
        for r in failed:
            entry = classes.setdefault(r.get("failure_class") or "exec_error", {"count": 0, "examples": []})
            entry["count"] += 1
            if len(entry["examples"]) < EXAMPLES:
                entry["examples"].append(r["sample_id"])
        out[gate] = {"failed": len(failed), "classes": dict(sorted(classes.items(), key=lambda kv: (-kv[1]["count"],
                                                                                                 kv[0])))}
    return out


def harness_failures(rows: list[dict[str, Any]]) -> dict[str, int]:
    """Failed rows per class of the real harness (syntax error, unknown attribute, unexpected keyword,
    unresolved reference, other), for side-by-side comparison."""
    names = [*HARNESS_CLASSES.values(), "other"]
    counts = {name: 0 for name in names}
    for r in rows:
        cls = r.get("failure_class")
        if cls:
            counts[HARNESS_CLASSES.get(cls, "other")] += 1
    return counts


def build_report(rows: list[dict[str, Any]], context: dict[str, Any]) -> dict[str, Any]:
    """The full report from one row per sample of the split."""
    rows = sorted(rows, key=lambda r: r["sample_id"])
    s = summary(rows)
    return {"schema": REPORT_SCHEMA, **context, "summary": s, "headline": headline(s), "by_level": by_level(rows),
            "failures": taxonomy(rows), "harness_failures": harness_failures(rows), "failure_classes": FAILURE_CLASSES,
            "definitions": DEFINITIONS,
            "rows": [{k: r.get(k) for k in ROW_FIELDS if k in r} for r in rows]}


def write_json(path: Path, doc: dict[str, Any]) -> None:
    """Write the report durably (:func:`cadforge.fsio.write_json`: temporary file beside it,
    fsync, rename, fsync of the folder; mode follows the umask; lone surrogates become U+FFFD)."""
    fsio.write_json(path, doc)


def render_markdown(report: dict[str, Any]) -> str:
    """The headline, per-level and failure tables as Markdown."""
    lines = [f"## Text-to-program benchmark: {report.get('release')} / {report.get('split')} "
             f"({report.get('format')}, isolation: {report.get('isolation')})", "", "| Metric | Value |", "|---|---|"]
    lines += [f"| {h['metric']} | {h['display']} |" for h in report["headline"]]
    lines += ["", "| Level | Test n | Build | STEP valid | Code sim. | Op. F1 | CD n | Mean CD | Median CD |",
              "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in report["by_level"]:
        lines.append(f"| {r['level']} | {r['test_n']:,} | {_fmt(r['build'], 'pct')} | {_fmt(r['step_valid'], 'pct')} "
                     f"| {_fmt(r['code_similarity'], 'pct')} | {_fmt(r['op_f1'], 'pct')} | {r['cd_n']:,} "
                     f"| {_fmt(r['mean_cd'], 'cd')} | {_fmt(r['median_cd'], 'cd')} |")
    lines += ["", "| Gate | Class | Count | Examples |", "|---|---|---:|---|"]
    for gate, entry in report["failures"].items():
        for cls, info in entry["classes"].items():
            lines.append(f"| {gate} | {cls} | {info['count']} | {', '.join(info['examples'])} |")
    if "harness_failures" in report:
        lines += ["", "| Harness failure class | Count |", "|---|---:|"]
        lines += [f"| {cls} | {n} |" for cls, n in report["harness_failures"].items()]
    return "\n".join(lines) + "\n"
