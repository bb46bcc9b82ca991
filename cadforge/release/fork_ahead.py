"""Candidate children forked one candidate ahead, so a fork's cost is off the candidate's critical path.

A fork of the warm worker copies its page tables (~1,900 mappings, ~220 MB of anonymous memory after
:func:`~cadforge.release.execution.preload_pipeline`): milliseconds of parent CPU during which, with
:func:`~cadforge.release.sandbox.start_isolated`, the candidate has not started yet. :func:`start_ahead`
hands the candidate instead to a *spare*: a child forked during the previous call that waits for one
request on a pipe; then it forks the next spare, while the candidate computes. The first call of a
process has no spare and forks directly.

The spare is a snapshot of the parent at the previous call, so a request carries what it runs by
value and by reference only: the function (pickled by qualified name, resolved in the snapshot), its
arguments, the limits, the parent's environment and working directory (applied before the call). A
request that does not pickle (a lambda, a local function) runs in a direct fork, as does one whose
spare died. What the parent changed in memory since the previous call (a monkeypatched module) is not
seen by a spare: use :func:`start_ahead` only for functions that depend on their arguments and the
preloaded modules, as the release pipeline's producer does. Everything after the hand-over (rlimits,
wall-clock kill, result pipe, crash and out-of-memory classification, early reaping) is
:func:`~cadforge.release.sandbox.start_isolated`'s; the wall-clock limit runs from the hand-over.

A spare lives until it is used, until :func:`dismiss_spare` (or interpreter exit) closes its pipe, or
until its parent dies (``PR_SET_PDEATHSIG``). Forking the next spare still costs the parent's CPU once
per candidate: with as many workers as cores the throughput is unchanged; what one worker gains is
the fork's wall time per candidate.
"""

from __future__ import annotations

import atexit
import os
import pickle
import signal
import sys
import time
from collections.abc import Callable
from contextlib import suppress
from dataclasses import dataclass
from typing import Any

from cadforge.release import sandbox
from cadforge.release.sandbox import IsolatedChild, Limits, start_isolated

__all__ = ["dismiss_spare", "spare_pid", "start_ahead"]

_HDR = 8
_DEFAULT_LIMITS = Limits()


@dataclass(frozen=True)
class _Spare:
    """A forked child waiting for its request: where to write it, where its result comes back."""

    pid: int
    request_w: int
    result_r: int
    owner: int  # the pid that forked it (a child of that process inherits this record, not the spare)
    mem0: list[float]  # /proc/self/statm of the parent at the fork, MiB (size, resident, shared)


_SPARE: _Spare | None = None


def spare_pid() -> int | None:
    """The pid of this process's waiting spare, if any."""
    return _SPARE.pid if _SPARE is not None and _SPARE.owner == os.getpid() else None


def _statm_mb() -> list[float]:
    with open("/proc/self/statm") as fh:
        return [int(x) * os.sysconf("SC_PAGE_SIZE") / 2**20 for x in fh.read().split()[:3]]


def _read_request(fd: int) -> bytes | None:
    """The length-prefixed request, or None at end of file (dismissed)."""
    buf = bytearray()
    while len(buf) < _HDR or len(buf) < _HDR + int.from_bytes(buf[:_HDR], "little"):
        chunk = os.read(fd, 1 << 20)
        if not chunk:
            return None
        buf += chunk
    return bytes(buf[_HDR:])


def _spare_main(request_r: int, result_w: int, parent_pid: int) -> None:
    """Body of a spare: wait for the request, take on the parent's environment, then run as a candidate child."""
    try:
        os.setpgid(0, 0)
        if sandbox._prctl is not None:
            sandbox._prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG: die with the parent
            if os.getppid() != parent_pid:
                os._exit(1)
        data = _read_request(request_r)
        if data is None:
            os._exit(0)
        os.close(request_r)
        fn, args, kwargs, limits, environ, cwd = pickle.loads(data)
        os.environ.clear()
        os.environ.update(environ)
        os.chdir(cwd)
    except BaseException:  # noqa: BLE001 - never unwind into the caller's code
        os._exit(70)
    sandbox._child(fn, args, kwargs, limits, result_w, None, parent_pid)  # never returns


def _fork_spare() -> None:
    """Fork the next spare (this process must be single-threaded here, as for start_isolated)."""
    global _SPARE
    with suppress(Exception):  # else buffered parent output is written again by the child
        sys.stdout.flush()
        sys.stderr.flush()
    request_r, request_w = os.pipe()
    result_r, result_w = os.pipe()
    mem0, parent_pid = _statm_mb(), os.getpid()
    try:
        pid = os.fork()
    except BaseException:
        for fd in (request_r, request_w, result_r, result_w):
            os.close(fd)
        raise
    if pid == 0:
        os.close(request_w)
        os.close(result_r)
        _spare_main(request_r, result_w, parent_pid)
    os.close(request_r)
    os.close(result_w)
    _SPARE = _Spare(pid, request_w, result_r, parent_pid, mem0)


def _take_spare() -> _Spare | None:
    """This process's spare, removed from the slot (None: none, or one inherited from a parent process)."""
    global _SPARE
    spare, _SPARE = _SPARE, None
    if spare is None:
        return None
    if spare.owner != os.getpid():  # inherited through a fork: the spare is not our child
        for fd in (spare.request_w, spare.result_r):
            with suppress(OSError):
                os.close(fd)
        return None
    return spare


def _discard(spare: _Spare) -> None:
    """Kill and reap a spare that will not be used; close its pipes."""
    with suppress(OSError):
        os.kill(spare.pid, signal.SIGKILL)
    with suppress(ChildProcessError):
        os.waitpid(spare.pid, 0)
    for fd in (spare.request_w, spare.result_r):
        with suppress(OSError):
            os.close(fd)


def _hand_over(spare: _Spare, request: bytes, limits: Limits) -> IsolatedChild | None:
    """Send the request to the spare; its child handle, or None (spare discarded) if it died meanwhile."""
    try:
        if os.waitpid(spare.pid, os.WNOHANG)[0] != 0:  # exited (killed from outside?)
            _discard(spare)
            return None
        view = memoryview(len(request).to_bytes(_HDR, "little") + request)
        while view:
            view = view[os.write(spare.request_w, view):]
    except (OSError, ChildProcessError):
        _discard(spare)
        return None
    os.close(spare.request_w)
    return IsolatedChild(spare.pid, spare.result_r, None, limits, time.perf_counter(), [spare.result_r], spare.mem0)


def start_ahead(fn: Callable[..., Any], *args: Any, limits: Limits = _DEFAULT_LIMITS, **kwargs: Any) -> IsolatedChild:
    """:func:`~cadforge.release.sandbox.start_isolated` (no captured output) through the spare forked at the
    previous call, then fork the next spare; see the module docstring for what a spare sees.

    The caller must be single-threaded at this call and must :meth:`~IsolatedChild.wait` (or kill) the
    child it returns, exactly as for ``start_isolated``.
    """
    global _SPARE
    spare = _take_spare()
    try:
        request: bytes | None = pickle.dumps((fn, args, kwargs, limits, dict(os.environ), os.getcwd()),
                                             pickle.HIGHEST_PROTOCOL)
    except Exception:  # noqa: BLE001 - e.g. a lambda: it runs in a direct fork
        request = None
    child = None
    if spare is not None and request is not None:
        sandbox._reap_finished()
        child = _hand_over(spare, request, limits)
    elif spare is not None:
        _SPARE = spare  # unused: keep it for the next call
    if child is None:
        child = start_isolated(fn, *args, limits=limits, **kwargs)
    if _SPARE is None:
        _fork_spare()  # while the candidate computes
    return child


def dismiss_spare() -> bool:
    """Stop and reap this process's waiting spare (True if there was one); the next call forks directly."""
    spare = _take_spare()
    if spare is None:
        return False
    _discard(spare)
    return True


atexit.register(dismiss_spare)
