"""The embedded release store (SQLite) on its own: spec check, signature claims, failures and samples."""

from __future__ import annotations

import pytest

from cadforge.errors import SpecMismatch
from cadforge.release.records import Candidate, SampleSummary
from cadforge.release.sqlite_store import SqliteReleaseStore


@pytest.fixture
def store(tmp_path):
    s = SqliteReleaseStore(tmp_path / ".cadforge" / "state.sqlite")
    s.initialise('{"samples": 3, "seed": 1}', [1, 2, 2])
    yield s
    s.close()


def _summary(slot: int, level: int = 2, signature: str = "s1") -> SampleSummary:
    return SampleSummary(sample_id=f"cf_{slot:07d}", relpath=f"shard_0000/cf_{slot:07d}", level=level,
                         template="t", category="c", hashes={"signature": signature, "step": "x"}, timings={"exec": 0.5})


def test_initialise_checks_the_stored_spec(store, tmp_path):
    store.initialise('{"seed": 1, "samples": 3}', [1, 2, 2])  # the same spec (key order does not matter)
    with pytest.raises(SpecMismatch):
        store.initialise('{"samples": 4, "seed": 1}', [1, 2, 2, 3])
    assert store.pending_slots() == [(1, 0), (2, 0), (3, 0)]


def test_a_signature_is_held_by_one_slot(store):
    assert store.claim_signature(1, "abc") == 1
    assert store.claim_signature(1, "abc") == 1  # the holder claiming again
    assert store.claim_signature(2, "abc") == 1


def test_failure_releases_the_claim_and_moves_the_slot_on(store):
    c = Candidate(slot=2, attempt=0, level=2, template="t", seed=7)
    store.claim_signature(2, "sig")
    assert store.record_failure(c, "sig", "step_error", "m" * 3000, 1.5, "w", max_attempts=2)
    assert store.claim_signature(3, "sig") == 3  # released by the failure
    assert store.pending_slots() == [(1, 0), (2, 1), (3, 0)]
    store.record_failure(Candidate(2, 1, 2, "t", 8), "dup", "duplicate_signature", "held", None, "w", max_attempts=2)
    assert store.exhausted_slots() == [2]
    assert store.pending_slots() == [(1, 0), (3, 0)]
    rows = store.attempts()
    assert [(a["slot"], a["attempt"], a["outcome"]) for a in rows] == [(2, 0, "step_error"), (2, 1, "duplicate_signature")]
    assert len(rows[0]["message"]) == 2000 and store.failure_count() == 2


def test_a_duplicate_signature_failure_keeps_the_holders_claim(store):
    store.claim_signature(1, "sig")
    store.record_failure(Candidate(1, 0, 1, "t", 7), "sig", "duplicate_signature", "held", None, "w", 8)
    assert store.claim_signature(2, "sig") == 1


def test_record_sample_once(store):
    c = Candidate(slot=2, attempt=1, level=2, template="t", seed=9)
    assert store.record_sample(c, _summary(2), 2.0, "w") == "accepted"
    assert store.record_sample(c, _summary(2), 2.0, "w") == "duplicate"
    assert store.pending_slots() == [(1, 0), (3, 0)]
    assert store.accepted_per_level() == {2: 1}
    assert store.recorded_relpaths() == {"shard_0000/cf_0000002"}
    [row] = store.samples()
    assert row["hashes"] == {"signature": "s1", "step": "x"} and row["timings"] == {"exec": 0.5}
    assert (row["slot"], row["attempt"], row["seed"], row["signature"]) == (2, 1, 9, "s1")
    assert store.attempts()[0]["outcome"] == "accepted"


def test_exhaust(store):
    store.exhaust(3, 8)
    assert store.exhausted_slots() == [3] and store.pending_slots() == [(1, 0), (2, 0)]
