"""One accepted sample per worker process whose commit waits for the worker's next fork.

A task returns as soon as its candidate's child is done. The fsync and rename of the sample
folder and the recording transaction then run in the shadow of the *next* candidate: the next
task forks its child first and finishes the waiting sample while that child computes. This is
how ``cadforge generate`` overlaps work, with its main process committing while the pool computes.
When no next task forks within ``delay_s``, a timer thread finishes the sample instead.

Safety rests on the database, as for any task: the waiting sample's attempt is ``running`` and
its slot's advisory lock is held until it is recorded. A worker that dies first frees the lock,
and the scheduler queues the attempt again (a committed, unrecorded folder is adopted if its
hashes verify). The timer thread is started after a fork and joined before the next one, so a
candidate's child never inherits a thread.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

log = logging.getLogger("cadforge.worker")

Work = Callable[[], None]


class DeferredCommit:
    """At most one piece of deferred work (commit + record of one sample); running it never raises."""

    def __init__(self, delay_s: float):
        if delay_s < 0:
            raise ValueError(f"delay_s must be >= 0, got {delay_s}")
        self.delay_s = delay_s
        self._lock = threading.Lock()        # held while work runs and while the caller forks
        self._wake = threading.Condition()   # guards _work, _deposited and _stopping for the timer
        self._work: Work | None = None
        self._deposited = 0.0
        self._stopping = False
        self._timer: threading.Thread | None = None

    @property
    def pending(self) -> bool:
        return self._work is not None

    @contextmanager
    def forking(self) -> Iterator[Work | None]:
        """Stop the timer thread while the caller forks; yields the waiting work, now the caller's to run.

        The caller runs it (it never raises) after the fork, while its child computes. A fresh
        timer thread starts when the block ends: its start-up, too, happens in the child's shadow.
        """
        with self._lock:
            self._stop_timer()
            with self._wake:
                work, self._work = self._work, None
            yield work
            if self.delay_s > 0:
                self._timer = threading.Thread(target=self._timer_main, name="cadforge-deferred-commit", daemon=True)
                self._timer.start()

    def defer(self, work: Work) -> None:
        """Hold ``work`` for the next fork, or for ``delay_s`` at most (0, or no timer: run it now)."""
        with self._wake:
            previous, self._work = self._work, work
            self._deposited = time.monotonic()
            self._wake.notify_all()
        _run(previous)  # never in a worker: each fork takes what is waiting before the next defer
        if self.delay_s == 0 or self._timer is None:
            self.flush()

    def flush(self) -> None:
        """Run the waiting work now (worker process shutdown, tests)."""
        with self._lock:
            self._stop_timer()
            with self._wake:
                work, self._work = self._work, None
            _run(work)

    def _timer_main(self) -> None:
        with self._wake:
            while not self._stopping:
                left = self._deposited + self.delay_s - time.monotonic() if self._work is not None else None
                if left is not None and left <= 0:
                    break
                self._wake.wait(left)
            if self._stopping:
                return
        if not self._lock.acquire(blocking=False):
            return  # a fork or a flush is taking the work
        try:
            with self._wake:
                work, self._work = self._work, None
            _run(work)
        finally:
            self._lock.release()

    def _stop_timer(self) -> None:
        """Stop and join the timer thread (``_lock`` is held): no thread is left for a fork to inherit."""
        timer, self._timer = self._timer, None
        if timer is None or timer is threading.current_thread():
            return
        with self._wake:
            self._stopping = True
            self._wake.notify_all()
        timer.join()
        self._stopping = False


def _run(work: Work | None) -> None:
    if work is None:
        return
    try:
        work()
    except Exception:  # noqa: BLE001 - the work logs its own failures; this is the last guard
        log.exception("deferred commit failed")
