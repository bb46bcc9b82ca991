"""Where a worker's attempt stages its sample and where the sample is committed.

``CADFORGE_STORAGE`` is a folder mounted on every worker, or an fsspec URL (``s3://bucket/prefix``,
:mod:`cadforge.release.storage`):

* a folder: the candidate's child stages under the release folder's ``.staging`` (the same filesystem, so
  the commit is today's atomic rename) and the scheduler's reconciler clears leftovers there;
* a URL: the child stages on this worker's local disk, in a folder of this process under
  ``CADFORGE_WORK_DIR`` (default ``<tmp>/cadforge-work``): ``<work dir>/<pid>/<release root>/.staging``.
  The commit uploads every file under its final key, ``metadata.json`` last
  (:meth:`~cadforge.release.storage.ObjectStorage.commit`), and the sample becomes part of the release
  when its row commits; an uploaded prefix without a row is adopted if its hashes verify, else removed
  (:func:`services.common.reconcile.adopt_or_remove`, by the next delivery or the scheduler's reconciler).
  A process's first use of the work folder removes what dead processes left there (a worker killed with
  -9 leaves its staging behind; nobody else sees this disk) and its own stale folder.

Nothing here needs a shared mount, so workers of a bucket release run anywhere that reaches the bucket.
"""

from __future__ import annotations

import logging
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from cadforge.fsio import process_alive
from cadforge.release.execution import staging_path
from cadforge.release.layout import sample_relpath
from cadforge.release.storage import LocalStorage, ReleaseStorage, is_url, storage_for

log = logging.getLogger("cadforge.worker")

_process_dirs: dict[tuple[str, int], Path] = {}
"""The work folder of (base folder, pid): made, and its stale siblings removed, at that process's first use
(a pool child forked after its parent used one makes its own)."""


@dataclass(frozen=True)
class CommitTarget:
    """One release as a worker sees it: its storage, and the local folder under which its children stage."""

    storage: ReleaseStorage
    staging_root: Path

    def staging(self, slot: int, attempt: int) -> Path:
        """The staging folder of one attempt (what the candidate's child writes)."""
        return staging_path(self.staging_root, slot, attempt)

    def committed(self, slot: int) -> bool:
        """Whether the slot's sample folder (or prefix) is in the storage already."""
        return self.storage.exists(sample_relpath(slot))


def preload_storage(storage: str) -> None:
    """Import the bucket's client libraries (s3fs, aiobotocore, universal-pathlib: ~0.65 s of CPU) in the worker's
    main process, before the pool forks, instead of in every pool child; no connection or thread is made."""
    if is_url(storage):
        import s3fs  # noqa: F401
        import upath  # noqa: F401


def default_work_dir() -> Path:
    return Path(tempfile.gettempdir()) / "cadforge-work"


def commit_target(storage: str, release_root: str, work_dir: str = "") -> CommitTarget:
    """The commit target of the release at ``release_root`` under ``storage`` (``CADFORGE_STORAGE``).

    ``work_dir``: the local base folder of staging for a bucket (``CADFORGE_WORK_DIR``; empty: the default).
    """
    target = storage_for(storage, release_root)
    if isinstance(target, LocalStorage):
        return CommitTarget(target, target.root)
    return CommitTarget(target, process_work_dir(Path(work_dir) if work_dir else default_work_dir()) / release_root)


def process_work_dir(base: Path) -> Path:
    """``base/<pid>``, this process's own work folder; made on first use, after removing the folders of
    processes that are gone and a stale one of this pid (a restarted container's worker keeps its pid)."""
    key = (str(base), os.getpid())
    found = _process_dirs.get(key)
    if found is not None:
        return found
    base.mkdir(parents=True, exist_ok=True)
    mine = base / str(os.getpid())
    removed = 0
    for entry in sorted(base.iterdir()):
        if entry.name.isdigit() and (entry == mine or not process_alive(int(entry.name))):
            shutil.rmtree(entry, ignore_errors=True)
            removed += 1
    if removed:
        log.info("work folder %s: removed %d stale folder(s) of gone processes", base, removed)
    mine.mkdir()
    _process_dirs[key] = mine
    return mine

