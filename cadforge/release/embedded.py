"""``cadforge generate`` on one machine: SQLite state, a local process pool, then the packager.

The scheduler (this process) plans candidates in slot order, claims their construction
signatures before any kernel work, and keeps a bounded number of candidates in flight on a pool
of worker processes. Each worker runs a candidate in a forked, resource-limited child that
writes a staging folder; this process commits the folder (fsync, rename, fsync the shard folder)
and then records it.
Killed at any moment, a re-run of the same command resumes: staging leftovers are removed and a
committed folder that was not yet recorded is adopted if its hashes verify.

``out`` may be an fsspec URL (``s3://bucket/prefix``, :mod:`cadforge.release.storage`): samples are then
uploaded under their final keys (``metadata.json`` last) and packaged from and to the bucket, while the
SQLite state and the staging folders live in a local work folder (``state``, default
:func:`~cadforge.release.storage.default_state_dir` of the URL). After every run the state is uploaded to
``<url>/.cadforge/state.sqlite``. Resuming: the local work folder's state is used when it is there, else
the bucket's copy is downloaded; uploaded samples that the state missed (a kill between upload and record)
are adopted if their hashes verify, like folders. A URL that holds objects but no cadforge state is refused.
"""

from __future__ import annotations

import multiprocessing
import queue
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cadforge.console import stdout_console
from cadforge.crashpoint import crash_point
from cadforge.errors import ReleaseFolderError
from cadforge.fsio import recover_asides
from cadforge.release.engine import (
    adopt_or_remove,
    plan_attempt,
    record_outcome,
)
from cadforge.release.execution import Producer, execute_candidate, preload_pipeline
from cadforge.release.layout import STAGING_DIR, STATE_FILE
from cadforge.release.planner import Planner
from cadforge.release.records import AttemptOutcome, Planned
from cadforge.release.sample import produce_sample
from cadforge.release.spec import ReleaseSpec
from cadforge.release.splits import check_split_sizes
from cadforge.release.sqlite_store import SqliteReleaseStore
from cadforge.release.storage import LocalStorage, ObjectStorage, ReleaseStorage, default_state_dir, storage_for

__all__ = ["ReleaseFolderError", "RunSummary", "check_output_folder", "generate_release", "reconcile"]


@dataclass
class RunSummary:
    out: str
    samples: int
    accepted: dict[int, int]
    targets: dict[int, int]
    attempts: int
    failures: dict[str, int]
    exhausted: list[int]
    seconds: float
    complete: bool
    adopted: int = 0
    removed: int = 0
    packaged: dict[str, Any] = field(default_factory=dict)


def check_output_folder(out: Path) -> None:
    """Refuse a folder that holds files but no cadforge state (it holds something else)."""
    if out.exists() and not out.is_dir():
        raise ReleaseFolderError(f"{out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / STATE_FILE).exists():
        raise ReleaseFolderError(f"{out} is not empty and holds no cadforge release; refusing to write into it")


def check_bucket(storage: ObjectStorage, work: Path) -> None:
    """Refuse a URL that holds objects but no cadforge state (neither in ``work`` nor in the bucket);
    fetch the bucket's state into ``work`` when ``work`` has none."""
    local = work / STATE_FILE
    if local.is_file() or storage.download(STATE_FILE, local):
        return
    if not storage.is_empty():
        raise ReleaseFolderError(f"{storage.location} is not empty and holds no cadforge release; refusing to write into it")


def reconcile(root: Path, store: SqliteReleaseStore, planner: Planner,
              storage: ReleaseStorage | None = None) -> tuple[int, int]:
    """Remove staging leftovers; adopt verified committed folders missing from the state, remove others.

    ``root`` holds the staging folder; ``storage`` (default: ``root`` itself) the committed samples.
    A folder set aside by a replacement that a crash interrupted is first put back or removed
    (:func:`~cadforge.fsio.recover_asides`), so a sample is never lost between two renames.
    """
    shutil.rmtree(root / STAGING_DIR, ignore_errors=True)
    storage = storage or LocalStorage(root)
    if isinstance(storage, LocalStorage):
        for shard in sorted(storage.root.glob("shard_*")):
            if shard.is_dir():
                recover_asides(shard)
    adopted = removed = 0
    for slot, rel in storage.unrecorded(store.recorded_relpaths()):
        if slot is None or slot not in planner.slots:
            storage.remove(rel)
            removed += 1
            continue
        done = adopt_or_remove(store, rel, slot, None, "adopted", storage=storage)
        adopted += done == "adopted"
        removed += done == "removed"
    return adopted, removed


def _worker_init() -> None:
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the scheduler handles Ctrl-C


def work_folder(out: Path | str, state: Path | None = None) -> Path:
    """The local folder of a release's SQLite state and staging: ``out`` itself, or for a URL ``state``
    (default :func:`~cadforge.release.storage.default_state_dir`)."""
    storage = storage_for(out)
    if storage.is_local:
        return Path(storage.location)
    return Path(state) if state is not None else default_state_dir(storage.location)


def generate_release(out: Path | str, spec: ReleaseSpec, workers: int = 1, progress: bool = True,
                     producer: Producer = produce_sample, package: bool = True, state: Path | None = None) -> RunSummary:
    """Generate (or resume) a release into ``out`` (a folder or a URL) and package it when every quota is met.

    ``state``: the local work folder of a release on a URL (see the module docstring); ignored for a folder.
    """
    started = time.time()
    if package:  # refused before anything is written: a non-zero split share that rounds to no sample
        check_split_sizes(spec)
    storage = storage_for(out)
    work = work_folder(out, state)
    if isinstance(storage, ObjectStorage):
        check_bucket(storage, work)
    else:
        check_output_folder(work)
    work.mkdir(parents=True, exist_ok=True)
    spec_json = spec.canonical_json()
    planner = Planner(spec)
    store = SqliteReleaseStore(work / STATE_FILE)
    closed = False
    try:
        store.initialise(spec_json, planner.slot_levels)
        adopted, removed = reconcile(work, store, planner, storage)
        _run(work, spec_json, planner, store, workers, progress, producer, storage)
        accepted = store.accepted_per_level()
        attempts = store.attempts()
        failures: dict[str, int] = {}
        for a in attempts:
            if a["outcome"] != "accepted":
                failures[a["outcome"]] = failures.get(a["outcome"], 0) + 1
        exhausted = store.exhausted_slots()
        complete = not exhausted and sum(accepted.values()) == spec.samples
        summary = RunSummary(storage.location, spec.samples, {lvl: accepted.get(lvl, 0) for lvl in planner.targets},
                             planner.targets, len(attempts), failures, exhausted, 0.0, complete, adopted, removed)
        if complete and package:
            from cadforge.release.package_rows import PackagedAttempt, PackagedSample
            from cadforge.release.packager import package_into

            summary.packaged = package_into(storage, spec, [PackagedSample.from_row(r) for r in store.samples()],
                                            [PackagedAttempt.from_row(a) for a in attempts], planner.targets, work=work)
            crash_point("package.done")  # every packaged file and folder is durable; the release is not yet complete
            store.set_status("complete")
        elif not complete:
            store.set_status("incomplete")
        store.close()
        closed = True
        if not storage.is_local:  # the bucket keeps a copy of the state (a resume from another machine)
            storage.upload(work / STATE_FILE, STATE_FILE)
        summary.seconds = round(time.time() - started, 3)
        return summary
    finally:
        if not closed:
            store.close()


def _deliver(results: queue.Queue[tuple[int, AttemptOutcome]],
             slot: int) -> tuple[Callable[[AttemptOutcome], None], Callable[[BaseException], None]]:
    """The pool's callbacks of one slot's candidate: its outcome, or a crash when its worker raised."""
    def done(outcome: AttemptOutcome) -> None:
        results.put((slot, outcome))

    def lost(exc: BaseException) -> None:
        results.put((slot, AttemptOutcome.failed("crash", f"worker: {exc!r}")))

    return done, lost


def _run(out: Path, spec_json: str, planner: Planner, store: SqliteReleaseStore, workers: int, progress: bool,
         producer: Producer, storage: ReleaseStorage | None = None) -> None:
    """Keep ``max(2, 2 * workers)`` candidates in flight on a process pool; commit (into ``storage``, default
    ``out``; staging is under ``out``) and record each outcome here."""
    pending = store.pending_slots()
    if not pending:
        return
    ctx = multiprocessing.get_context("fork")
    results: queue.Queue[tuple[int, AttemptOutcome]] = queue.Queue()
    todo = list(reversed(pending))  # pop() yields the lowest slot first
    in_flight: dict[int, Planned] = {}
    depth = max(2, workers * 2)
    max_attempts = planner.spec.max_attempts
    display = _Progress(planner, store) if progress else None
    preload_pipeline()  # once, here: the pool's workers (forked, also when replaced) inherit it
    pool = ctx.Pool(processes=workers, initializer=_worker_init, maxtasksperchild=200)
    try:
        while todo or in_flight:
            while todo and len(in_flight) < depth:
                slot, attempt = todo.pop()
                planned = plan_attempt(store, planner, slot, attempt)
                if display:
                    display.update()
                if planned is None:
                    continue
                in_flight[slot] = planned
                done, lost = _deliver(results, slot)
                pool.apply_async(execute_candidate, (planned.candidate, spec_json, str(out), producer),
                                 callback=done, error_callback=lost)
            slot, outcome = results.get()
            planned = in_flight.pop(slot)
            recorded = record_outcome(store, storage or out, planned, outcome, max_attempts)
            if recorded == "accepted":
                crash_point("commit.recorded")
            elif planned.candidate.attempt + 1 < max_attempts:
                todo.append((slot, planned.candidate.attempt + 1))
            if display:
                display.update()
    finally:
        pool.terminate()
        pool.join()
        if display:
            display.close()


class _Progress:
    """A live rich progress bar: accepted per level, rate, ETA and failures."""

    def __init__(self, planner: Planner, state: SqliteReleaseStore):
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

        self.state, self.planner = state, planner
        self.progress = Progress(TextColumn("[bold]generate"), BarColumn(), MofNCompleteColumn(),
                                 TextColumn("{task.fields[levels]}"), TextColumn("{task.fields[rate]}"),
                                 TextColumn("[red]{task.fields[failures]}"), TimeElapsedColumn(), TimeRemainingColumn(),
                                 console=stdout_console())
        self.started = time.time()
        self.base = sum(state.accepted_per_level().values())
        self.task = self.progress.add_task("generate", total=planner.spec.samples, levels="", rate="", failures="")
        self.progress.start()
        self.update()

    def update(self) -> None:
        accepted = self.state.accepted_per_level()
        done = sum(accepted.values())
        levels = " ".join(f"L{lvl} {accepted.get(lvl, 0)}/{n}" for lvl, n in self.planner.targets.items())
        rate = (done - self.base) / max(time.time() - self.started, 1e-9)
        fails = self.state.failure_count()
        self.progress.update(self.task, completed=done, levels=levels, rate=f"{rate:.2f}/s",
                             failures=f"{fails} failed" if fails else "")

    def close(self) -> None:
        self.progress.stop()
