"""The evaluation server: a long-lived process inside the OS sandbox.

Started by :class:`cadforge.evaluation.sandbox_os.SandboxServer` (inside bubblewrap, or bare
with ``--unsafe-no-sandbox``), it imports cadquery and cadforge once, then answers JSON-line
requests on its stdin with JSON-line replies on its stdout. Each request runs in a fresh
forked child (:func:`cadforge.release.sandbox.run_isolated`: rlimits, wall-clock kill), so a
prediction that crashes the kernel costs that prediction only.

Started by root, the server first drops to the sandbox uid it is given (``--drop-uid``), which
clears every capability. After each request it empties ``/scratch`` completely (whatever the
prediction left there, anywhere in it), and asks to be replaced when it cannot.
The server is made non-dumpable (its memory and descriptors cannot be read through ``/proc``
by its children), keeps its protocol pipes off fds 0-2, and after each request, when it owns
its pid namespace, kills every process in the sandbox except itself and the namespace's init.
Replies are JSON, never pickles: the evaluator outside must not trust anything from here.

Before serving, the server backs its memory with huge pages where the kernel can
(:func:`cadforge.release.sandbox.prepare_fork_image`: cheaper forks and exits), and the children record the gate in progress
in a shared page (:func:`cadforge.evaluation.gates.use_stage_page`; the untrusted grandchild
unmaps it), so that a child's result is taken as soon as it is written, its exit not waited for.
"""

from __future__ import annotations

import ctypes
import importlib
import json
import mmap
import os
import resource
import shutil
import signal
import sys
import time
from collections.abc import Callable
from typing import Any

PRELOAD = ("numpy", "cadquery", "cadforge", "cadforge.cad.program", "cadforge.cad.feature_tree", "cadforge.cad.training_ir",
           "cadforge.geometry.step", "cadforge.geometry.pointcloud", "cadforge.cad.validity", "cadforge.cad.editability",
           "cadforge.release.sandbox", "cadforge.evaluation.gates", "cadforge.evaluation.seccomp",
           "cadforge.evaluation.editability_eval")
MAX_REQUEST_BYTES = 64 << 20
_PROTO: tuple[int, int] | None = None
_STAGE_PAGE: list[mmap.mmap | None] = [None]


def close_protocol_fds() -> None:
    """Close the server's protocol pipes (called first thing in every forked child)."""
    if _PROTO is not None:
        for fd in _PROTO:
            try:
                os.close(fd)
            except OSError:
                pass


def drop_privileges(uid: int) -> None:
    """Become ``uid``/``uid`` with no supplementary groups and no capabilities, irreversibly.

    Raises:
        OSError: the drop failed or did not hold (the server must then not serve).
    """
    os.setgroups([])
    os.setresgid(uid, uid, uid)
    os.setresuid(uid, uid, uid)
    with open("/proc/self/status") as fh:
        status = dict(line.split(":", 1) for line in fh if ":" in line)
    if os.getresuid() != (uid, uid, uid) or int(status.get("CapEff", "1"), 16) or int(status.get("CapPrm", "1"), 16):
        raise OSError(f"privilege drop to {uid} did not hold")
    try:
        os.setuid(0)
    except PermissionError:
        return
    raise OSError("privilege drop is reversible")


def empty_scratch(scratch: str) -> bool:
    """Remove everything inside ``scratch``, first giving back every permission a prediction took
    away; True when it is empty and writable again."""
    try:
        if os.stat(scratch).st_uid == os.getuid():  # a folder of our own (not the sandbox's tmpfs root)
            os.chmod(scratch, 0o700)
        for folder, dirs, _files in os.walk(scratch):  # top-down: each folder opened before it is walked
            for name in dirs:
                path = os.path.join(folder, name)
                if not os.path.islink(path):
                    os.chmod(path, 0o700)
        for entry in os.scandir(scratch):
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(entry.path, ignore_errors=True)
            else:
                os.unlink(entry.path)
        return not os.listdir(scratch) and os.access(scratch, os.W_OK | os.X_OK)
    except OSError:
        return False


def _probe_seccomp() -> str | None:
    """None when the seccomp filter installs and denies fork in a throwaway child, else why not."""
    from cadforge.evaluation import seccomp

    if not seccomp.available():
        return "unsupported platform"
    pid = os.fork()
    if pid == 0:
        code = 3
        try:
            seccomp.install_filter()
            try:
                child = os.fork()
                if child == 0:
                    os._exit(0)
                code = 2
            except PermissionError:
                code = 0
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    code = os.waitstatus_to_exitcode(status)
    return None if code == 0 else f"probe exit code {code}"


_WARM_PROGRAM = """params = Parameters()
params.add('w', 10.0, min=1.0, max=50.0, semantic_type='overall_length')

part = Part('warm_up', category='warm_up', parameters=params, seed=0, sample_id='warm_up', units='mm')
body = part.box(name='body', length=params['w'], width=params['w'], height=params['w'], semantic_type='main_body')

__all__ = ['part']
"""
"""A program in the real dialect (no import line: :func:`~cadforge.cad.program.load_program` provides the names)."""


def _threads() -> int:
    try:
        with open("/proc/self/status") as fh:
            return int(fh.read().split("Threads:")[1].split()[0])
    except (OSError, IndexError, ValueError):
        return -1


def _warm_up(scratch: str) -> str | None:
    """Run the thread-free first uses once before any fork (schema validation, STEP writer and
    reader set-up, meshing and sampling), so that every child does not pay for them again.

    Booleans are not warmed: OCCT starts a worker thread for them, and the server must stay
    single-threaded to fork safely. Returns None, or why the warm-up was skipped.
    """
    before = _threads()
    try:
        import cadquery as cq

        from cadforge.cad.feature_tree import tree_to_part
        from cadforge.cad.program import load_program
        from cadforge.cad.validity import check_solid
        from cadforge.geometry.pointcloud import sample_surface
        from cadforge.geometry.step import read_step, write_step

        tree_to_part(load_program(_WARM_PROGRAM).to_tree())
        solid = cq.Solid.makeBox(1.0, 2.0, 3.0)
        check_solid(solid)
        os.makedirs(scratch, exist_ok=True)
        path = write_step(solid, os.path.join(scratch, "warm_up.step"), product="warm_up")
        sample_surface(read_step(path), point_count=64, seed=0)
        os.unlink(path)
    except Exception as exc:  # noqa: BLE001 - an optimisation only
        return f"warm-up failed: {exc!r}"[:300]
    after = _threads()
    return None if after == before else f"warm-up changed the thread count {before} -> {after}"


def _sweep(own_namespace: bool) -> int:
    """Kill strays left by a request (only where the sandbox has its own pid namespace)."""
    killed = 0
    if own_namespace:
        me = os.getpid()
        for entry in os.listdir("/proc"):
            if entry.isdigit() and int(entry) not in (1, me):
                try:
                    os.kill(int(entry), signal.SIGKILL)
                    killed += 1
                except OSError:
                    pass
    while True:  # reap our own children, if any are left
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            break
        if pid == 0:
            break
    return killed


def _cpu_seconds() -> float:
    """CPU seconds (user + system) of the server and of every child it has reaped."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return round(own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime, 4)


def _stage(output: str) -> str | None:
    from cadforge.evaluation.gates import STAGE_MARK

    at = output.rfind(STAGE_MARK)
    if at < 0:
        return None
    return output[at + len(STAGE_MARK):].split("\n", 1)[0].strip()[:32] or None


def _handle(req: dict[str, Any], scratch: str, seccomp_ok: bool) -> dict[str, Any]:
    from cadforge.evaluation import editability_eval, gates
    from cadforge.release.sandbox import Limits, run_isolated

    kind: Any = req.get("kind")
    rid: Any = req.get("id")
    if kind == "ping":  # children left to exit on their own are reaped first: their CPU is then counted
        from cadforge.release.sandbox import reap_all

        reap_all(1.0)
        return {"id": rid, "status": "ok", "value": {"pid": os.getpid(), "cpu_s": _cpu_seconds()}}
    fn = {"predict": gates.evaluate_request, "edits": editability_eval.probe_request, "tree": gates.tree_request}.get(kind)
    if fn is None:
        return {"id": rid, "status": "error", "error_type": "BadRequest", "message": f"unknown kind {kind!r}"}
    timeout = float(req.get("timeout_s", 60.0))
    payload = dict(req.get("payload") or {})
    payload["scratch"] = os.path.join(scratch, f"r{int(rid)}")
    os.mkdir(payload["scratch"], 0o700)  # fresh: the whole scratch was emptied after the last request
    payload["seccomp"] = bool(seccomp_ok and payload.get("seccomp", True))
    payload["exec_budget_s"] = min(20.0, max(1.0, timeout / 2))
    limits = Limits(address_space_mb=int(req.get("memory_mb", 4096)), cpu_seconds=int(timeout * 2) + 5,
                    file_size_mb=512, open_files=256, wall_seconds=timeout, max_result_mb=64)
    cpu0 = _cpu_seconds()
    page = _STAGE_PAGE[0]
    if page is not None:  # the gate in progress is read from the shared page: the child's output is not
        page[:] = bytes(len(page))  # captured, and its result is taken without waiting for its exit
        outcome = run_isolated(_child_entry, fn, payload, limits=limits)
        stage = gates.read_stage_page(page)
    else:
        outcome = run_isolated(_child_entry, fn, payload, limits=limits, capture_output=True)
        stage = _stage(outcome.output)
    reply = {"id": rid, "status": outcome.status, "error_type": outcome.error_type,
             "message": (outcome.message or "")[:1000], "stage": stage,
             "wall_s": round(outcome.wall_s, 4), "max_rss_mb": outcome.max_rss_mb,
             "server_cpu_s": round(_cpu_seconds() - cpu0, 5)}  # its own and its reaped children's, a diagnostic
    if outcome.status == "ok":
        reply["value"] = outcome.value
    return reply


def _child_entry(fn: Callable[[dict[str, Any]], Any], payload: dict[str, Any]) -> Any:
    close_protocol_fds()
    return fn(payload)


def _write(fd: int, obj: dict[str, Any]) -> None:
    try:
        data = json.dumps(obj, allow_nan=False).encode() + b"\n"
    except (TypeError, ValueError) as exc:
        data = json.dumps({"id": obj.get("id"), "status": "error", "error_type": "BadReply",
                           "message": f"reply not JSON-serializable: {exc}"[:500]}).encode() + b"\n"
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def main(argv: list[str] | None = None) -> int:
    """Server entry point: ``python -m cadforge.evaluation.server --scratch DIR [--own-pid-namespace]``."""
    global _PROTO
    argv = list(sys.argv[1:] if argv is None else argv)
    scratch = argv[argv.index("--scratch") + 1] if "--scratch" in argv else os.getcwd()
    own_ns = "--own-pid-namespace" in argv
    if "--drop-uid" in argv:
        drop_privileges(int(argv[argv.index("--drop-uid") + 1]))
    proto_in, proto_out = os.dup(0), os.dup(1)
    _PROTO = (proto_in, proto_out)
    null = os.open(os.devnull, os.O_RDWR)
    os.dup2(null, 0)
    os.dup2(2, 1)  # stray prints (OCCT messages) go to the log, not into the protocol
    os.close(null)
    sys.stdout = sys.stderr
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        ctypes.CDLL(None).prctl(4, 0, 0, 0, 0)  # PR_SET_DUMPABLE 0
    except (OSError, AttributeError):
        pass
    t0 = time.perf_counter()
    errors = {}
    for name in PRELOAD:
        try:
            importlib.import_module(name)
        except Exception as exc:  # noqa: BLE001 - reported to the evaluator
            errors[name] = repr(exc)[:300]
    warm_problem = _warm_up(scratch) if not errors else "skipped"
    if not empty_scratch(scratch):  # from here on each request empties it after itself
        errors["scratch"] = f"{scratch} cannot be emptied"
    seccomp_problem = _probe_seccomp()
    from cadforge.release.sandbox import prepare_fork_image  # preloaded above

    huge_pages = prepare_fork_image().huge_mb // 2 if "--small-pages" not in argv else 0  # cheaper forks and exits
    if "--capture-stage" not in argv:
        from cadforge.evaluation import gates

        _STAGE_PAGE[0] = mmap.mmap(-1, gates.STAGE_BYTES)  # shared and anonymous: inherited by every fork
        gates.use_stage_page(_STAGE_PAGE[0])
    _write(proto_out, {"ready": True, "huge_pages": huge_pages, "warm_up": warm_problem, "threads": _threads(), "pid": os.getpid(),
                       "uid": os.getuid(), "seccomp": seccomp_problem is None, "seccomp_problem": seccomp_problem, "preload_errors": errors,
                       "import_s": round(time.perf_counter() - t0, 3), "python": sys.version.split()[0],
                       "own_pid_namespace": own_ns})
    reader = os.fdopen(proto_in, "rb", buffering=1 << 16, closefd=False)
    while True:
        line = reader.readline(MAX_REQUEST_BYTES)
        if not line or not line.strip():
            break
        try:
            req = json.loads(line)
        except ValueError:
            break
        if not isinstance(req, dict) or req.get("kind") == "stop":
            break
        try:
            reply = _handle(req, scratch, seccomp_problem is None)
        except Exception as exc:  # noqa: BLE001 - the server must answer every request
            reply = {"id": req.get("id"), "status": "crash", "error_type": type(exc).__name__,
                     "message": str(exc)[:1000]}
        reply["swept"] = _sweep(own_ns)
        if not empty_scratch(scratch):
            reply["restart"] = True
        _write(proto_out, reply)
        if reply.get("restart"):
            break
    return 0


if __name__ == "__main__":  # pragma: no cover - started by SandboxServer
    sys.exit(main())
