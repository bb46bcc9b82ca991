"""Running candidates in sandboxed children, and committing their folders atomically."""

from __future__ import annotations

import os
import shutil
import socket
from collections.abc import Callable
from contextlib import suppress
from pathlib import Path
from typing import Any

from cadforge.crashpoint import crash_point
from cadforge.fsio import fsync_tree, make_dirs, replace_folder
from cadforge.release.fork_ahead import start_ahead
from cadforge.release.layout import STAGING_DIR, sample_id, sample_relpath
from cadforge.release.records import AttemptOutcome, Candidate
from cadforge.release.sample import produce_sample
from cadforge.release.sandbox import Limits, prepare_fork_image
from cadforge.release.spec import ReleaseSpec

Producer = Callable[[Candidate, str, str], AttemptOutcome]
"""Runs one candidate into a staging folder (:func:`~cadforge.release.sample.produce_sample`)."""

_SANDBOX_REASONS = {"timeout": "timeout", "crash": "crash", "oom": "oom", "error": "exec_error"}


def _mapped_mb() -> int:
    """Address space already mapped by this process (a forked child inherits it)."""
    with open("/proc/self/statm") as fh:
        pages = int(fh.read().split()[0])
    return pages * os.sysconf("SC_PAGE_SIZE") // (1024 * 1024)


def preload_pipeline(warm: bool = True) -> None:
    """Import the kernel and every pipeline module, register the families, and warm them up.

    Call it once in every process that forks candidates (pool workers, Celery workers), before
    the first fork. Each child then inherits what a first run initializes lazily: modules
    imported inside functions, OCCT's STEP and mesher set-up, PIL's PNG plugin, regex caches.
    Measured per candidate: importing the export modules in each child cost ~80 ms, and a cold
    child spent ~25 ms more in the point cloud and ~10 ms more in the views than a warm one.
    The warm-up runs one small candidate in-process into a temporary folder (~0.5 s, once);
    it never raises and leaves no file behind. Then :func:`~cadforge.release.sandbox.prepare_fork_image`
    makes the warm image cheaper to fork (huge pages, a frozen collector).
    """
    import cadquery  # noqa: F401

    from cadforge.cad import feature_tree, signature, training_ir, validity  # noqa: F401
    from cadforge.geometry import brep_records, pointcloud, step, tessellation, views  # noqa: F401
    from cadforge.templates import all_templates
    from cadforge.text import descriptions  # noqa: F401

    all_templates()
    global _WARM
    if warm and not _WARM:
        _WARM = True
        import tempfile

        spec = ReleaseSpec.model_validate({"samples": 1, "seed": 0})
        candidate = Candidate(slot=1, attempt=0, level=3, template="circular_flange", seed=0)
        with tempfile.TemporaryDirectory(prefix="cadforge-warm-") as tmp, suppress(Exception):
            produce_sample(candidate, spec.canonical_json(), str(Path(tmp) / "sample"))
        prepare_fork_image()


_WARM = False


def limits_for(spec: ReleaseSpec) -> Limits:
    """Sandbox limits of a release's candidates.

    ``spec.memory_mb`` is the headroom a candidate may allocate on top of what the pre-imported
    worker already maps (RLIMIT_AS counts inherited mappings too).
    """
    return Limits(address_space_mb=_mapped_mb() + spec.memory_mb, cpu_seconds=int(spec.timeout_s * 2) + 5,
                  file_size_mb=512, open_files=256, wall_seconds=spec.timeout_s)


def staging_path(root: Path, slot: int, attempt: int) -> Path:
    return root / STAGING_DIR / f"{sample_id(slot)}.a{attempt}"


def execute_candidate(candidate: Candidate, spec_json: str, root: str,
                      producer: Producer = produce_sample) -> AttemptOutcome:
    """Run one candidate in a forked, resource-limited child; never raises for a candidate's failure.

    Returns the producer's outcome with ``wall_s``, ``worker`` and ``staging`` set; a failed
    attempt's staging folder is removed.
    """
    return start_candidate(candidate, spec_json, root, producer).result()


class RunningCandidate:
    """A candidate whose child is running (:func:`start_candidate`); :meth:`result` waits for its outcome."""

    def __init__(self, child: Any, staging: Path):
        self.child, self.staging = child, staging

    def result(self) -> AttemptOutcome:
        outcome = self.child.wait()
        if outcome.status == "ok" and isinstance(outcome.value, AttemptOutcome):
            result = outcome.value
        else:
            reason = _SANDBOX_REASONS.get(outcome.status, "crash")
            detail = f"{outcome.error_type}: {outcome.message}" if outcome.error_type else outcome.message
            result = AttemptOutcome.failed(reason, detail)
        if not result.accepted:
            shutil.rmtree(self.staging, ignore_errors=True)
        return result.ran(outcome.wall_s, f"{socket.gethostname()}:{os.getpid()}", str(self.staging))

    def abandon(self) -> None:
        """Kill the child and remove its staging folder (the caller will not wait for it)."""
        self.child.kill()
        shutil.rmtree(self.staging, ignore_errors=True)


def start_candidate(candidate: Candidate, spec_json: str, root: str,
                    producer: Producer = produce_sample) -> RunningCandidate:
    """Start the candidate's child and return at once, so the caller can work while it runs.

    The child is the spare forked at the previous call (:func:`~cadforge.release.fork_ahead.start_ahead`:
    the fork's cost is paid while the previous candidate computed), and the next spare is forked now.
    ``producer`` therefore runs in a snapshot of this process taken one candidate earlier: it must depend
    on its arguments and the preloaded modules only (a producer that does not pickle by reference runs
    in a direct fork)."""
    spec = ReleaseSpec.model_validate_json(spec_json)
    staging = staging_path(Path(root), candidate.slot, candidate.attempt)
    shutil.rmtree(staging, ignore_errors=True)
    staging.parent.mkdir(parents=True, exist_ok=True)
    return RunningCandidate(start_ahead(producer, candidate, spec_json, str(staging), limits=limits_for(spec)),
                            staging)


def commit_sample(root: Path, staging: Path, slot: int) -> Path:
    """Move a finished staging folder into place: fsync its files and folders, rename, fsync the parents.

    A sample folder therefore appears complete or not at all. A folder already at the slot's path
    (left by an earlier run that died before recording it and was not adopted) is replaced
    without a moment in which the path is empty (:func:`~cadforge.fsio.replace_folder`).
    """
    final = root / sample_relpath(slot)
    make_dirs(final.parent)
    crash_point("commit.staged")
    fsync_tree(staging)
    crash_point("commit.fsynced")
    replace_folder(staging, final)
    crash_point("commit.synced")
    return final
