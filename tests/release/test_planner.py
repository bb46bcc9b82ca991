"""Unit tests of the deterministic planner (cadforge/release/planner.py), through its public functions."""

from __future__ import annotations

from collections import Counter

import pytest

from cadforge.release.planner import Candidate, Planner, derive_seed, level_targets, planner_for
from cadforge.release.spec import ReleaseSpec
from cadforge.templates import LEVELS, all_templates


# level_targets -------------------------------------------------------------------------------------
@pytest.mark.parametrize("samples", [1, 2, 3, 7, 10, 33, 100, 101, 999, 1000])
@pytest.mark.parametrize("quotas", [(3, 17, 55, 25), (25, 25, 25, 25), (0, 0, 100, 0), (33.3, 33.3, 33.4, 0),
                                    (1, 1, 1, 97)])
def test_level_targets_sum_to_samples_and_stay_within_one_of_the_quota(samples, quotas):
    targets = level_targets(samples, quotas)
    assert list(targets) == list(LEVELS)
    assert sum(targets.values()) == samples
    for level, quota in zip(LEVELS, quotas, strict=True):
        exact = samples * quota / 100.0
        assert int(exact) <= targets[level] <= int(exact) + 1
        if quota == 0:
            assert targets[level] == 0


def test_level_targets_of_the_real_dataset():
    assert level_targets(100_000, (3, 17, 55, 25)) == {1: 3_000, 2: 17_000, 3: 55_000, 4: 25_000}


def test_level_targets_largest_remainder_and_ties_to_the_lower_level():
    # 10 samples at 3/17/55/25: exact 0.3, 1.7, 5.5, 2.5 -> floors 0, 1, 5, 2 (8); remainders .7 then .5/.5 (tie: L3)
    assert level_targets(10, (3, 17, 55, 25)) == {1: 0, 2: 2, 3: 6, 4: 2}
    # equal remainders everywhere: the lower levels get the extra samples
    assert level_targets(2, (25, 25, 25, 25)) == {1: 1, 2: 1, 3: 0, 4: 0}
    assert level_targets(3, (25, 25, 25, 25)) == {1: 1, 2: 1, 3: 1, 4: 0}


# derive_seed ---------------------------------------------------------------------------------------
def test_derive_seed_is_stable_31_bit_and_sensitive_to_every_part():
    assert derive_seed(0, "levels") == derive_seed(0, "levels")
    seeds = {derive_seed(0, "levels"), derive_seed(1, "levels"), derive_seed(0, "templates"), derive_seed(0, 1, 2),
             derive_seed(0, 2, 1), derive_seed(0, 12)}
    assert len(seeds) == 6
    assert all(0 <= s < 2**31 for s in seeds)
    assert derive_seed(0, 1, 2) == derive_seed("0:1:2")


# Planner -------------------------------------------------------------------------------------------
def _spec(**fields: object) -> ReleaseSpec:
    return ReleaseSpec(**{"samples": 60, "seed": 5, **fields})


def test_slot_levels_meet_the_targets_exactly():
    planner = Planner(_spec())
    assert list(planner.slots) == list(range(1, 61))
    counts = Counter(planner.level(s) for s in planner.slots)
    assert {lvl: counts.get(lvl, 0) for lvl in LEVELS} == planner.targets == level_targets(60, (3, 17, 55, 25))


def test_plan_is_a_pure_function_of_the_spec():
    a, b = Planner(_spec()), Planner(_spec())
    plan_a = [a.candidate(s, k) for s in a.slots for k in range(3)]
    assert plan_a == [b.candidate(s, k) for s in b.slots for k in range(3)]
    other = Planner(_spec(seed=6))
    assert plan_a != [other.candidate(s, k) for s in other.slots for k in range(3)]


def test_levels_are_shuffled_by_the_seed():
    levels = [Planner(_spec(seed=seed)).slot_levels for seed in range(4)]
    assert all(sorted(lv) == sorted(levels[0]) for lv in levels)
    assert len({tuple(lv) for lv in levels}) > 1


def test_candidates_are_typed_and_seeded_per_slot_and_attempt():
    spec = _spec()
    planner = Planner(spec)
    c = planner.candidate(7, 2)
    assert isinstance(c, Candidate)
    assert (c.slot, c.attempt, c.level) == (7, 2, planner.level(7))
    assert c.seed == derive_seed(spec.seed, 7, 2)
    assert c.template in {t.name for t in all_templates() if t.level == c.level}
    assert len({planner.candidate(s, k).seed for s in planner.slots for k in range(4)}) == 60 * 4


def test_templates_rotate_evenly_within_a_level():
    planner = Planner(_spec(samples=200))
    for level in LEVELS:
        names = planner.templates[level]
        first = Counter(planner.candidate(s, 0).template for s in planner.slots if planner.level(s) == level)
        if not first:
            continue
        assert set(first) <= set(names)
        assert max(first.values()) - min(first.get(n, 0) for n in names) <= 1


def test_a_slot_moves_to_the_next_family_after_two_attempts():
    planner = Planner(_spec())
    for slot in planner.slots:
        names = planner.templates[planner.level(slot)]
        t = [planner.candidate(slot, k).template for k in range(6)]
        assert t[0] == t[1] and t[2] == t[3] and t[4] == t[5]
        if len(names) > 1:
            assert t[2] == names[(names.index(t[0]) + 1) % len(names)]


def test_only_the_chosen_templates_are_planned():
    chosen = sorted(t.name for t in all_templates() if t.level == 3)[:2]
    planner = Planner(_spec(quotas=(0, 0, 100, 0), templates=chosen))
    assert sorted(planner.templates[3]) == chosen
    assert planner.templates[1] == planner.templates[2] == planner.templates[4] == []
    used = {planner.candidate(s, k).template for s in planner.slots for k in range(4)}
    assert used == set(chosen)


def test_planner_for_caches_by_the_spec_json():
    spec = _spec()
    p = planner_for(spec.canonical_json())
    assert p is planner_for(spec.canonical_json())
    assert p.spec == spec
    assert [p.candidate(s, 0) for s in p.slots] == [Planner(spec).candidate(s, 0) for s in p.slots]
