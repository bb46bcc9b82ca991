"""The gates a prediction passes, in order, and the failure taxonomy.

Gates (a prediction that fails one fails every later one)::

    syntax -> part_defined -> load -> build -> solid_valid -> step_valid -> point_cloud

* ``syntax``: the text parses (Python ``compile``; JSON for ``--format tree``; the IR grammar
  for ``--format ir``).
* ``part_defined``: a program assigns ``part`` at module level (read from the syntax tree,
  not executed); a tree has its ``part`` header and ``features``; an IR its ``PART`` line.
* ``load``: executing the program leaves a module-level :class:`cadforge.Part` whose recorded
  history converts to a feature tree that :func:`~cadforge.cad.feature_tree.tree_to_part` accepts.
* ``build``: the kernel builds the part; ``solid_valid``: one closed, BRepCheck-valid solid of
  positive volume; ``step_valid``: written as STEP AP214, read back, valid again with the same
  volume (relative 1e-6) and face count; ``point_cloud``: surface points sampled from the
  re-read solid with the reference sample's seed and the release's point count.

The static gates run in the evaluator (nothing is executed). Everything from ``load`` on runs
in :func:`evaluate_request`, inside a forked child of the sandboxed server. There the
program text itself is executed in a further child, :func:`run_untrusted`, that is confined
by seccomp and rlimits and that hands back only a JSON feature tree; the kernel gates then
rebuild the part from that tree, in a process the prediction's code never ran in.
"""

from __future__ import annotations

import ast
import base64
import contextlib
import fcntl
import json
import mmap
import os
import re
import resource
import select
import signal
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from cadforge.cad.part import Part

GATES = ("syntax", "part_defined", "load", "build", "solid_valid", "step_valid", "point_cloud")
"""The gates, in order."""

FAILURE_CLASSES = {
    "syntax": "the text does not parse (Python syntax, JSON or IR grammar)",
    "unknown_operation": "unknown operation, attribute or name (AttributeError, NameError, 'has no attribute')",
    "bad_keyword": "an unexpected keyword argument",
    "unresolved_selector": "a topology selector or reference resolved to nothing",
    "no_part": "no module-level `part`, or `part` is not a cadforge Part",
    "bad_argument": "an argument, parameter or reference the runtime rejects",
    "build_error": "the kernel failed to build a feature",
    "invalid_solid": "built, but not exactly one valid closed solid of positive volume",
    "step_error": "STEP export or re-read failed or changed the solid",
    "point_cloud_error": "surface sampling failed",
    "timeout": "wall-clock or CPU limit exceeded",
    "crash": "the process died (signal, abort, or the sandbox server died)",
    "memory": "memory limit exceeded",
    "sandbox_denied": "the program attempted I/O, processes or network that the sandbox refused",
    "exec_error": "any other exception raised by the program",
    "missing": "no prediction for this sample",
}
"""Failure classes (first match wins, see :func:`classify_error`) and what each means. The first four are
the real benchmark harness's classes, matched in its order; the others split its ``other``."""

HARNESS_CLASSES = {"syntax": "syntax_error", "unknown_operation": "unknown_attribute",
                   "bad_keyword": "unexpected_keyword", "unresolved_selector": "unresolved_reference"}
"""Our failure class -> the real harness's (syntax error, unknown attribute, unexpected keyword, unresolved
topology reference); every other class is its ``other`` (:func:`harness_class`)."""

MAX_PREDICTION_CHARS = 1_000_000
MAX_TREE_BYTES = 32 << 20
MESSAGE_CHARS = 500
STAGE_MARK = "\x1ecadforge-gate:"
_OOM_RE = re.compile(r"Standard_OutOfMemory|bad_alloc|out of memory|OutOfMemory|Cannot allocate memory", re.I)
_OS_ERRORS = {"OSError", "PermissionError", "FileNotFoundError", "FileExistsError", "IsADirectoryError",
              "NotADirectoryError", "ConnectionError", "ConnectionRefusedError", "BlockingIOError",
              "ChildProcessError", "ProcessLookupError", "InterruptedError", "TimeoutError", "socket.gaierror"}
_SYNTAX_ERRORS = {"SyntaxError", "IndentationError", "TabError", "JSONDecodeError"}


def classify_error(types: list[str], message: str, gate: str) -> str:
    """The failure class of an exception (its class names, most derived first) at a gate.

    First match wins, in the real harness's order: syntax error, unknown attribute (``has no
    attribute``), unexpected keyword, unresolved topology reference (a selector that resolved to
    nothing); then our finer split of its ``other``. A kernel failure the build wraps
    (:class:`~cadforge.errors.BuildError`, ``kernel error AttributeError: ...``) stays a build error.
    """
    names, message = set(types), message or ""
    if names & _SYNTAX_ERRORS or ("FormatError" in names and gate == "syntax"):
        return "syntax"
    if "BuildError" not in names and (names & {"AttributeError", "NameError", "UnboundLocalError"}
                                      or "has no attribute" in message or "unknown operation" in message):
        return "unknown_operation"
    if "unexpected keyword" in message:
        return "bad_keyword"
    if "SelectorError" in names:
        return "unresolved_selector"
    if "MemoryError" in names or _OOM_RE.search(message):
        return "memory"
    if "FormatError" in names:
        return "no_part" if "no module-level `part`" in message else "bad_argument"
    if "BuildError" in names:
        return "build_error"
    if names & {"ParameterError", "OperationError", "ArgumentTypeError", "DependencyError", "CadforgeError"}:
        return "bad_argument"
    if names & _OS_ERRORS:
        return "sandbox_denied"
    if gate == "build":
        return "build_error"
    return "exec_error"


def harness_class(failure_class: str | None) -> str | None:
    """The real harness's class of one of ours (None for a prediction that passed every gate)."""
    if failure_class is None:
        return None
    return HARNESS_CLASSES.get(failure_class, "other")


def _clip(text: str, limit: int = MESSAGE_CHARS) -> str:
    text = str(text).replace("\x00", "")
    return text if len(text) <= limit else text[:limit] + "..."


def _exc_info(exc: BaseException) -> tuple[list[str], str]:
    try:
        message = _clip(str(exc)) or type(exc).__name__
    except Exception:  # noqa: BLE001 - a hostile __str__
        message = "<unprintable exception>"
    return [c.__name__ for c in type(exc).__mro__][:12], message


# static gates (evaluator side, nothing executed) ----------------------------------------------

def _assigns_part(stmts: list[ast.stmt]) -> bool:
    def targets(node: ast.AST) -> Iterator[str]:
        if isinstance(node, ast.Name):
            yield node.id
        elif isinstance(node, (ast.Tuple, ast.List)):
            for elt in node.elts:
                yield from targets(elt)
        elif isinstance(node, ast.Starred):
            yield from targets(node.value)

    for stmt in stmts:
        if isinstance(stmt, ast.Assign) and any("part" in targets(t) for t in stmt.targets):
            return True
        if isinstance(stmt, (ast.AnnAssign, ast.AugAssign)) and "part" in targets(stmt.target):
            return stmt.value is not None if isinstance(stmt, ast.AnnAssign) else True
        if isinstance(stmt, (ast.If, ast.For, ast.While, ast.With, ast.Try)):
            bodies = [getattr(stmt, f, []) for f in ("body", "orelse", "finalbody")]
            bodies += [h.body for h in getattr(stmt, "handlers", [])]
            if any(_assigns_part(b) for b in bodies):
                return True
        if isinstance(stmt, (ast.Import, ast.ImportFrom)) and any((a.asname or a.name) == "part" for a in stmt.names):
            return True
    return False


def static_gates(text: str, fmt: str = "program") -> tuple[list[str], dict[str, Any] | None, ast.Module | None]:
    """Run ``syntax`` and ``part_defined`` for a program without executing it.

    Returns:
        ``(passed, failure, module)``: the gates passed, ``None`` or ``{"gate", "class",
        "message"}``, and the parsed module (for the program metrics). Tree and IR
        predictions pass through (their static gates run in the sandbox, see
        :func:`evaluate_request`).
    """
    if len(text) > MAX_PREDICTION_CHARS:
        return [], {"gate": "syntax", "class": "syntax",
                    "message": f"prediction longer than {MAX_PREDICTION_CHARS} characters"}, None
    if fmt != "program":
        return [], None, None
    try:
        module = ast.parse(text, "prediction.py")  # compile(..., ast.PyCF_ONLY_AST)
        compile(module, "prediction.py", "exec")  # symbol-table errors ('return' outside function, ...)
    except SyntaxError as exc:
        return [], {"gate": "syntax", "class": "syntax", "message": _clip(f"line {exc.lineno}: {exc.msg}")}, None
    except (ValueError, RecursionError, MemoryError) as exc:  # NUL bytes, absurd nesting
        return [], {"gate": "syntax", "class": "syntax", "message": _clip(f"{type(exc).__name__}: {exc}")}, None
    if not _assigns_part(module.body):
        return ["syntax"], {"gate": "part_defined", "class": "no_part",
                            "message": "no module-level assignment to `part`"}, module
    return ["syntax", "part_defined"], None, module


# in-sandbox: the untrusted load, then the kernel gates --------------------------------------

_TIMES: dict[str, float] = {}
_LAST: list[Any] = [None, 0.0]
STAGE_BYTES = 32
_STAGE_PAGE: list[mmap.mmap | None] = [None]


def use_stage_page(page: mmap.mmap | None) -> None:
    """Also record the gate in progress in ``page``, a shared anonymous mapping of the server's that
    its forked children inherit: the server reads the gate of a timeout or crash there without
    capturing (and so waiting for the end of) the child's output. The untrusted grandchild unmaps it
    before the prediction runs (:func:`_confine`)."""
    _STAGE_PAGE[0] = page


def read_stage_page(page: mmap.mmap) -> str | None:
    """The gate last recorded in ``page`` (None when none was)."""
    raw = page[:STAGE_BYTES].split(b"\0", 1)[0]
    return raw.decode("ascii", "replace") or None


def _mark(stage: str) -> None:
    """Record the gate in progress on stdout and in the stage page (read by the server: it names the
    gate of a timeout or crash; the prediction's own code shares neither), and time it."""
    now = time.perf_counter()
    if _LAST[0] is not None:
        _TIMES[_LAST[0]] = _TIMES.get(_LAST[0], 0.0) + now - _LAST[1]
    _LAST[0], _LAST[1] = stage, now
    page = _STAGE_PAGE[0]
    if page is not None:
        page[:STAGE_BYTES] = stage.encode("ascii", "replace")[:STAGE_BYTES].ljust(STAGE_BYTES, b"\0")
    try:
        os.write(1, f"\n{STAGE_MARK}{stage}\n".encode())
    except OSError:
        pass


def _drop_stage_page() -> None:
    """Unmap the stage page (in the untrusted child: the prediction must not forge the gate it failed at)."""
    page, _STAGE_PAGE[0] = _STAGE_PAGE[0], None
    if page is not None:
        page.close()


def _confine(wfd: int, cpu_seconds: int, use_seccomp: bool, supervisor: int) -> int:
    """Body of the untrusted child before the prediction runs: fds, limits, seccomp."""
    _drop_stage_page()
    if wfd < 3:  # not expected (the supervising child's stdio is taken), but stay correct
        wfd = fcntl.fcntl(wfd, fcntl.F_DUPFD, 3)
    null = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):
        os.dup2(null, fd)
    os.closerange(3, wfd)  # everything the server and the supervising child hold, incl. `null`
    os.closerange(wfd + 1, max(1 << 16, resource.getrlimit(resource.RLIMIT_NOFILE)[0]))
    sys.stdout = open(1, "w", closefd=False)  # noqa: SIM115
    sys.stderr = open(2, "w", closefd=False)  # noqa: SIM115
    try:
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG: die with the supervising child
    except (OSError, AttributeError):
        pass
    if os.getppid() != supervisor:  # it died before PDEATHSIG was set
        os._exit(1)
    for res, soft, hard in ((resource.RLIMIT_CPU, cpu_seconds, cpu_seconds + 1),
                            (resource.RLIMIT_NPROC, 64, 64), (resource.RLIMIT_NOFILE, 64, 64),
                            (resource.RLIMIT_FSIZE, 16 << 20, 16 << 20), (resource.RLIMIT_CORE, 0, 0)):
        try:
            cur_soft, cur_hard = resource.getrlimit(res)
            if cur_hard != resource.RLIM_INFINITY:
                soft, hard = min(soft, cur_hard), min(hard, cur_hard)
            resource.setrlimit(res, (soft, hard))
        except (ValueError, OSError):
            pass
    if use_seccomp:
        from cadforge.evaluation import seccomp

        seccomp.install_filter()
    return wfd


def _untrusted_body(text: str) -> bytes:
    from cadforge.cad.program import load_program

    try:
        part = load_program(text, filename="prediction.py")
        tree = part.to_tree()
        return json.dumps({"ok": True, "tree": tree}).encode()
    except BaseException as exc:  # noqa: BLE001 - everything the program raises is a result
        types, message = _exc_info(exc)
        return json.dumps({"ok": False, "types": types, "message": message}).encode()


def run_untrusted(text: str, budget_s: float, use_seccomp: bool = True) -> dict[str, Any]:
    """Execute a program in a confined child; return its feature tree or its failure.

    The child's stdio is ``/dev/null``, every other descriptor is closed, it gets small
    rlimits (CPU, processes, files) and the seccomp filter, and it can only answer with JSON
    on one pipe. The caller (single-threaded) waits at most ``budget_s`` seconds.

    Returns:
        ``{"ok": True, "tree": ...}`` or ``{"ok": False, "class": ..., "message": ...}``.
    """
    rfd, wfd = os.pipe()
    supervisor = os.getpid()
    pid = os.fork()
    if pid == 0:
        _untrusted_child(rfd, wfd, text, budget_s, use_seccomp, supervisor)
    os.close(wfd)
    buf, killed_for, status = _collect_child(rfd, pid, budget_s)
    return _untrusted_result(bytes(buf), killed_for, status, budget_s)


def _untrusted_child(rfd: int, wfd: int, text: str, budget_s: float, use_seccomp: bool, supervisor: int) -> None:
    """The forked child: confine itself, run the program, write its answer on the pipe and exit."""
    data = b""
    try:
        os.close(rfd)
        wfd = _confine(wfd, max(1, int(budget_s) + 1), use_seccomp, supervisor)
        data = _untrusted_body(text)
    except BaseException as exc:  # noqa: BLE001 - e.g. seccomp refused
        data = json.dumps({"ok": False, "types": ["ConfinementError"], "message": _clip(repr(exc))}).encode()
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(wfd, view):]
    finally:
        os._exit(0)


def _collect_child(rfd: int, pid: int, budget_s: float) -> tuple[bytearray, str | None, int]:
    """Read the child's answer until it closes the pipe, the deadline or the size limit; then reap it.

    Returns the bytes read, why it was killed (``"timeout"``, ``"size"`` or None) and its wait status.
    """
    buf, deadline, killed_for = bytearray(), time.monotonic() + budget_s, None
    try:
        poller = select.poll()
        poller.register(rfd, select.POLLIN | select.POLLHUP)
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                killed_for = "timeout"
                break
            if not poller.poll(int(left * 1000) + 1):
                continue
            chunk = os.read(rfd, 1 << 20)
            if not chunk:
                break
            buf += chunk
            if len(buf) > MAX_TREE_BYTES:
                killed_for = "size"
                break
    finally:
        os.close(rfd)
        if not killed_for:  # it closed the pipe: give it until the deadline to exit
            killed_for = _await_exit(pid, deadline)
        if killed_for:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        _, status, _rusage = os.wait4(pid, 0)
    return buf, killed_for, status


def _await_exit(pid: int, deadline: float) -> str | None:
    """Wait until child ``pid`` has exited (not reaped), at most until ``deadline``; ``"timeout"`` when it has not.

    Woken by a pidfd as it exits (polled every 5 ms where pidfds are missing)."""
    pidfd = None
    with contextlib.suppress(AttributeError, OSError):
        pidfd = os.pidfd_open(pid)
    try:
        while os.waitid(os.P_PID, pid, os.WEXITED | os.WNOHANG | os.WNOWAIT) is None:
            left = deadline - time.monotonic()
            if left <= 0:
                return "timeout"
            if pidfd is None:
                time.sleep(min(0.005, left))
            else:
                select.select([pidfd], [], [], left)
    finally:
        if pidfd is not None:
            os.close(pidfd)
    return None


def _untrusted_result(data: bytes, killed_for: str | None, status: int, budget_s: float) -> dict[str, Any]:
    """The child's answer (untrusted JSON), or the failure its end tells."""
    if killed_for == "timeout":
        return {"ok": False, "class": "timeout", "message": f"program ran past {budget_s:.1f} s"}
    if killed_for == "size":
        return {"ok": False, "class": "exec_error", "message": f"result larger than {MAX_TREE_BYTES >> 20} MB"}
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        name = signal.Signals(sig).name if sig in signal.valid_signals() else str(sig)
        cls = "timeout" if sig in (signal.SIGXCPU, signal.SIGKILL) else "crash"
        return {"ok": False, "class": cls, "message": f"program killed by {name}"}
    try:
        reply = json.loads(data)
        if not isinstance(reply, dict) or "ok" not in reply:
            raise ValueError("not a result")
    except (ValueError, RecursionError, MemoryError):
        code = os.waitstatus_to_exitcode(status)
        return {"ok": False, "class": "exec_error", "message": f"program exited (code {code}) without a result"}
    if reply["ok"]:
        return {"ok": True, "tree": reply.get("tree")}
    types = [str(t) for t in reply.get("types", [])][:12] if isinstance(reply.get("types"), list) else []
    message = _clip(str(reply.get("message", "")))
    return {"ok": False, "class": classify_error(types, message, "load"), "message": message}


def _fail(result: dict[str, Any], gate: str, cls: str, message: str) -> dict[str, Any]:
    result.update(failed_gate=gate, failure_class=cls, message=_clip(message))
    return result


def _failed(result: dict[str, Any], gate: str, cls: str, message: str) -> None:
    _fail(result, gate, cls, message)


def _load(req: dict[str, Any], result: dict[str, Any]) -> Part | None:
    """Gates up to ``load``; returns the Part or None (``result`` then holds the failure)."""
    from cadforge.cad.feature_tree import loads_tree, tree_to_part
    from cadforge.cad.render import render_program
    from cadforge.cad.training_ir import ir_to_tree

    fmt, text = req["format"], req["text"]
    passed = result["passed"]
    if fmt == "program":
        passed += ["syntax", "part_defined"]  # checked by the evaluator before sending
        _mark("load")
        out = run_untrusted(text, float(req.get("exec_budget_s", 10.0)), bool(req.get("seccomp", True)))
        if not out["ok"]:
            _failed(result, "load", out["class"], out["message"])
            return None
        tree = out["tree"]
    else:
        _mark("syntax")
        try:
            tree = loads_tree(text) if fmt == "tree" else ir_to_tree(text)
        except BaseException as exc:  # noqa: BLE001
            types, message = _exc_info(exc)
            if fmt == "tree" or "FormatError" in types:
                _failed(result, "syntax", "syntax", message)
                return None
            passed += ["syntax", "part_defined"]  # ir_to_tree also loads: a semantic failure
            _failed(result, "load", classify_error(types, message, "load"), message)
            return None
        passed.append("syntax")
        if not (isinstance(tree, dict) and isinstance(tree.get("part"), dict) and "features" in tree):
            _failed(result, "part_defined", "no_part", "the document has no `part` header or `features`")
            return None
        passed.append("part_defined")
    _mark("load")
    try:
        part = tree_to_part(tree)
        if fmt != "program":
            result["program"] = render_program(part.to_tree())
    except BaseException as exc:  # noqa: BLE001
        types, message = _exc_info(exc)
        _failed(result, "load", classify_error(types, message, "load"), message)
        return None
    passed.append("load")
    return part


def tree_request(req: dict[str, Any]) -> dict[str, Any]:
    """Run one untrusted program and answer its feature tree (``{"ok": True, "tree": ...}``) or its failure.

    What ``cadforge ir|tree|to-program|replay PROGRAM.py`` asks the sandboxed server for when the
    program is not trusted: the same confined child the ``load`` gate runs a prediction in.
    """
    return run_untrusted(str(req["text"]), float(req.get("exec_budget_s", 10.0)), bool(req.get("seccomp", True)))


def evaluate_request(req: dict[str, Any]) -> dict[str, Any]:
    """Gates ``load`` to ``point_cloud`` for one prediction (runs in a forked child).

    Args:
        req: ``{"format", "text", "seed", "point_count", "scratch", "exec_budget_s", "seccomp"}``.

    Returns:
        JSON-ready ``{"passed", "failed_gate", "failure_class", "message", "solid", "points"}``;
        ``points`` is base64 of little-endian float32 ``(point_count, 3)``.
    """
    from cadforge.cad.validity import check_solid
    from cadforge.errors import CadforgeError
    from cadforge.geometry.pointcloud import sample_surface
    from cadforge.geometry.step import read_step, write_step

    result: dict[str, Any] = {"passed": [], "failed_gate": None, "failure_class": None, "message": ""}
    _TIMES.clear()
    result["timings"] = _TIMES  # filled in as the gates run (the same dict object)
    part = _load(req, result)
    if part is None:
        return result
    _mark("build")
    try:
        shape = part.build()
    except BaseException as exc:  # noqa: BLE001 - kernel errors arrive as many types
        types, message = _exc_info(exc)
        return _fail(result, "build", classify_error(types, message, "build"), message)
    result["passed"].append("build")
    _mark("solid_valid")
    report = check_solid(shape)
    result["solid"] = {"volume": report["volume"], "area": report["area"], "faces": len(shape.Faces())}
    if not report["ok"]:
        return _fail(result, "solid_valid", "invalid_solid", report["message"])
    result["passed"].append("solid_valid")
    _mark("step_valid")
    folder = Path(req["scratch"])
    try:
        folder.mkdir(parents=True, exist_ok=True)
        path = write_step(shape, folder / "prediction.step", product=part.name)
        reread = read_step(path)
        recheck = check_solid(reread)
        rel = abs(recheck["volume"] - report["volume"]) / report["volume"]
        faces, reread_faces = len(shape.Faces()), len(reread.Faces())
        if not recheck["ok"] or rel > 1e-6 or faces != reread_faces:
            return _fail(result, "step_valid", "step_error", f"STEP reload differs: valid={recheck['ok']} "
                         f"volume rel diff {rel:.3g} faces {faces} -> {reread_faces}")
    except (CadforgeError, Exception) as exc:  # noqa: BLE001
        types, message = _exc_info(exc)
        cls = classify_error(types, message, "step_valid")
        return _fail(result, "step_valid", cls if cls in ("memory",) else "step_error",
                     message.replace(str(folder), "<scratch>"))
    result["passed"].append("step_valid")
    _mark("point_cloud")
    try:
        import numpy as np

        cloud = sample_surface(reread, point_count=int(req["point_count"]), seed=int(req["seed"]))
        pts = np.ascontiguousarray(cloud.points, dtype="<f4")
        if pts.shape != (int(req["point_count"]), 3) or not np.isfinite(pts).all():
            return _fail(result, "point_cloud", "point_cloud_error", f"sampled {pts.shape[0]} points, "
                         f"expected {req['point_count']} finite points")
    except Exception as exc:  # noqa: BLE001
        types, message = _exc_info(exc)
        cls = classify_error(types, message, "point_cloud")
        return _fail(result, "point_cloud", "memory" if cls == "memory" else "point_cloud_error", message)
    result["passed"].append("point_cloud")
    result["points"] = base64.b64encode(pts.tobytes()).decode("ascii")
    _mark("done")
    result["cpu_s"] = _cpu_so_far()
    return result


def _cpu_so_far() -> dict[str, float]:
    """CPU seconds of this child so far and of its untrusted grandchild (a diagnostic for the benchmarks)."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return {"child": round(own.ru_utime + own.ru_stime, 5), "program": round(kids.ru_utime + kids.ru_stime, 5)}
