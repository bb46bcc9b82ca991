"""``cadforge generate`` on one machine: SQLite state, a local process pool, then the packager.

The scheduler (this process) plans candidates in slot order, claims their construction
signatures before any kernel work, and keeps a bounded number of candidates in flight on a pool
of worker processes. Each worker runs a candidate in a forked, resource-limited child that
writes a staging folder; this process commits the folder (fsync, rename, fsync the shard folder)
and then records it.
Killed at any moment, a re-run of the same command resumes: staging leftovers are removed and a
committed folder that was not yet recorded is adopted if its hashes verify.
"""

from __future__ import annotations

import json
import multiprocessing
import queue
import shutil
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

from cadforge.console import stdout_console
from cadforge.crashpoint import crash_point
from cadforge.errors import ReleaseFolderError
from cadforge.fsio import recover_asides
from cadforge.release.execution import commit_sample, execute_candidate, preload_pipeline
from cadforge.release.layout import STAGING_DIR, STATE_FILE, sample_relpath
from cadforge.release.planner import Planner
from cadforge.release.sample import produce_sample, sha256_file
from cadforge.release.spec import ReleaseSpec
from cadforge.release.state import ReleaseState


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
    packaged: dict = field(default_factory=dict)


def check_output_folder(out: Path) -> None:
    """Refuse a folder that holds files but no cadforge state (it holds something else)."""
    if out.exists() and not out.is_dir():
        raise ReleaseFolderError(f"{out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / STATE_FILE).exists():
        raise ReleaseFolderError(f"{out} is not empty and holds no cadforge release; refusing to write into it")


def verified_metadata(folder: Path) -> dict | None:
    """The metadata of a committed sample folder whose every listed file hash verifies, else None."""
    try:
        meta = json.loads((folder / "metadata.json").read_text())
        for entry in meta["files"]:
            if sha256_file(folder / entry["path"]) != entry["sha256"]:
                return None
        return meta
    except (OSError, ValueError, KeyError, TypeError):
        return None


def reconcile(root: Path, state: ReleaseState, planner: Planner) -> tuple[int, int]:
    """Remove staging leftovers; adopt verified committed folders missing from the state, remove others.

    A folder set aside by a replacement that a crash interrupted is first put back or removed
    (:func:`~cadforge.fsio.recover_asides`), so a sample is never lost between two renames.
    """
    shutil.rmtree(root / STAGING_DIR, ignore_errors=True)
    for shard in sorted(root.glob("shard_*")):
        if shard.is_dir():
            recover_asides(shard)
    adopted = removed = 0
    known = {s["relpath"] for s in state.samples()}
    for folder in sorted(root.glob("shard_*/*")):
        relpath = f"{folder.parent.name}/{folder.name}"
        if relpath in known:
            continue
        meta = verified_metadata(folder)
        slot = meta["index"] if meta else None
        if meta and relpath == sample_relpath(slot) and not state.has_sample(slot) and slot in planner.slots:
            summary = {"sample_id": meta["sample_id"], "relpath": relpath, "level": meta["level"],
                       "template": meta["template"], "category": meta["category"], "hashes": meta["hashes"],
                       "timings": meta["timings"]}
            if state.claim_signature(meta["hashes"]["signature"], slot):
                state.record_sample(slot, meta["attempt"], meta["template"], meta["seed"], summary, None, "adopted")
                adopted += 1
                continue
        shutil.rmtree(folder, ignore_errors=True)
        removed += 1
    return adopted, removed


def _worker_init() -> None:
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the scheduler handles Ctrl-C


def generate_release(out: Path, spec: ReleaseSpec, workers: int = 1, progress: bool = True,
                     producer: Callable = produce_sample, package: bool = True) -> RunSummary:
    """Generate (or resume) a release into ``out`` and package it when every quota is met."""
    started = time.time()
    check_output_folder(out)
    out.mkdir(parents=True, exist_ok=True)
    spec_json = spec.canonical_json()
    planner = Planner(spec)
    state = ReleaseState(out / STATE_FILE)
    try:
        state.initialise(spec_json, planner.slot_levels)
        adopted, removed = reconcile(out, state, planner)
        _run(out, spec, spec_json, planner, state, workers, progress, producer)
        accepted = state.accepted_per_level()
        attempts = state.attempts()
        failures: dict[str, int] = {}
        for a in attempts:
            if a["outcome"] != "accepted":
                failures[a["outcome"]] = failures.get(a["outcome"], 0) + 1
        exhausted = state.exhausted_slots()
        complete = not exhausted and sum(accepted.values()) == spec.samples
        summary = RunSummary(str(out), spec.samples, {lvl: accepted.get(lvl, 0) for lvl in planner.targets},
                             planner.targets, len(attempts), failures, exhausted, 0.0, complete, adopted, removed)
        if complete and package:
            from cadforge.release.packager import package_release

            summary.packaged = package_release(out, spec, state.samples(), attempts, planner.targets)
            crash_point("package.done")  # every packaged file and folder is durable; the release is not yet complete
            state.set_status("complete")
        elif not complete:
            state.set_status("incomplete")
        summary.seconds = round(time.time() - started, 3)
        return summary
    finally:
        state.close()


def _run(out, spec, spec_json, planner, state, workers, progress, producer) -> None:
    pending = state.pending_slots()
    if not pending:
        return
    from cadforge.templates import get_template

    ctx = multiprocessing.get_context("fork")
    results: queue.Queue = queue.Queue()
    todo = list(reversed(pending))  # pop() yields the lowest slot first
    in_flight: dict[int, dict] = {}
    depth = max(2, workers * 2)
    display = _Progress(spec, planner, state) if progress else None
    preload_pipeline()  # once, here: the pool's workers (forked, also when replaced) inherit it
    pool = ctx.Pool(processes=workers, initializer=_worker_init, maxtasksperchild=200)
    try:
        while todo or in_flight:
            while todo and len(in_flight) < depth:
                slot, attempt = todo.pop()
                cand = planner.candidate(slot, attempt)
                try:
                    signature = get_template(cand.template).generate(cand.seed).signature()
                except Exception as exc:  # a template that cannot even record its construction
                    if state.record_failure(slot, attempt, cand.template, cand.seed, "exec_error",
                                            f"{type(exc).__name__}: {exc}", None, "scheduler", spec.max_attempts, None):
                        todo.append((slot, attempt + 1))
                    continue
                if not state.claim_signature(signature, slot):
                    if state.record_failure(slot, attempt, cand.template, cand.seed, "duplicate_signature",
                                            f"signature {signature[:12]} already accepted", None, "scheduler",
                                            spec.max_attempts, signature):
                        todo.append((slot, attempt + 1))
                    if display:
                        display.update()
                    continue
                payload = asdict(cand)
                in_flight[slot] = {"candidate": cand, "signature": signature}
                pool.apply_async(execute_candidate, (payload, spec_json, str(out), producer),
                                 callback=lambda r, s=slot: results.put((s, r)),
                                 error_callback=lambda e, s=slot: results.put((s, {"status": "failed", "reason": "crash",
                                                                                   "message": f"worker: {e!r}"})))
            slot, result = results.get()
            info = in_flight.pop(slot)
            cand = info["candidate"]
            if result.get("status") == "ok":
                commit_sample(out, Path(result["staging"]), slot)
                state.record_sample(slot, cand.attempt, cand.template, cand.seed, result, result.get("wall_s"),
                                    result.get("worker"))
                crash_point("commit.recorded")
            else:
                if state.record_failure(slot, cand.attempt, cand.template, cand.seed, result.get("reason", "crash"),
                                        result.get("message", ""), result.get("wall_s"), result.get("worker"),
                                        spec.max_attempts, info["signature"]):
                    todo.append((slot, cand.attempt + 1))
            if display:
                display.update()
    finally:
        pool.terminate()
        pool.join()
        if display:
            display.close()


class _Progress:
    """A live rich progress bar: accepted per level, rate, ETA and failures."""

    def __init__(self, spec: ReleaseSpec, planner: Planner, state: ReleaseState):
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

        self.state, self.planner = state, planner
        self.progress = Progress(TextColumn("[bold]generate"), BarColumn(), MofNCompleteColumn(),
                                 TextColumn("{task.fields[levels]}"), TextColumn("{task.fields[rate]}"),
                                 TextColumn("[red]{task.fields[failures]}"), TimeElapsedColumn(), TimeRemainingColumn(),
                                 console=stdout_console())
        self.started = time.time()
        self.base = sum(state.accepted_per_level().values())
        self.task = self.progress.add_task("generate", total=spec.samples, levels="", rate="", failures="")
        self.progress.start()
        self.update()

    def update(self) -> None:
        accepted = self.state.accepted_per_level()
        done = sum(accepted.values())
        levels = " ".join(f"L{lvl} {accepted.get(lvl, 0)}/{n}" for lvl, n in self.planner.targets.items())
        rate = (done - self.base) / max(time.time() - self.started, 1e-9)
        fails = self.state.db.execute("SELECT COUNT(*) FROM attempts WHERE outcome != 'accepted'").fetchone()[0]
        self.progress.update(self.task, completed=done, levels=levels, rate=f"{rate:.2f}/s",
                             failures=f"{fails} failed" if fails else "")

    def close(self) -> None:
        self.progress.stop()
