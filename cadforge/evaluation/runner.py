"""The text-to-program benchmark run: predictions through the sandbox, metrics, resumable rows.

Each prediction's row is appended to ``<out>.rows.jsonl`` as soon as it is known (and fsynced
within a second), keyed by a hash of the prediction, its format, seed and point count; a re-run
reuses the rows whose key still matches and evaluates the rest. Before a prediction is sent to the
sandbox its key is appended to ``<out>.attempts.jsonl``: a prediction that took the whole
evaluator down twice is then recorded as a crash instead of being retried forever.
"""

from __future__ import annotations

import base64
import json
import os
import queue
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cadforge.errors import InputError
from cadforge.evaluation.gates import FAILURE_CLASSES, GATES, MESSAGE_CHARS, harness_class, static_gates
from cadforge.evaluation.geometry_metrics import cloud_metrics
from cadforge.evaluation.program_metrics import (
    ProgramInfo,
    bounded_similarity,
    compare,
    parametric_coverage,
    parse_program,
    token_ops,
)
from cadforge.evaluation.references import (
    FORMATS,
    InputSummary,
    Reference,
    load_references,
    prediction_key,
    read_predictions,
    release_point_count,
    summarize_inputs,
)
from cadforge.evaluation.sandbox_os import DEFAULT_CONFIG, SandboxConfig, SandboxServer, require_sandbox
from cadforge.fsio import clean_text

EVALUATOR_VERSION = "cadforge-eval/2"
MAX_ATTEMPTS = 2
FSYNC_EVERY_S = 1.0
_STATUS_CLASS: dict[object, str] = {"timeout": "timeout", "crash": "crash", "oom": "memory", "error": "crash"}


@dataclass
class RunResult:
    """What :func:`evaluate` did: the report, where it went, and how fast."""

    report: dict[str, Any]
    report_path: Path
    rows_path: Path
    evaluated: int
    reused: int
    seconds: float
    workers: int
    sandbox: dict[str, Any]
    startup_s: float = 0.0

    @property
    def per_worker_rate(self) -> float | None:
        """Predictions evaluated per second per worker in this run, server start-up included."""
        return self.evaluated / self.seconds / self.workers if self.evaluated and self.seconds > 0 else None

    @property
    def steady_per_worker_rate(self) -> float | None:
        """The same without the servers' start-up (importing cadquery once per worker)."""
        busy = self.seconds - self.startup_s
        return self.evaluated / busy / self.workers if self.evaluated and busy > 0 else None


def side_path(out: Path, suffix: str) -> Path:
    return out.with_name(out.name + suffix)


def load_rows(path: Path) -> dict[str, dict[str, Any]]:
    """Stored rows by key (a torn last line is ignored)."""
    rows: dict[str, dict[str, Any]] = {}
    if path.is_file():
        with open(path, encoding="utf-8", errors="replace") as fh:
            for line in fh:
                try:
                    row = json.loads(line)
                except ValueError:
                    continue
                if isinstance(row, dict) and isinstance(row.get("key"), str):
                    rows[row["key"]] = row
    return rows


def _attempt_counts(path: Path) -> dict[str, int]:
    counts: dict[str, int] = {}
    if path.is_file():
        with open(path, encoding="utf-8", errors="replace") as fh:
            for line in fh:
                try:
                    key = json.loads(line).get("key")
                except (ValueError, AttributeError):
                    continue
                if isinstance(key, str):
                    counts[key] = counts.get(key, 0) + 1
    return counts


def _json_default(value: object) -> object:
    item = getattr(value, "item", None)  # numpy scalars
    return item() if callable(item) else str(value)


def _finite(value: object) -> object:
    if isinstance(value, float):
        return value if value == value and abs(value) != float("inf") else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def json_line(obj: dict[str, Any]) -> bytes:
    """One JSON line as UTF-8, whatever the row holds: lone surrogates become U+FFFD,
    non-finite floats null, other values (numpy scalars) their Python value or text."""
    try:
        text = json.dumps(obj, ensure_ascii=False, allow_nan=False, default=_json_default)
    except ValueError:  # NaN or infinity somewhere
        text = json.dumps(_finite(obj), ensure_ascii=False, allow_nan=False, default=_json_default)
    return clean_text(text).encode("utf-8") + b"\n"


class _Appender:
    """Appends JSON lines durably, from several threads (see :func:`json_line`).

    Each line reaches the OS at once (an evaluator killed after it loses nothing); with ``fsync`` the
    file is also fsynced when :data:`FSYNC_EVERY_S` has passed since the last fsync, and on close (a
    crash of the OS loses at most that last second of rows, which a re-run evaluates again).
    """

    def __init__(self, path: Path, fsync: bool = True):
        path.parent.mkdir(parents=True, exist_ok=True)
        self.fh = open(path, "a+b")  # noqa: SIM115
        self.fsync = fsync
        self.synced = time.monotonic()
        self.lock = threading.Lock()
        self.fh.seek(0, os.SEEK_END)
        if self.fh.tell() > 0:
            self.fh.seek(-1, os.SEEK_END)
            if self.fh.read(1) != b"\n":  # a torn line from an interrupted run
                self.fh.write(b"\n")
        self.fh.seek(0, os.SEEK_END)

    def write(self, obj: dict[str, Any]) -> None:
        data = json_line(obj)
        with self.lock:
            self.fh.write(data)
            self.fh.flush()
            if self.fsync and time.monotonic() - self.synced >= FSYNC_EVERY_S:
                os.fsync(self.fh.fileno())
                self.synced = time.monotonic()

    def close(self) -> None:
        with self.lock:
            if self.fsync and not self.fh.closed:
                self.fh.flush()
                os.fsync(self.fh.fileno())
            self.fh.close()


def _decode_points(data: object, count: int) -> np.ndarray | None:
    if not isinstance(data, str) or len(data) > (count * 12) * 2 + 64:
        return None
    try:
        raw = base64.b64decode(data, validate=True)
    except ValueError:
        return None
    if len(raw) != count * 12:
        return None
    pts = np.frombuffer(raw, dtype="<f4").reshape(count, 3).astype(np.float64)
    return pts if np.isfinite(pts).all() else None


def interpret_reply(reply: dict[str, Any], fmt: str, point_count: int) -> tuple[list[str], dict[str, Any] | None, dict[str, Any]]:
    """Gates passed, failure and checked values from a server reply (which is not trusted)."""
    status = reply.get("status")
    value = reply.get("value") if status == "ok" else None
    if isinstance(value, dict) and isinstance(value.get("passed"), list):
        passed = [g for g in value["passed"] if isinstance(g, str)]
        if passed != list(GATES[:len(passed)]):
            return [], {"gate": "load", "class": "crash", "message": "inconsistent reply from the sandbox"}, {}
        extra: dict[str, Any] = {}
        if isinstance(value.get("solid"), dict):
            extra["solid"] = {k: (int(v) if k == "faces" else float(v)) for k, v in value["solid"].items()
                              if k in ("volume", "area", "faces") and isinstance(v, (int, float))
                              and v == v and abs(v) != float("inf")}
        if isinstance(value.get("timings"), dict):
            extra["timings"] = {k: round(float(v), 4) for k, v in list(value["timings"].items())[:16]
                                if k in GATES + ("done",) and isinstance(v, (int, float))}
        if isinstance(value.get("program"), str) and len(value["program"]) < 1_000_000:
            extra["program"] = clean_text(value["program"])
        if len(passed) == len(GATES):
            points = _decode_points(value.get("points"), point_count)
            if points is None:
                return passed[:-1], {"gate": "point_cloud", "class": "point_cloud_error",
                                     "message": "the sandbox returned no valid point cloud"}, extra
            extra["points"] = points
            return passed, None, extra
        gate = GATES[len(passed)]
        cls = value.get("failure_class") if value.get("failure_class") in FAILURE_CLASSES else "exec_error"
        return passed, {"gate": gate, "class": cls, "message": _text(value.get("message", ""))}, extra
    stage = reply.get("stage") if reply.get("stage") in GATES else ("load" if fmt == "program" else "syntax")
    cls = _STATUS_CLASS.get(status, "crash")
    detail = _text(reply.get("message") or "")
    if reply.get("error_type") and status == "error":
        detail = _text(f"{_text(reply['error_type'])}: {detail}")
    return list(GATES[:GATES.index(stage)]), {"gate": stage, "class": cls, "message": detail}, {}


def _text(value: object) -> str:
    """A message from the sandbox (untrusted): text, clipped, without lone surrogates."""
    try:
        text = value if isinstance(value, str) else str(value)
    except Exception:  # noqa: BLE001 - not expected for JSON values
        text = "<unprintable message>"
    return clean_text(text[:MESSAGE_CHARS])


class _RefCache:
    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.infos: dict[str, ProgramInfo] = {}

    def info(self, ref: Reference) -> ProgramInfo:
        with self.lock:
            if ref.sample_id not in self.infos:
                self.infos[ref.sample_id] = parse_program(ref.text("program"))
            return self.infos[ref.sample_id]


@dataclass
class _Prepared:
    """A prediction past the evaluator's static gates, ready for the sandbox (``payload`` None: it failed them)."""

    ref: Reference
    text: str
    fmt: str
    key: str
    t0: float
    passed: list[str]
    failure: dict[str, Any] | None
    pred_info: ProgramInfo
    payload: dict[str, Any] | None
    row: dict[str, Any] | None = None  # already known (a nesting too deep for the evaluator's parsers)


def _prepare(ref: Reference, text: str, fmt: str, key: str, point_count: int) -> _Prepared:
    t0 = time.perf_counter()
    try:
        passed, failure, module = static_gates(text, fmt)
        pred_info = ProgramInfo(module) if fmt == "program" else ProgramInfo(None)
    except RecursionError:
        return _Prepared(ref, text, fmt, key, t0, [], None, ProgramInfo(None), None, nesting_row(ref, fmt, key))
    payload = None if failure is not None else {"format": fmt, "text": text, "seed": ref.seed, "point_count": point_count}
    return _Prepared(ref, text, fmt, key, t0, passed, failure, pred_info, payload)


def _finish(item: _Prepared, reply: dict[str, Any] | None, point_count: int, ref_info: ProgramInfo | None) -> dict[str, Any]:
    """The row of a prepared prediction, from the sandbox's reply (None: it failed the static gates)."""
    ref, fmt, text = item.ref, item.fmt, item.text
    passed, failure, pred_info = item.passed, item.failure, item.pred_info
    extra: dict[str, Any] = {}
    reply_info: dict[str, Any] = {}
    if reply is not None:
        reply_info = {"status": reply.get("status"), "sandbox_wall_s": reply.get("wall_s")}
        passed, failure, extra = interpret_reply(reply, fmt, point_count)
        if fmt != "program" and "program" in extra:
            pred_info = parse_program(extra["program"])
    ref_info = ref_info or parse_program(ref.text("program"))
    program = (text if "syntax" in passed else None) if fmt == "program" else extra.get("program")
    row = {"key": item.key, "sample_id": ref.sample_id, "level": ref.level, "format": fmt,
           "gates": {g: g in passed for g in GATES},
           "failed_gate": failure["gate"] if failure else None,
           "failure_class": failure["class"] if failure else None,
           "harness_class": harness_class(failure["class"] if failure else None),
           "message": clean_text(failure["message"]) if failure else "",
           **_text_metrics(text, fmt, ref, pred_info, ref_info, program)}
    if "points" in extra:
        row.update(cloud_metrics(extra["points"], ref.points(), ref.bbox_min, ref.bbox_max))
    else:
        row.update(chamfer=None, fscore=None)
    if "solid" in extra:
        row["solid"] = extra["solid"]
    if "timings" in extra:
        row["timings"] = extra["timings"]
    row.update(reply_info, wall_s=round(time.perf_counter() - item.t0, 4))
    return row


def evaluate_row(ref: Reference, text: str, fmt: str, key: str, server: SandboxServer | None, point_count: int,
                 ref_info: ProgramInfo | None = None, before_sandbox: Callable[[], None] | None = None) -> dict[str, Any]:
    """Evaluate one prediction against its reference.

    ``server`` may be None only when the prediction fails the static gates; ``before_sandbox``
    is called just before the prediction is sent to it.
    """
    item = _prepare(ref, text, fmt, key, point_count)
    reply = None
    if item.payload is not None:
        if before_sandbox is not None:
            before_sandbox()
        assert server is not None, "a prediction that passes the static gates needs a server"
        reply = server.request("predict", item.payload)
    return _finish(item, reply, point_count, ref_info)


def evaluate_rows(items: Iterable[tuple[Reference, str, str]], fmt: str, server: SandboxServer, point_count: int,
                  ref_info: Callable[[Reference], ProgramInfo] | None = None,
                  before_sandbox: Callable[[Reference, str], None] | None = None,
                  on_row: Callable[[dict[str, Any]], None] | None = None, stop: threading.Event | None = None,
                  alone: Callable[[str], bool] | None = None) -> list[dict[str, Any]]:
    """Rows of ``(reference, prediction text, key)`` items on one server, the same as :func:`evaluate_row` each.

    Pipelined: the next prediction is sent to the sandbox before the metrics of the last one are
    computed, so that the evaluator's work overlaps the sandbox's (one request in flight at a time).
    ``before_sandbox(ref, key)`` runs before a prediction is sent, ``on_row`` as each row is ready;
    ``stop`` ends the run after the row in progress. A key for which ``alone`` is true (a prediction
    tried before, while the evaluator died) overlaps nothing: all the evaluator's work before it is
    done before it is sent, and its row is made before the next one is sent, so a death is its own.
    """
    infos: dict[str, ProgramInfo] = {}

    def info(ref: Reference) -> ProgramInfo:
        if ref_info is not None:
            return ref_info(ref)
        if ref.sample_id not in infos:
            infos[ref.sample_id] = parse_program(ref.text("program"))
        return infos[ref.sample_id]

    rows: list[dict[str, Any]] = []
    done: tuple[_Prepared, dict[str, Any] | None] | None = None  # replied, its metrics not computed yet
    for ref, text, key in items:
        if stop is not None and stop.is_set():
            break
        item = _prepare(ref, text, fmt, key, point_count)
        reply = None
        single = alone is not None and alone(key)
        if single and done is not None:
            rows.append(_row_of(done, point_count, info, on_row))
            done = None
        if item.payload is not None:
            if before_sandbox is not None:
                before_sandbox(ref, key)
            pending = server.send("predict", item.payload)
            try:
                if done is not None:
                    rows.append(_row_of(done, point_count, info, on_row))
                    done = None
            finally:
                reply = server.receive(pending)
        if done is not None:
            rows.append(_row_of(done, point_count, info, on_row))
        done = (item, reply)
        if single:
            rows.append(_row_of(done, point_count, info, on_row))
            done = None
    if done is not None:
        rows.append(_row_of(done, point_count, info, on_row))
    return rows


def _row_of(done: tuple[_Prepared, dict[str, Any] | None], point_count: int, info: Callable[[Reference], ProgramInfo],
            on_row: Callable[[dict[str, Any]], None] | None) -> dict[str, Any]:
    item, reply = done
    try:
        row = item.row or _finish(item, reply, point_count, info(item.ref))
    except RecursionError:  # a parser of the evaluator's own, on a deep nesting
        row = nesting_row(item.ref, item.fmt, item.key)
    if on_row is not None:
        on_row(row)
    return row


def _coverage(program: str | None, info: ProgramInfo | None = None) -> dict[str, Any]:
    """Parametric coverage of the prediction's program (its text, or the one rendered from its tree or IR);
    ``info``: that program already parsed."""
    if program is None:
        cov: dict[str, Any] = {"parametric": 0, "literal": 0, "coverage": None}
    else:
        cov = info.coverage() if info is not None and info.parsed else parametric_coverage(program)
    return {"parametric_coverage": cov["coverage"], "param_refs": cov["parametric"], "param_literals": cov["literal"]}


def _text_metrics(text: str, fmt: str, ref: Reference, pred_info: ProgramInfo, ref_info: ProgramInfo,
                  program: str | None = None) -> dict[str, Any]:
    """Code similarity, the program metrics and the parametric coverage of ``program``: bounded work, and a
    nesting too deep for the evaluator's parsers scores as an empty prediction instead of ending the run."""
    sim = bounded_similarity(text, ref.text(fmt))
    out: dict[str, Any] = {"code_similarity": sim.value}
    if sim.note:
        out["code_similarity_note"] = sim.note
    try:
        out.update(compare(pred_info, ref_info, pred_ops=None if fmt == "program" else token_ops(text, fmt)))
        out.update(_coverage(program, pred_info))
    except RecursionError:
        out.update(compare(ProgramInfo(None), ref_info, pred_ops=[]), **_coverage(None))
    return out


def nesting_row(ref: Reference, fmt: str, key: str) -> dict[str, Any]:
    """The row of a prediction nested too deeply for the evaluator's own parsers."""
    metrics = compare(ProgramInfo(None), parse_program(ref.text("program")), pred_ops=[])
    return {"key": key, "sample_id": ref.sample_id, "level": ref.level, "format": fmt,
            "gates": {g: False for g in GATES}, "failed_gate": "syntax", "failure_class": "syntax",
            "harness_class": harness_class("syntax"), "message": "the prediction nests too deeply to parse",
            "code_similarity": None, "code_similarity_note": "skipped", **metrics, **_coverage(None), "chamfer": None,
            "fscore": None}


def missing_row(ref: Reference, fmt: str) -> dict[str, Any]:
    """The row of a sample without a prediction (every gate failed, metrics zero)."""
    metrics = compare(ProgramInfo(None), parse_program(ref.text("program")), pred_ops=[])
    return {"key": None, "sample_id": ref.sample_id, "level": ref.level, "format": fmt,
            "gates": {g: False for g in GATES}, "failed_gate": "syntax", "failure_class": "missing",
            "harness_class": harness_class("missing"), "message": "no prediction for this sample", "code_similarity": 0.0,
            **metrics, **_coverage(None), "chamfer": None, "fscore": None}


def _crash_row(ref: Reference, text: str, fmt: str, key: str, attempts: int) -> dict[str, Any]:
    passed, _, module = static_gates(text, fmt)
    info = ProgramInfo(module) if fmt == "program" else ProgramInfo(None)
    program = text if fmt == "program" and "syntax" in passed else None
    metrics = _text_metrics(text, fmt, ref, info, parse_program(ref.text("program")), program)
    return {"key": key, "sample_id": ref.sample_id, "level": ref.level, "format": fmt,
            "gates": {g: g in passed for g in GATES}, "failed_gate": "load" if fmt == "program" else "syntax",
            "failure_class": "crash", "harness_class": harness_class("crash"),
            "message": f"the evaluator died {attempts} times while this prediction ran",
            **metrics, "chamfer": None, "fscore": None}


def evaluate(release: Path, predictions: Path, out: Path, split: str = "test", fmt: str = "program",
             workers: int = 1, config: SandboxConfig = DEFAULT_CONFIG,
             progress: Callable[[int, int], None] | None = None,
             on_inputs: Callable[[InputSummary], None] | None = None) -> RunResult:
    """Run the benchmark and write the report to ``out`` (rows beside it, resumable).

    ``on_inputs`` receives the counts of the predictions file (parsed, bad rows, missing
    samples) before anything runs. On an :class:`InputError` nothing is written.

    Raises:
        InputError: a missing or malformed release, split or predictions file.
        SandboxUnavailable: ``config.isolation == "bwrap"`` and bubblewrap cannot run here.
    """
    from cadforge.evaluation.report import build_report, write_json

    if fmt not in FORMATS:
        raise InputError(f"format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    if workers < 1:
        raise InputError(f"workers must be at least 1, got {workers}")
    release, out = Path(release), Path(out)
    refs = load_references(release, split)
    predictions_read = read_predictions(Path(predictions), fmt)
    preds = predictions_read.texts
    inputs = summarize_inputs(predictions_read, {r.sample_id for r in refs})
    if on_inputs is not None:
        on_inputs(inputs)
    point_count = release_point_count(release)
    rows_path, attempts_path = side_path(out, ".rows.jsonl"), side_path(out, ".attempts.jsonl")
    stored, attempts = load_rows(rows_path), _attempt_counts(attempts_path)
    rows: dict[str, dict[str, Any]] = {}
    todo: list[tuple[Reference, str, str]] = []
    appender = _Appender(rows_path)
    attempt_log = _Appender(attempts_path, fsync=False)
    reused = 0
    try:
        for ref in refs:
            if ref.sample_id not in preds:
                rows[ref.sample_id] = missing_row(ref, fmt)
                continue
            text = preds[ref.sample_id]
            key = prediction_key(ref.sample_id, text, fmt, point_count, ref.seed, EVALUATOR_VERSION)
            if key in stored and stored[key].get("sample_id") == ref.sample_id:
                rows[ref.sample_id] = stored[key]
                reused += 1
            elif attempts.get(key, 0) >= MAX_ATTEMPTS:
                rows[ref.sample_id] = row = _crash_row(ref, text, fmt, key, attempts[key])
                appender.write(row)
            else:
                todo.append((ref, text, key))
        if todo:
            require_sandbox(config)
        t0 = time.perf_counter()
        sandbox_info = _run(todo, rows, fmt, workers, config, point_count, appender, attempt_log, progress, attempts)
        seconds = time.perf_counter() - t0
    finally:
        appender.close()
        attempt_log.close()
    context = {"release": release.name, "split": split, "format": fmt, "point_count": point_count,
               "isolation": config.isolation, "predictions": inputs.stats(), "evaluator": EVALUATOR_VERSION}
    report = build_report([rows[r.sample_id] for r in refs], context)
    write_json(out, report)
    startup = float(sandbox_info.pop("startup_s", 0.0)) if sandbox_info else 0.0
    return RunResult(report, out, rows_path, len(todo), reused, seconds, min(workers, max(1, len(todo))),
                     sandbox_info, startup)


def _run(todo: list[tuple[Reference, str, str]], rows: dict[str, dict[str, Any]], fmt: str, workers: int,
         config: SandboxConfig, point_count: int, appender: _Appender, attempt_log: _Appender,
         progress: Callable[[int, int], None] | None, tried: dict[str, int]) -> dict[str, Any]:
    if not todo:
        return {}
    jobs: queue.Queue[tuple[Reference, str, str]] = queue.Queue()
    for item in todo:
        jobs.put(item)
    cache, lock, errors = _RefCache(), threading.Lock(), []
    info: dict[str, Any] = {}
    done = [0]
    stop = threading.Event()

    def worker() -> None:
        server = SandboxServer(config)
        try:
            t0 = time.perf_counter()
            server.start()  # eagerly, so that its start-up is measured apart
            with lock:
                info["startup_s"] = max(info.get("startup_s", 0.0), time.perf_counter() - t0)

            def todo_items() -> Iterator[tuple[Reference, str, str]]:
                while True:
                    try:
                        yield jobs.get_nowait()
                    except queue.Empty:
                        return

            def record(row: dict[str, Any]) -> None:
                appender.write(row)
                with lock:
                    rows[row["sample_id"]] = row
                    done[0] += 1
                    if server.info and "isolation" not in info:
                        info.update(server.info)
                    if progress:
                        progress(done[0], len(todo))

            evaluate_rows(todo_items(), fmt, server, point_count, cache.info,
                          lambda ref, key: attempt_log.write({"key": key, "sample_id": ref.sample_id}), record, stop,
                          alone=lambda key: tried.get(key, 0) > 0)
        except BaseException as exc:  # noqa: BLE001 - surfaced by the main thread
            errors.append(exc)
            stop.set()
        finally:
            server.close()
            with lock:  # more starts than workers: a server died (or was replaced) during the run
                info["server_starts"] = info.get("server_starts", 0) + server.starts

    threads = [threading.Thread(target=worker, name=f"cadforge-eval-{i}", daemon=True)
               for i in range(min(workers, len(todo)))]
    for t in threads:
        t.start()
    try:
        for t in threads:
            while t.is_alive():
                t.join(0.5)
    except KeyboardInterrupt:
        stop.set()
        for t in threads:
            t.join(30)
        raise
    if errors:
        raise errors[0]
    return info


def print_progress(done: int, total: int) -> None:  # pragma: no cover - cosmetic
    if done == total or done % 25 == 0:
        print(f"evaluated {done}/{total}", file=sys.stderr, flush=True)
