"""The release engine on the SQLite store: planning (duplicate signatures, exhaustion), recording an
outcome (commit + record, or the failure), and adopting or removing unrecorded sample folders."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import pytest

from cadforge.fsio import sha256_file
from cadforge.release.embedded import reconcile
from cadforge.release.engine import adopt_or_remove, plan_attempt, record_outcome, unrecorded_folders
from cadforge.release.layout import sample_id, sample_relpath
from cadforge.release.planner import Planner
from cadforge.release.records import AttemptOutcome, Candidate, Planned, SampleSummary
from cadforge.release.spec import ReleaseSpec
from cadforge.release.sqlite_store import SqliteReleaseStore

SPEC = ReleaseSpec(samples=3, seed=11, max_attempts=3)


@pytest.fixture
def planner():
    return Planner(SPEC)


@pytest.fixture
def store(tmp_path, planner):
    s = SqliteReleaseStore(tmp_path / "release" / ".cadforge" / "state.sqlite")
    s.initialise(SPEC.canonical_json(), planner.slot_levels)
    yield s
    s.close()


def _outcomes(store):
    return [(a["slot"], a["attempt"], a["outcome"]) for a in store.attempts()]


def test_a_held_signature_is_a_duplicate_and_the_slot_moves_on(store, planner):
    store.claim_signature(2, "taken")
    signatures = {0: "taken", 1: "fresh"}
    planned = plan_attempt(store, planner, 1, 0, lambda c: signatures[c.attempt])
    assert planned == Planned(planner.candidate(1, 1), "fresh")
    assert _outcomes(store) == [(1, 0, "duplicate_signature")]
    assert store.attempts()[0]["message"] == "signature taken already accepted"
    assert store.claim_signature(3, "fresh") == 1  # claimed for slot 1


def test_a_slot_is_exhausted_after_max_attempts(store, planner):
    def broken(c: Candidate) -> str:
        raise ValueError(f"no construction for seed {c.seed}")

    assert plan_attempt(store, planner, 2, 0, broken) is None
    assert _outcomes(store) == [(2, 0, "exec_error"), (2, 1, "exec_error"), (2, 2, "exec_error")]
    assert store.attempts()[0]["message"].startswith("ValueError: no construction")
    assert store.exhausted_slots() == [2]
    assert plan_attempt(store, planner, 3, SPEC.max_attempts, broken) is None  # nothing left to try
    assert store.exhausted_slots() == [2, 3]


def _sample_folder(folder: Path, slot: int, planner: Planner, attempt: int = 0, signature: str = "sig") -> SampleSummary:
    """A committed-looking sample folder: one file and a metadata.json listing its hash."""
    c = planner.candidate(min(slot, SPEC.samples), attempt)
    folder.mkdir(parents=True)
    (folder / "program.py").write_text(f"# slot {slot}\n")
    meta = {"sample_id": sample_id(slot), "index": slot, "relpath": sample_relpath(slot), "level": c.level,
            "template": c.template, "category": "plate", "seed": c.seed, "attempt": attempt,
            "hashes": {"signature": signature}, "timings": {"exec": 0.1},
            "files": [{"path": "program.py", "sha256": sha256_file(folder / "program.py")}]}
    (folder / "metadata.json").write_text(json.dumps(meta))
    return SampleSummary.from_metadata(meta)


def test_record_outcome_commits_and_records_an_accepted_sample(store, planner, tmp_path):
    root = tmp_path / "release"
    planned = Planned(planner.candidate(1, 0), "sig")
    summary = _sample_folder(root / ".staging" / "cf_0000001.a0", 1, planner)
    outcome = pickle.loads(pickle.dumps(AttemptOutcome(summary).ran(1.25, "host:1", str(root / ".staging/cf_0000001.a0"))))
    assert record_outcome(store, root, planned, outcome, SPEC.max_attempts) == "accepted"
    assert (root / sample_relpath(1) / "program.py").is_file()
    assert not (root / ".staging" / "cf_0000001.a0").exists()
    assert store.recorded_relpaths() == {sample_relpath(1)}
    assert store.attempts()[0]["wall_s"] == 1.25 and store.attempts()[0]["worker"] == "host:1"


def test_record_outcome_of_a_failure_releases_the_signature(store, planner, tmp_path):
    store.claim_signature(1, "sig")
    failed = AttemptOutcome.failed("oom", "out of memory", wall_s=3.0, worker="w")
    assert record_outcome(store, tmp_path, Planned(planner.candidate(1, 0), "sig"), failed, 3) == "failed:oom"
    assert _outcomes(store) == [(1, 0, "oom")] and store.pending_slots()[0] == (1, 1)
    assert store.claim_signature(2, "sig") == 2


def test_reconcile_adopts_a_verified_folder_and_removes_the_others(store, planner, tmp_path):
    root = tmp_path / "release"
    good = _sample_folder(root / sample_relpath(1), 1, planner, attempt=1, signature="good")
    _sample_folder(root / sample_relpath(2), 2, planner, signature="bad")
    (root / sample_relpath(2) / "program.py").write_text("# tampered\n")
    _sample_folder(root / sample_relpath(3), 3, planner, signature="other")
    store.claim_signature(1, "other")  # slot 3's signature is held by slot 1: a stale folder
    _sample_folder(root / sample_relpath(7), 7, planner, signature="beyond")  # not a slot of this release
    (root / "shard_0000" / "stray.txt").write_text("x")
    (root / ".staging" / "cf_0000002.a0").mkdir(parents=True)
    assert reconcile(root, store, planner) == (1, 4)
    assert sorted(p.name for p in (root / "shard_0000").iterdir()) == ["cf_0000001"]
    assert not (root / ".staging").exists()
    [row] = store.samples()
    assert (row["slot"], row["attempt"], row["hashes"]) == (1, 1, good.hashes)
    assert store.attempts()[0]["worker"] == "adopted"
    assert list(unrecorded_folders(root, store.recorded_relpaths())) == []


def test_a_live_attempt_adopts_only_its_own_folder(store, planner, tmp_path):
    folder = tmp_path / "release" / sample_relpath(2)
    _sample_folder(folder, 2, planner, attempt=0, signature="s2")
    other = Planned(planner.candidate(2, 1), "s2")  # the slot's live attempt is the next one
    assert adopt_or_remove(store, folder, 2, other, "reconciler") == "removed" and not folder.exists()
    _sample_folder(folder, 2, planner, attempt=1, signature="s2")
    assert adopt_or_remove(store, folder, 2, other, "reconciler") == "adopted" and folder.is_dir()
    assert adopt_or_remove(store, folder, 2, other, "reconciler") == "recorded" and folder.is_dir()
