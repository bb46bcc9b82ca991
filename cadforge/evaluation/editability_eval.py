"""``cadforge evaluate-edits``: the editability probe, run through the same sandbox.

Each declared (independent) parameter is moved by -25%, -10%, +10% and +25% of its value,
clamped to its [min, max], and the part rebuilt. An edit is

* ``moved``: rebuilt into a valid solid whose geometry changed (fingerprint of
  :mod:`cadforge.cad.editability`: volume, area, bbox, centre of mass, inertia);
* ``no_change``: rebuilt valid, geometry identical;
* ``broke``: failed a gate (``build`` or ``solid_valid``; the gate is kept);
* ``clamped_noop``: clamping gave back the original value (not counted).

A parameter is *dead* when none of its counted edits moved the geometry. Parametric coverage
is the share of numbers in modeling calls written as ``params[...]``
(:func:`cadforge.cad.coverage.parametric_coverage`; programs only). After each edit every
parameter record is put back exactly (:meth:`~cadforge.cad.parameters.Parameters.snapshot`). A
release's programs are files from somewhere, so they run in the sandbox like predictions do.
"""

from __future__ import annotations

import hashlib
import json
import queue
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cadforge.errors import InputError
from cadforge.evaluation.gates import _load
from cadforge.evaluation.program_metrics import parametric_coverage
from cadforge.evaluation.references import FORMATS, Reference, load_references, read_predictions
from cadforge.evaluation.sandbox_os import SandboxConfig, SandboxServer, require_sandbox

EDIT_FRACTIONS = (-0.25, -0.10, 0.10, 0.25)
RELEASE_MOVED_BAR = 0.99
_STATUS_CLASS: dict[object, str] = {"timeout": "timeout", "oom": "memory"}
EDITS_CONFIG = SandboxConfig(timeout_s=600.0)
"""The default confinement of the probe (a rebuild per edit: ten minutes per sample)."""


def probe_request(req: dict[str, Any]) -> dict[str, Any]:
    """In-sandbox body of an ``edits`` request: load the program, then probe every parameter."""
    from cadforge.cad.editability import geometry_changed, geometry_fingerprint
    from cadforge.errors import CadforgeError
    from cadforge.evaluation.gates import _mark

    result: dict[str, Any] = {"passed": [], "failed_gate": None, "failure_class": None, "message": ""}
    part = _load(req, result)
    if part is None:
        return result
    _mark("build")
    try:
        reference = geometry_fingerprint(part.build())
    except Exception as exc:  # noqa: BLE001
        result.update(failed_gate="build", failure_class="build_error", message=str(exc)[:500])
        return result
    if not part.validate():
        result.update(failed_gate="solid_valid", failure_class="invalid_solid",
                      message=str(part.last_validation.get("message", ""))[:500])
        return result
    edits = []
    saved = part.params.snapshot()
    for param in part.params.independent():
        original, lo, hi = param.value, param.min, param.max
        assert lo is not None and hi is not None  # an independent parameter has both bounds
        for frac in EDIT_FRACTIONS:
            new = round(min(max(original * (1 + frac), lo), hi), 9)
            edit = {"parameter": param.name, "fraction": frac, "old": original, "new": new}
            if new == original:
                edits.append({**edit, "outcome": "clamped_noop", "gate": None, "message": ""})
                continue
            _mark("build")
            try:
                part.params.set(param.name, new)
                shape = part.build()
                ok = part.validate()
                if not ok:
                    outcome, gate, message = "broke", "solid_valid", part.last_validation.get("message", "")
                else:
                    changed = geometry_changed(reference, geometry_fingerprint(shape))
                    outcome, gate, message = ("moved" if changed else "no_change"), None, ""
            except CadforgeError as exc:
                outcome, gate, message = "broke", "build", str(exc)
            except Exception as exc:  # noqa: BLE001 - OCCT failures of many types
                outcome, gate, message = "broke", "build", f"{type(exc).__name__}: {exc}"
            finally:
                part.params.restore(saved)
            edits.append({**edit, "outcome": outcome, "gate": gate, "message": str(message)[:300]})
    result["passed"] += ["build", "solid_valid"]
    result["edits"] = edits
    result["parameters"] = [p.name for p in part.params.independent()]
    return result


def _row(ref: Reference, text: str, fmt: str, reply: dict[str, Any]) -> dict[str, Any]:
    row = {"sample_id": ref.sample_id, "level": ref.level, "template": ref.template,
           **(parametric_coverage(text) if fmt == "program" else {"parametric": 0, "literal": 0, "coverage": None})}
    value = reply.get("value") if reply.get("status") == "ok" else None
    if not isinstance(value, dict) or not isinstance(value.get("edits"), list):
        failure = value or {}
        row.update(status="failed", failed_gate=failure.get("failed_gate") or reply.get("stage") or "load",
                   failure_class=failure.get("failure_class") or _STATUS_CLASS.get(reply.get("status"), "crash"),
                   message=str(failure.get("message") or reply.get("message") or "")[:500], edits=[], dead=[])
        return row
    edits = [e for e in value["edits"] if isinstance(e, dict) and e.get("outcome") in
             ("moved", "no_change", "broke", "clamped_noop")]
    names = [str(n) for n in value.get("parameters", [])]
    dead = [n for n in names if not any(e["parameter"] == n and e["outcome"] == "moved" for e in edits)]
    row.update(status="ok", edits=edits, dead=dead,
               **{k: sum(e["outcome"] == k for e in edits) for k in ("moved", "no_change", "broke", "clamped_noop")})
    return row


def edits_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Totals, rates, dead parameters and coverage of probed samples."""
    ok = [r for r in rows if r.get("status") == "ok"]
    counts = {k: sum(r.get(k, 0) for r in ok) for k in ("moved", "no_change", "broke", "clamped_noop")}
    counted = counts["moved"] + counts["no_change"] + counts["broke"]
    broke_by_gate: dict[str, int] = {}
    for r in ok:
        for e in r["edits"]:
            if e["outcome"] == "broke":
                broke_by_gate[e.get("gate") or "build"] = broke_by_gate.get(e.get("gate") or "build", 0) + 1
    params = sum(len({e["parameter"] for e in r["edits"]}) for r in ok)
    par, lit = sum(r.get("parametric", 0) for r in rows), sum(r.get("literal", 0) for r in rows)
    covs = [r["coverage"] for r in rows if r.get("coverage") is not None]
    return {"samples": len(rows), "probed": len(ok), "failed_to_load": len(rows) - len(ok), **counts,
            "counted_edits": counted, "moved_rate": counts["moved"] / counted if counted else None,
            "no_change_rate": counts["no_change"] / counted if counted else None,
            "broke_rate": counts["broke"] / counted if counted else None, "broke_by_gate": broke_by_gate,
            "parameters": params, "dead_parameters": sorted(f"{r['sample_id']}:{n}" for r in ok for n in r["dead"]),
            "parametric_coverage": par / (par + lit) if par + lit else None,
            "parametric_coverage_mean": sum(covs) / len(covs) if covs else None,
            "parametric_values": par, "literal_values": lit}


def evaluate_edits(release: Path, out: Path, split: str = "test", workers: int = 1,
                   config: SandboxConfig = EDITS_CONFIG, predictions: Path | None = None,
                   fmt: str = "program", limit: int | None = None, sample_ids: list[str] | None = None,
                   progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Probe the reference programs of a split (or predictions for it) and write the report.

    Rows are appended to ``<out>.rows.jsonl`` and reused by sample id and text on a re-run.
    """
    from cadforge.evaluation.report import write_json
    from cadforge.evaluation.runner import _Appender, load_rows, side_path

    if fmt not in FORMATS:
        raise InputError(f"format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    refs, texts = _subjects(Path(release), split, fmt, predictions, limit, sample_ids)
    require_sandbox(config)
    rows_path = side_path(Path(out), ".rows.jsonl")
    stored = load_rows(rows_path)
    rows: dict[str, dict[str, Any]] = {}
    todo: list[tuple[Reference, str]] = []
    for ref in refs:
        if ref.sample_id not in texts:
            continue
        key = hashlib.sha256(json.dumps(["edits/1", ref.sample_id, fmt, texts[ref.sample_id]]).encode()).hexdigest()
        if key in stored and stored[key].get("sample_id") == ref.sample_id:
            rows[ref.sample_id] = stored[key]
        else:
            todo.append((ref, key))
    t0 = time.perf_counter()
    appender = _Appender(rows_path)
    try:
        _probe_all(todo, texts, rows, fmt, workers, config, appender, progress)
    finally:
        appender.close()
    report = _edits_report(Path(release).name, split, fmt, predictions is not None, config,
                           [rows[sid] for sid in sorted(rows)])
    write_json(Path(out), report)
    report["_run"] = {"probed": len(todo), "seconds": round(time.perf_counter() - t0, 3)}
    return report


def _subjects(release: Path, split: str, fmt: str, predictions: Path | None, limit: int | None,
              sample_ids: list[str] | None) -> tuple[list[Reference], dict[str, str]]:
    """The reference samples to probe and, by sample id, the text to probe for each."""
    refs = load_references(release, split)
    if sample_ids is not None:
        refs = [r for r in refs if r.sample_id in set(sample_ids)]
    refs = refs[: limit or None]
    texts = {r.sample_id: r.text(fmt) for r in refs}
    if predictions is not None:
        preds = read_predictions(Path(predictions), fmt).texts
        texts = {sid: preds[sid] for sid in texts if sid in preds}
    return refs, texts


def _probe_all(todo: list[tuple[Reference, str]], texts: dict[str, str], rows: dict[str, dict[str, Any]], fmt: str,
               workers: int, config: SandboxConfig, appender: Any,
               progress: Callable[[int, int], None] | None) -> None:
    """Probe every ``(reference, key)`` of ``todo`` with ``workers`` sandbox servers; rows go to ``rows``."""
    jobs: queue.Queue[tuple[Reference, str]] = queue.Queue()
    for item in todo:
        jobs.put(item)
    lock, errors = threading.Lock(), []

    def worker() -> None:
        server = SandboxServer(config)
        try:
            while True:
                try:
                    ref, key = jobs.get_nowait()
                except queue.Empty:
                    return
                payload = {"format": fmt, "text": texts[ref.sample_id]}
                row = {"key": key, **_row(ref, texts[ref.sample_id], fmt, server.request("edits", payload))}
                appender.write(row)
                with lock:
                    rows[ref.sample_id] = row
                    if progress:
                        progress(len(rows), len(texts))
        except BaseException as exc:  # noqa: BLE001
            errors.append(exc)
        finally:
            server.close()

    threads = [threading.Thread(target=worker, daemon=True) for _ in range(min(workers, len(todo)))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    if errors:
        raise errors[0]


def _edits_report(release: str, split: str, fmt: str, of_predictions: bool, config: SandboxConfig,
                  ordered: list[dict[str, Any]]) -> dict[str, Any]:
    s = edits_summary(ordered)
    return {"schema": "cadforge-edits-report/1", "release": release, "split": split, "format": fmt,
            "subject": "predictions" if of_predictions else "reference programs",
            "isolation": config.isolation, "fractions": list(EDIT_FRACTIONS), "summary": s,
            "meets_release_bar": (s["moved_rate"] or 0) >= RELEASE_MOVED_BAR and not s["dead_parameters"]
            and s["failed_to_load"] == 0,
            "by_level": {lvl: edits_summary([r for r in ordered if f"L{r.get('level')}" == lvl])
                         for lvl in sorted({f"L{r.get('level')}" for r in ordered})},
            "rows": [{k: v for k, v in r.items() if k != "key"} for r in ordered]}
