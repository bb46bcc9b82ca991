"""Tests for cadforge.release.fork_ahead: candidates handed to a spare forked one call earlier (real processes)."""

from __future__ import annotations

import ctypes
import os
import resource
import signal
import time

import pytest

from cadforge.release.fork_ahead import dismiss_spare, spare_pid, start_ahead
from cadforge.release.sandbox import Limits, reap_all, run_isolated

FAST = Limits(wall_seconds=10.0)


@pytest.fixture(autouse=True)
def _no_spare_left():
    dismiss_spare()
    yield
    dismiss_spare()
    reap_all()


def _me(tag):
    return tag, os.getpid(), os.environ.get("CADFORGE_AHEAD_PROBE"), os.getcwd()


def _cpu_limit():
    return resource.getrlimit(resource.RLIMIT_CPU)


def _zombie(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return False


def test_the_second_call_runs_in_the_spare_forked_by_the_first(tmp_path, monkeypatch):
    assert spare_pid() is None
    first = start_ahead(_me, "a", limits=FAST).wait()
    spare = spare_pid()
    assert first.status == "ok" and spare is not None and spare != first.value[1]
    monkeypatch.setenv("CADFORGE_AHEAD_PROBE", "set after the spare was forked")
    monkeypatch.chdir(tmp_path)
    second = start_ahead(_me, "b", limits=FAST).wait()
    assert second.status == "ok", second
    tag, pid, probe, cwd = second.value
    assert (tag, pid) == ("b", spare)  # the spare ran it
    assert probe == "set after the spare was forked" and cwd == str(tmp_path)  # the parent's state at the call
    assert spare_pid() not in (None, spare)  # the next one is waiting


def test_limits_crashes_and_timeouts_through_a_spare():
    start_ahead(_me, "warm", limits=FAST).wait()
    assert spare_pid() is not None
    out = start_ahead(_cpu_limit, limits=Limits(cpu_seconds=7, wall_seconds=10)).wait()
    assert out.status == "ok" and out.value == (7, 9)
    crash = start_ahead(ctypes.string_at, 0, limits=FAST).wait()
    assert crash.status == "crash" and crash.signal == signal.SIGSEGV
    t0 = time.perf_counter()
    slow = start_ahead(time.sleep, 30, limits=Limits(wall_seconds=0.5)).wait()
    assert slow.status == "timeout" and time.perf_counter() - t0 < 5  # the wall clock runs from the hand-over
    error = start_ahead(int, "not a number", limits=FAST).wait()
    assert error.status == "error" and error.error_type == "ValueError"


def test_what_does_not_pickle_runs_in_a_direct_fork_and_keeps_the_spare():
    start_ahead(_me, "warm", limits=FAST).wait()
    spare = spare_pid()
    out = start_ahead(lambda: os.getpid(), limits=FAST).wait()
    assert out.status == "ok" and out.value != spare and spare_pid() == spare


def test_a_dead_spare_is_replaced_by_a_direct_fork():
    start_ahead(_me, "warm", limits=FAST).wait()
    spare = spare_pid()
    os.kill(spare, signal.SIGKILL)
    time.sleep(0.1)
    out = start_ahead(_me, "after", limits=FAST).wait()
    assert out.status == "ok" and out.value[1] != spare
    assert not _zombie(spare)  # reaped when found dead


def test_dismiss_reaps_the_spare():
    start_ahead(_me, "warm", limits=FAST).wait()
    spare = spare_pid()
    assert dismiss_spare() and spare_pid() is None and not dismiss_spare()
    assert not os.path.exists(f"/proc/{spare}") or not _zombie(spare)
    with pytest.raises(ChildProcessError):
        os.waitpid(spare, os.WNOHANG)


def _ahead_in_a_child():
    """In a forked child, the parent's spare record is inherited but not used: it forks its own."""
    inherited = spare_pid()
    out = start_ahead(_me, "grandchild", limits=FAST).wait()
    mine = spare_pid()
    dismiss_spare()
    return inherited, out.status, mine is not None


def test_a_forked_child_does_not_use_its_parents_spare():
    start_ahead(_me, "warm", limits=FAST).wait()
    parent_spare = spare_pid()
    out = run_isolated(_ahead_in_a_child, limits=FAST)
    assert out.status == "ok" and out.value == (None, "ok", True)
    assert spare_pid() == parent_spare  # still waiting for this process
