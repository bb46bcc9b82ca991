"""The one release engine of both routes: planning an attempt, recording its outcome, adopting folders.

``cadforge generate`` (:mod:`cadforge.release.embedded`, SQLite) and the service (its scheduler, worker
task and reconciler, PostgreSQL) call these functions with their :class:`~cadforge.release.store.ReleaseStore`:

* :func:`plan_attempt`: a slot's next viable attempt: the planner's candidate, its construction
  signature computed and claimed before any kernel work (a signature held by another slot is a
  ``duplicate_signature`` failure, and so is the next attempt's turn), or None once the slot exhausted
  the spec's ``max_attempts``;
* :func:`record_outcome`: commit an accepted sample's staging folder and record it, or record the failure;
* :func:`adopt_or_remove`: a committed sample folder without a row is adopted if its hashes verify and
  it is the slot's (live) attempt's, else removed; :func:`unrecorded_folders` finds them.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, Literal

from cadforge.release.layout import SAMPLE_PREFIX, sample_relpath
from cadforge.release.planner import Planner
from cadforge.release.records import AttemptOutcome, Candidate, Planned, SampleSummary
from cadforge.release.storage import SAMPLE_FOLDER_RE as SAMPLE_FOLDER_RE
from cadforge.release.storage import LocalStorage, ReleaseStorage, storage_for
from cadforge.release.storage import remove_path as remove_path
from cadforge.release.storage import verified_metadata as _verified_metadata
from cadforge.release.store import ReleaseStore

STAGING_FOLDER_RE = re.compile(rf"^{re.escape(SAMPLE_PREFIX)}_(\d{{7,}})\.a\d+$")
"""The name of an attempt's staging folder (its slot in the group)."""

Adoption = Literal["adopted", "recorded", "removed"]


def signature_of(candidate: Candidate) -> str:
    """The construction signature of a candidate, before any kernel work."""
    from cadforge.templates import get_template

    return get_template(candidate.template).generate(candidate.seed).signature()


def plan_attempt(store: ReleaseStore, planner: Planner, slot: int, attempt: int,
                 signature: Callable[[Candidate], str] = signature_of) -> Planned | None:
    """The slot's next viable attempt from ``attempt`` on (its signature claimed), or None: exhausted."""
    max_attempts = planner.spec.max_attempts
    while attempt < max_attempts:
        cand = planner.candidate(slot, attempt)
        try:
            sig = signature(cand)
        except Exception as exc:  # a template that cannot even record its construction
            store.record_unplanned(cand, None, "exec_error", f"{type(exc).__name__}: {exc}")
            attempt += 1
            continue
        holder = store.claim_signature(slot, sig)
        if holder != slot:
            store.record_unplanned(cand, sig, "duplicate_signature",
                                   store.duplicate_message.format(short=sig[:12], holder=holder))
            attempt += 1
            continue
        return Planned(cand, sig)
    store.exhaust(slot, attempt)
    return None


def _storage(root: Path | str | ReleaseStorage) -> ReleaseStorage:
    return root if isinstance(root, ReleaseStorage) else storage_for(root)


def record_outcome(store: ReleaseStore, root: Path | str | ReleaseStorage, planned: Planned, outcome: AttemptOutcome,
                   max_attempts: int) -> str:
    """Commit and record an accepted sample, or record the failure; returns what happened.

    ``root``: the release folder, or its :class:`~cadforge.release.storage.ReleaseStorage` (a bucket); the
    staging folder is always local. ``"accepted"``; ``"duplicate"`` (recorded already); ``"quota_full"`` and
    ``"failed:<reason>"`` (recorded as failed; a committed folder that was not recorded is removed again).
    Only the holder of the slot (the embedded scheduler, or the worker holding the slot's lock) calls it.
    """
    cand, sig = planned.candidate, planned.signature
    if outcome.summary is None or outcome.staging is None:
        store.record_failure(cand, sig, outcome.reason or "crash", outcome.message, outcome.wall_s, outcome.worker,
                             max_attempts)
        return f"failed:{outcome.reason or 'crash'}"
    storage, relpath = _storage(root), sample_relpath(cand.slot)
    storage.commit(Path(outcome.staging), relpath)
    recorded = store.record_sample(cand, outcome.summary, outcome.wall_s, outcome.worker)
    if recorded == "duplicate_signature":  # recorded as that failure by the store
        storage.remove(relpath)
        return "failed:duplicate_signature"
    if recorded == "quota_full":
        storage.remove(relpath)
        store.record_failure(cand, sig, "quota_full", "the level's quota was met already", outcome.wall_s,
                             outcome.worker, 0)
    return recorded


# adoption -----------------------------------------------------------------------------------------
def verified_metadata(folder: Path) -> dict[str, Any] | None:
    """The metadata of a committed sample folder whose every listed file hash verifies, else None."""
    return _verified_metadata(folder)


def unrecorded_folders(root: Path, recorded: set[str]) -> Iterator[tuple[int | None, Path]]:
    """(slot, path) of every entry under ``root``'s shards without a sample row, in path order; the slot is
    None for an entry that cannot be a sample folder (a stray file, a foreign name, a stray shard file)."""
    for slot, rel in LocalStorage(root).unrecorded(recorded):
        yield slot, root / rel


def adopt_or_remove(store: ReleaseStore, folder: Path | str, slot: int, live: Planned | None, worker: str,
                    storage: ReleaseStorage | None = None) -> Adoption:
    """Adopt the committed, unrecorded ``folder`` of ``slot`` if it verifies, else remove it.

    ``folder``: the local sample folder, or with ``storage`` its relpath there (a bucket's prefix).

    With ``live`` (the service: the slot's live attempt, whose signature is claimed) the folder must be
    that attempt's; without (``cadforge generate`` resuming: nothing is in flight) the folder's own
    attempt is recorded once its signature is claimed for the slot. ``"recorded"``: the slot turned
    out to hold a sample; nothing was touched.
    """
    if storage is None:
        folder = Path(folder)
        storage, rel = LocalStorage(folder.parent.parent), f"{folder.parent.name}/{folder.name}"
    else:
        rel = str(folder)
    meta = storage.verified_metadata(rel)
    fits = meta is not None and meta.get("index") == slot and meta.get("relpath") == sample_relpath(slot)
    if meta is not None and fits:
        summary = SampleSummary.from_metadata(meta)
        if live is None:
            cand = Candidate(slot, int(meta["attempt"]), summary.level, summary.template, int(meta["seed"]))
            fits = store.claim_signature(slot, summary.signature) == slot
        else:
            cand = live.candidate
            fits = (meta.get("attempt") == cand.attempt and meta.get("template") == cand.template
                    and live.signature in (None, summary.signature))
        if fits:
            recorded = store.record_sample(cand, summary, None, worker)
            if recorded == "accepted":
                return "adopted"
            if recorded == "duplicate":
                return "recorded"  # the slot holds a sample (this folder): never remove it
    storage.remove(rel)
    return "removed"
