"""The worker's deferred commit: the next fork takes the waiting work with no other thread alive,
a timer finishes it when no fork comes, and failing work is logged, never raised."""

from __future__ import annotations

import threading
import time

import pytest

from services.worker.deferred_commit import DeferredCommit


def _wait_for(predicate, timeout: float = 5.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline
        time.sleep(0.01)


def test_the_next_fork_takes_the_work_with_no_thread_alive():
    base = threading.active_count()
    deferred = DeferredCommit(delay_s=60)
    with deferred.forking() as work:
        assert work is None and threading.active_count() == base
    assert threading.active_count() == base + 1  # the timer starts after the fork
    ran = []
    deferred.defer(lambda: ran.append("first"))
    assert deferred.pending and ran == []
    with deferred.forking() as work:
        assert threading.active_count() == base  # joined: a forked child inherits no thread
        assert not deferred.pending
    work()
    assert ran == ["first"]
    deferred.flush()
    assert threading.active_count() == base


def test_the_timer_finishes_work_when_no_fork_comes():
    base = threading.active_count()
    deferred = DeferredCommit(delay_s=0.05)
    ran = []
    with deferred.forking():
        pass
    started = time.monotonic()
    deferred.defer(lambda: ran.append(time.monotonic() - started))
    _wait_for(lambda: ran)
    assert 0.04 <= ran[0] < 5 and not deferred.pending
    _wait_for(lambda: threading.active_count() == base)
    with deferred.forking() as work:  # nothing left for the next fork
        assert work is None


def test_zero_delay_and_no_timer_run_the_work_at_once(caplog):
    ran = []
    DeferredCommit(delay_s=0).defer(lambda: ran.append(1))
    DeferredCommit(delay_s=5).defer(lambda: ran.append(2))  # never forked: no timer to wait for
    assert ran == [1, 2]

    def broken():
        raise OSError("disk gone")

    DeferredCommit(delay_s=0).defer(broken)  # logged, not raised
    assert "deferred commit failed" in caplog.text
    with pytest.raises(ValueError, match="delay_s"):
        DeferredCommit(delay_s=-1)
