"""Process isolation for per-candidate CAD kernel work.

OCCT may segfault, hang inside C++ or allocate without bound. :func:`run_isolated`
forks the pre-imported worker per candidate so that costs one candidate, never the
worker; :class:`IsolatedRunner` does so for multi-threaded parents via a server.
"""

from __future__ import annotations

import ctypes
import faulthandler
import fcntl
import gc
import importlib
import multiprocessing as mp
import os
import pickle
import re
import resource
import select
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from contextlib import suppress
from dataclasses import dataclass
from typing import Any

OUTPUT_TAIL_BYTES = 64 * 1024
_CHUNK, _HDR, _PAGE_MB = 1 << 20, 8, os.sysconf("SC_PAGE_SIZE") / 2**20
_OOM_RE = re.compile(r"Standard_OutOfMemory|bad_alloc|out of memory|OutOfMemory", re.I)
_OOM_FALLBACK = pickle.dumps(("err", "MemoryError", "out of memory (while reporting)", "", True, None))
_OOM_FALLBACK = len(_OOM_FALLBACK).to_bytes(_HDR, "little") + _OOM_FALLBACK  # pre-built
_LIBC = ctypes.CDLL(None, use_errno=True)
_prctl = getattr(_LIBC, "prctl", None)  # Linux; None elsewhere
_MADV_COLLAPSE, _HUGE = 25, 2 << 20  # Linux >= 6.1: make a range transparent huge pages, now


@dataclass(frozen=True)
class Limits:
    """Resource limits for one isolated call (``None`` leaves a limit unchanged).

    Attributes:
        address_space_mb: ``RLIMIT_AS`` in MiB, absolute (cadquery alone maps ~1.05 GB).
        cpu_seconds: ``RLIMIT_CPU`` soft limit (SIGXCPU); the hard limit is 2 s later.
        file_size_mb: ``RLIMIT_FSIZE`` in MiB (larger writes fail with EFBIG).
        open_files: ``RLIMIT_NOFILE``.
        wall_seconds: Wall-clock limit, enforced by the parent with SIGKILL.
        max_result_mb: Largest pickled result accepted (else the child is killed).
    """

    address_space_mb: int | None = 4096
    cpu_seconds: int | None = 120
    file_size_mb: int | None = 512
    open_files: int | None = 256
    wall_seconds: float = 60.0
    max_result_mb: int | None = 1024


@dataclass(frozen=True)
class ForkImage:
    """What :func:`prepare_fork_image` did to the process that forks candidates.

    Attributes:
        frozen_objects: Objects moved to the collector's permanent generation.
        anonymous_mb: Anonymous memory of the process (what a fork copies the page tables of).
        huge_mb: Of it, what 2 MiB pages map (one page-table entry each instead of 512).
        seconds: Time the preparation took.
    """

    frozen_objects: int
    anonymous_mb: int
    huge_mb: int
    seconds: float


def prepare_fork_image(min_resident: float = 0.9) -> ForkImage:
    """Make this warm process cheaper to fork; call it once, after the last import and warm-up.

    A fork copies one page-table entry per resident page of private memory and the child's exit
    tears them down again, so both cost in proportion to the parent's anonymous memory (~235 MB
    after :func:`~cadforge.release.execution.preload_pipeline`). Here, best effort (Linux):

    * ``gc.collect()`` then ``gc.freeze()``: the parent's own collections no longer walk (and write)
      the objects its children share with it;
    * ``malloc_trim(0)``: free heap pages go back to the kernel instead of being copied;
    * ``MADV_COLLAPSE`` on each 2 MiB-aligned chunk of private anonymous memory (the heap included)
      that is at least ``min_resident`` resident: such a chunk is then one huge page, copied by
      fork as one entry instead of 512. A child's first write to it splits it and copies 4 KiB,
      as before. Measured on the 2-core VM: fork 27 -> 15 ms CPU, the child's exit 29 -> 16 ms.
    """
    start = time.perf_counter()
    gc.collect()
    gc.freeze()
    with suppress(AttributeError, OSError):
        _LIBC.malloc_trim(0)
    with suppress(AttributeError, OSError):
        _collapse_anonymous(min_resident)
    mem = {"Anonymous:": 0, "AnonHugePages:": 0}
    with suppress(OSError), open("/proc/self/smaps_rollup") as fh:
        for key, kib, *_ in (line.split() for line in fh):
            if key in mem:
                mem[key] = int(kib) >> 10
    return ForkImage(gc.get_freeze_count(), mem["Anonymous:"], mem["AnonHugePages:"],
                     round(time.perf_counter() - start, 3))


def _collapse_anonymous(min_resident: float) -> None:
    """MADV_COLLAPSE the 2 MiB chunks of private anonymous mappings that are at least ``min_resident`` resident."""
    madvise, mincore = _LIBC.madvise, _LIBC.mincore
    madvise.argtypes = mincore.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
    page = os.sysconf("SC_PAGE_SIZE")
    vec = ctypes.create_string_buffer(_HUGE // page)
    need = int(min_resident * (_HUGE // page))
    with open("/proc/self/maps") as fh:
        regions = [line.split() for line in fh]
    for fields in regions:
        if fields[1] != "rw-p" or (len(fields) > 5 and fields[5] != "[heap]"):
            continue  # only private anonymous memory (file-backed data stays as it is)
        lo, hi = (int(x, 16) for x in fields[0].split("-"))
        chunk = -(-lo // _HUGE) * _HUGE
        while chunk + _HUGE <= hi:
            if mincore(chunk, _HUGE, vec) == 0 and sum(b & 1 for b in vec.raw) >= need:
                madvise(chunk, _HUGE, _MADV_COLLAPSE)  # fails harmlessly (EAGAIN, ENOMEM, EINVAL: old kernel)
            chunk += _HUGE


@dataclass
class Outcome:
    """Result of one isolated call.

    Attributes:
        status: One of ``"ok"``, ``"error"``, ``"timeout"``, ``"crash"``, ``"oom"``.
        value: Return value when ``status == "ok"``.
        error_type: Exception class name for ``"error"``/``"oom"``.
        message: Exception message, or a description such as ``"killed by SIGSEGV"``.
        signal: Signal that terminated the child, if any.
        wall_s: Wall time from fork to reap, in seconds.
        max_rss_mb: Peak resident set size of the child in MiB.
        traceback: Formatted child traceback for ``"error"``/``"oom"``.
        output: Last 64 KiB of the child's stdout+stderr if ``capture_output``.
    """

    status: str
    value: Any = None
    error_type: str | None = None
    message: str = ""
    signal: int | None = None
    wall_s: float = 0.0
    max_rss_mb: float | None = None
    traceback: str = ""
    output: str = ""


def _child(fn: Callable[..., Any], args: tuple[Any, ...], kwargs: dict[str, Any], limits: Limits, res_w: int,
           out_w: int | None, parent_pid: int) -> None:
    """Body of the forked child; never returns (always ends in ``os._exit``)."""
    try:
        gc.freeze()  # O(1); keeps the child's GC off inherited pages (copy-on-write)
        os.setpgid(0, 0)
        if _prctl is not None:
            _prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG: die with the parent
            if os.getppid() != parent_pid:
                os._exit(1)
        # in case the parent had closed std fds
        res_w = fcntl.fcntl(res_w, fcntl.F_DUPFD, 3) if res_w <= 2 else res_w
        out_w = fcntl.fcntl(out_w, fcntl.F_DUPFD, 3) if out_w is not None and out_w <= 2 else out_w
        null = os.open(os.devnull, os.O_RDWR)
        for fd, src in ((0, null), (1, out_w or null), (2, out_w or null)):
            os.dup2(src, fd)
        os.close(null)
        sys.stdout = open(1, "w", closefd=False, errors="backslashreplace")  # noqa: SIM115
        sys.stderr = open(2, "w", closefd=False, errors="backslashreplace")  # noqa: SIM115
        if faulthandler.is_enabled():  # e.g. pytest's: dump to the child's own stderr
            faulthandler.enable(sys.stderr)
        cpu = None if limits.cpu_seconds is None else max(1, int(limits.cpu_seconds))

        def mib(v: float | None) -> int | None:
            return None if v is None else int(v) << 20

        for res, soft, hard in [
            (resource.RLIMIT_CORE, 0, 0),  # crashes must not litter core files
            (resource.RLIMIT_AS, mib(limits.address_space_mb), None),
            (resource.RLIMIT_CPU, cpu, cpu and cpu + 2),  # SIGXCPU first, SIGKILL 2 s later
            (resource.RLIMIT_FSIZE, mib(limits.file_size_mb), None),
            (resource.RLIMIT_NOFILE, limits.open_files, None),
        ]:
            if soft is not None:
                hard, cur_hard = (soft if hard is None else hard), resource.getrlimit(res)[1]
                if cur_hard != resource.RLIM_INFINITY:
                    soft, hard = min(soft, cur_hard), min(hard, cur_hard)
                resource.setrlimit(res, (soft, hard))
        os.environ["OMP_NUM_THREADS"] = "1"
        if (osd := sys.modules.get("OCP.OSD")) is not None:  # also avoids pool threads
            with suppress(Exception):  # that fork did not copy
                osd.OSD_ThreadPool.DefaultPool_s().SetNbDefaultThreadsToLaunch(1)
        try:
            try:
                value = fn(*args, **kwargs)
                body = pickle.dumps(("ok", value, _peak_rss_mb()), pickle.HIGHEST_PROTOCOL)
            except BaseException as exc:  # noqa: BLE001 - report everything, even SystemExit
                name, msg = type(exc).__qualname__, str(exc)
                tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
                oom = isinstance(exc, MemoryError) or bool(_OOM_RE.search(f"{name} {msg}"))
                body = pickle.dumps(("err", name, msg, tb, oom, _peak_rss_mb()))
            view = memoryview(len(body).to_bytes(_HDR, "little") + body)
        except MemoryError:
            view = memoryview(_OOM_FALLBACK)
        with suppress(Exception):
            sys.stdout.flush()
            sys.stderr.flush()
        while view:
            view = view[os.write(res_w, view):]
        os._exit(0)
    except BaseException:  # noqa: BLE001 - never unwind into the caller's code
        os._exit(70)


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


_UNREAPED: list[int] = []  # children that delivered their result and were left to exit on their own
_MAX_UNREAPED = 16


def _reap_finished() -> None:
    """Collect children left to exit; block on the oldest only when too many are pending."""
    for pid in list(_UNREAPED):
        try:
            done = os.waitpid(pid, 0 if len(_UNREAPED) > _MAX_UNREAPED else os.WNOHANG)[0] != 0
        except ChildProcessError:  # reaped elsewhere
            done = True
        if done:
            _UNREAPED.remove(pid)


def reap_all(timeout: float = 5.0) -> list[int]:
    """Wait up to ``timeout`` s for every child left to exit on its own; the pids still pending.

    :func:`run_isolated` reaps such children lazily, at its next call, so after a process's last call one
    may linger as a zombie until the process exits; call this where none may be left (a clean shutdown).
    """
    deadline = time.monotonic() + timeout
    _reap_finished()
    while _UNREAPED and time.monotonic() < deadline:
        time.sleep(0.01)
        _reap_finished()
    return list(_UNREAPED)


def _result_complete(buf: bytearray) -> bool:
    return len(buf) >= _HDR and int.from_bytes(buf[:_HDR], "little") == len(buf) - _HDR


def _kill_group(pid: int) -> None:
    for kill in (os.killpg, os.kill):  # the whole group, else at least the child
        with suppress(OSError):
            return kill(pid, signal.SIGKILL)


def run_isolated(fn: Callable[..., Any], *args: Any, limits: Limits = Limits(),
                 capture_output: bool = False, **kwargs: Any) -> Outcome:
    """Run ``fn(*args, **kwargs)`` in a forked child under resource limits.

    The caller must be single-threaded (else use :class:`IsolatedRunner`). The
    child gets its own process group, ``limits`` as rlimits, no core dumps,
    single-threaded OCCT, stdio on ``/dev/null`` and dies with the parent.

    Args:
        fn: Callable to run; inherited by fork, so only its result must be picklable.
        *args: Positional arguments for ``fn``.
        limits: Resource limits for the child.
        capture_output: Keep the last 64 KiB of stdout+stderr in ``Outcome.output``.
        **kwargs: Keyword arguments for ``fn``.

    Returns:
        Outcome: Child failures never raise (a ``KeyboardInterrupt`` in the parent
        kills and reaps the child, then propagates).
    """
    return start_isolated(fn, *args, limits=limits, capture_output=capture_output, **kwargs).wait()


class IsolatedChild:
    """A candidate child started by :func:`start_isolated`; :meth:`wait` supervises it to its outcome.

    Between the two the parent may do other work (the child's wall-clock limit runs from the
    fork); it must call :meth:`wait` (or :meth:`kill`) exactly once.
    """

    def __init__(self, pid: int, res_r: int, out_r: int | None, limits: Limits, start: float, fds: list[int],
                 mem0: list[float]):
        self.pid, self._res_r, self._out_r, self._limits = pid, res_r, out_r, limits
        self._start, self._fds, self._mem0, self._done = start, fds, mem0, False

    def wait(self) -> Outcome:
        if self._done:
            raise RuntimeError(f"child {self.pid} was waited for or killed already")
        self._done = True
        try:
            return _supervise(self.pid, self._res_r, self._out_r, self._limits, self._start, self._fds, self._mem0)
        finally:
            self._close()

    def kill(self) -> None:
        """Kill and reap the child without an outcome (the parent gave up on it); no-op once waited for."""
        if self._done:
            return
        self._done = True
        try:
            _kill_group(self.pid)
            with suppress(ChildProcessError):
                os.waitpid(self.pid, 0)
        finally:
            self._close()

    def _close(self) -> None:
        while self._fds:
            os.close(self._fds.pop())


def start_isolated(fn: Callable[..., Any], *args: Any, limits: Limits = Limits(),
                   capture_output: bool = False, **kwargs: Any) -> IsolatedChild:
    """Fork the child of :func:`run_isolated` and return at once; its :meth:`IsolatedChild.wait` gives the outcome.

    The caller must be single-threaded at this call (no other thread may run while it forks).
    """
    with suppress(Exception):  # else buffered parent output is written again by the child
        sys.stdout.flush()
        sys.stderr.flush()
    _reap_finished()
    start, fds = time.perf_counter(), list[int]()
    try:
        res_r, res_w = os.pipe()
        fds += (res_r, res_w)
        out_r: int | None = None
        out_w: int | None = None
        if capture_output:
            out_r, out_w = os.pipe()
            fds += (out_r, out_w)
        with open("/proc/self/statm") as fh:  # MiB: size, resident, shared (file-backed)
            mem0, parent_pid = [int(x) * _PAGE_MB for x in fh.read().split()[:3]], os.getpid()
        pid = os.fork()
    except BaseException:
        for fd in fds:
            os.close(fd)
        raise
    if pid == 0:  # the read ends stay open in the child; that is harmless
        _child(fn, args, kwargs, limits, res_w, out_w, parent_pid)
    for end in (res_w, out_w):
        if end is not None:
            os.close(end)
            fds.remove(end)
    return IsolatedChild(pid, res_r, out_r, limits, start, fds, mem0)


def _pump(fd: int, buf: bytearray, tail: bool, budget: int) -> bool:  # False at EOF
    for _ in range(budget):  # bounded, so the deadline is checked in between
        try:
            chunk = os.read(fd, _CHUNK)
        except BlockingIOError:
            return True
        if not chunk:
            return False
        buf += chunk
        if tail and len(buf) > 2 * OUTPUT_TAIL_BYTES:
            del buf[:-OUTPUT_TAIL_BYTES]  # bounded memory for chatty children
    return True


def _signaled(sig: int, rusage: Any, limits: Limits, mem0: list[float], base: dict[str, Any]) -> Outcome:
    """The outcome of a child killed by signal ``sig``: a CPU timeout, out of memory, or a crash."""
    name = signal.Signals(sig).name if sig in signal.valid_signals() else f"signal {sig}"
    cpu_hit = rusage is not None and rusage.ru_utime + rusage.ru_stime >= (limits.cpu_seconds or 1e9) - 0.05
    # Peak virtual size >= size at fork + anonymous RSS growth; OCCT (e.g. BRepMesh)
    # often segfaults rather than raising when malloc fails under RLIMIT_AS.
    peak = mem0[0] + max(0.0, base["max_rss_mb"] - (mem0[1] - mem0[2]))
    if sig == signal.SIGXCPU or (sig == signal.SIGKILL and cpu_hit):
        kind, msg = "timeout", f"exceeded {limits.cpu_seconds} s CPU limit ({name})"
    elif sig == signal.SIGKILL:
        kind, msg = "oom", "killed by SIGKILL not sent by the sandbox (OOM killer?)"
    elif limits.address_space_mb and peak >= 0.9 * limits.address_space_mb:
        kind, msg = "oom", f"killed by {name} at ~{peak:.0f} MB of address space"
    else:
        kind, msg = "crash", f"killed by {name}"
    return Outcome(kind, message=msg, signal=sig, **base)


def _supervise(pid: int, res_r: int, out_r: int | None, limits: Limits, start: float, fds: list[int],
               mem0: list[float]) -> Outcome:
    """Pump the child's pipes until it exits or a limit hits; always reap it."""
    bufs = {fd: bytearray() for fd in (res_r, out_r) if fd is not None}
    reaped, early, status, rusage, killed_for, poller = False, False, 0, None, None, select.poll()
    max_result = float("inf") if limits.max_result_mb is None else limits.max_result_mb << 20
    try:
        with suppress(OSError):
            os.setpgid(pid, pid)  # the child does it too; closes the killpg race
        for fd in bufs:
            os.set_blocking(fd, False)
            poller.register(fd, select.POLLIN)
        open_fds, pidfd = set(bufs), None
        with suppress(AttributeError, OSError):  # else (old kernel) poll waitpid every 20 ms
            fds.append(pidfd := os.pidfd_open(pid))
            poller.register(pidfd, select.POLLIN)
        while not reaped:
            remaining = start + limits.wall_seconds - time.perf_counter()
            if remaining <= 0 or len(bufs[res_r]) > max_result + _HDR:
                killed_for = "wall" if remaining <= 0 else "result"
                break
            wait = remaining if pidfd is not None else min(remaining, 0.02)
            events = {fd for fd, _ in poller.poll(int(wait * 1000) + 1)}
            if pidfd is None or pidfd in events:
                if os.waitid(os.P_PID, pid, os.WEXITED | os.WNOHANG | os.WNOWAIT) is not None:
                    _kill_group(pid)  # strays may hold our pipes; a zombie pins the pid
                    _, status, rusage = os.wait4(pid, 0)
                    reaped = True
            for fd in set(open_fds) if reaped else events & open_fds:
                if not _pump(fd, bufs[fd], fd == out_r, 1 << 30 if reaped else 16):
                    poller.unregister(fd)
                    open_fds.discard(fd)
            if not reaped and out_r is None and _result_complete(bufs[res_r]):
                # The child has nothing left to do but exit. Tearing down its address space
                # takes tens of ms; it is reaped later (_reap_finished) instead of waited for.
                _kill_group(pid)  # strays first: they must not outlive the candidate
                _UNREAPED.append(pid)
                reaped = early = True
    finally:
        if not reaped:  # limit hit, or KeyboardInterrupt/another error in the parent
            _kill_group(pid)
            _, status, rusage = os.wait4(pid, 0)
    base: dict[str, Any] = {
        "wall_s": time.perf_counter() - start,
        "max_rss_mb": None if early or rusage is None else rusage.ru_maxrss / 1024,
        "output": (bytes(bufs[out_r]) if out_r is not None else b"")[-OUTPUT_TAIL_BYTES:].decode(errors="replace")}
    if killed_for == "wall":
        return Outcome("timeout", message=f"exceeded {limits.wall_seconds:.1f} s wall clock",
                       signal=int(signal.SIGKILL), **base)
    if killed_for == "result":
        return Outcome("error", error_type="ResultTooLarge",
                       message=f"result exceeded {limits.max_result_mb} MB", **base)
    if os.WIFSIGNALED(status):
        return _signaled(os.WTERMSIG(status), rusage, limits, mem0, base)
    payload = bufs[res_r]
    if not _result_complete(payload):
        code = os.waitstatus_to_exitcode(status)
        return Outcome("crash", message=f"exited with code {code} without a result", **base)
    try:
        msg = pickle.loads(memoryview(payload)[_HDR:])
    except Exception as exc:  # noqa: BLE001 - e.g. a class the parent cannot import
        return Outcome("error", error_type=type(exc).__name__,
                       message=f"could not unpickle result: {exc}", **base)
    if base["max_rss_mb"] is None:
        base["max_rss_mb"] = msg[-1]  # the child's own peak
    if msg[0] == "ok":
        return Outcome("ok", value=msg[1], **base)
    name, text, tb, oom = msg[1:5]
    return Outcome("oom" if oom else "error", error_type=name, message=text, traceback=tb, **base)


def _call_named(qualified_name: str, payload: Any) -> Any:  # "package.module:attr.path"
    module_name, _, attr = qualified_name.partition(":")
    obj: Any = importlib.import_module(module_name)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj(payload)


def _server_main(conn: Any, preload: Sequence[str]) -> None:
    """Server loop: import ``preload`` once, then one :func:`run_isolated` per request."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the owner decides when we stop
    errors = {}
    for name in preload:
        try:
            importlib.import_module(name)
        except Exception as exc:  # noqa: BLE001 - reported to the owner
            errors[name] = repr(exc)
    conn.send(errors)
    with suppress(EOFError, OSError):
        while (req := conn.recv()) is not None:  # (name, payload, limits, capture)
            conn.send(run_isolated(_call_named, *req[:2], limits=req[2], capture_output=req[3]))


class IsolatedRunner:
    """Isolated execution for multi-threaded parents via a pre-imported server.

    The server starts once (``spawn`` or ``forkserver`` context), imports ``preload``
    and runs each request with :func:`run_isolated`. A lock serialises requests; the
    next :meth:`run` restarts a dead server. ``preload_errors``: failed preloads.

    Args:
        preload: Modules the server imports once (include those of the functions run).
        limits: Default limits for :meth:`run`.
        start_method: ``"spawn"`` or ``"forkserver"``.
        start_timeout: Seconds to wait for the server to finish its preload.
    """

    def __init__(self, preload: Sequence[str] = ("cadquery",), limits: Limits = Limits(),
                 start_method: str = "spawn", start_timeout: float = 120.0) -> None:
        self.preload, self.limits, self.start_timeout = list(preload), limits, start_timeout
        self.preload_errors: dict[str, str] = {}
        self.grace_seconds = 30.0  # past ``wall_seconds``, then the server counts as hung
        self._ctx: Any = mp.get_context(start_method)
        self._lock = threading.Lock()
        self._proc: Any = None
        self._conn: Any = None

    def _ensure_locked(self) -> None:
        if self._proc is not None and self._proc.is_alive():
            return
        self._stop_locked()
        self._conn, child_conn = self._ctx.Pipe()
        self._proc = self._ctx.Process(target=_server_main, args=(child_conn, self.preload),
                                       name="cadforge-sandbox", daemon=True)
        self._proc.start()
        child_conn.close()
        try:
            if not self._conn.poll(self.start_timeout):
                raise RuntimeError(f"sandbox server not ready after {self.start_timeout} s")
            self.preload_errors = self._conn.recv()
        except BaseException:
            self._stop_locked()
            raise

    def _stop_locked(self, graceful: bool = False) -> None:
        proc, conn, self._proc, self._conn = self._proc, self._conn, None, None
        if graceful and proc is not None and proc.is_alive():
            with suppress(OSError):
                conn.send(None)
                proc.join(5)
        if conn is not None:
            conn.close()
        if proc is not None:
            proc.kill()  # no-op if it already exited
            proc.join()

    def run(self, fn_qualified_name: str, payload: Any, limits: Limits | None = None,
            *, capture_output: bool = False) -> Outcome:
        """Run ``function(payload)`` isolated, in a fresh child of the server.

        Args:
            fn_qualified_name: ``"package.module:function"``, resolved in the child.
            payload: Single picklable argument for the function.
            limits: Limits for this call (default: the runner's).
            capture_output: As for :func:`run_isolated`.

        Returns:
            Outcome: As from :func:`run_isolated`; ``"crash"`` if the server died
            mid-request, ``"timeout"`` if it hung. Unpicklable requests raise.
        """
        limits = limits or self.limits
        request = pickle.dumps((fn_qualified_name, payload, limits, capture_output))
        with self._lock:
            self._ensure_locked()
            t0 = time.perf_counter()
            try:
                self._conn.send_bytes(request)
                if self._conn.poll(limits.wall_seconds + self.grace_seconds):
                    reply = self._conn.recv_bytes()
                    with suppress(Exception):  # e.g. the value's class is not importable here
                        answer: Outcome = pickle.loads(reply)
                        return answer
                    return Outcome("error", error_type="UnpicklingError", message="bad reply")
                status, message = "timeout", "sandbox server stopped answering"
            except (EOFError, OSError) as exc:
                status, message = "crash", f"sandbox server died: {exc!r}"
            except BaseException:  # e.g. KeyboardInterrupt: a stale reply may follow
                self._stop_locked()
                raise
            self._stop_locked()
            return Outcome(status, message=message, wall_s=time.perf_counter() - t0)

    def close(self) -> None:
        """Stop the server, gracefully first, then by SIGKILL."""
        with self._lock:
            self._stop_locked(graceful=True)

    def __enter__(self) -> IsolatedRunner:
        with self._lock:  # start eagerly; run() would start it lazily otherwise
            self._ensure_locked()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

