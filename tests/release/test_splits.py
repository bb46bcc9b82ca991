"""Split names, stratified split assignment, controlled rounding and the empty-split refusals."""

from __future__ import annotations

from collections import Counter

import pytest

from cadforge.release import layout
from cadforge.release.planner import Planner
from cadforge.release.spec import ReleaseSpec
from cadforge.release.splits import (
    EmptySplitError,
    apportion,
    assign_splits,
    check_split_sizes,
    empty_split_problems,
    empty_splits,
    split_counts,
)
from tests import cli_zygote


def _rows(spec: ReleaseSpec) -> list[dict]:
    """Planner rows (slot, relpath, level, template) standing in for accepted samples."""
    planner = Planner(spec)
    return [{"slot": s, "relpath": layout.sample_relpath(s), "level": planner.level(s),
             "template": planner.candidate(s, 0).template} for s in planner.slots]


def test_split_names_and_file_paths():
    assert layout.SPLITS == ("train", "validation", "test")
    assert [layout.split_list_path(s) for s in layout.SPLITS] == ["splits/train.txt", "splits/val.txt", "splits/test.txt"]
    assert layout.split_table_path("validation") == "parquet/val.parquet"
    with pytest.raises(ValueError, match="unknown split 'val'"):
        layout.split_table_path("val")


@pytest.mark.parametrize("sizes,totals", [([1, 7, 22, 10], [32, 4, 4]), ([3, 3, 3], [7, 1, 1]), ([5], [4, 1, 0]),
                                          ([0, 4], [2, 2, 0]), ([13, 29, 31, 27], [80, 10, 10])])
def test_apportion_is_a_controlled_rounding(sizes, totals):
    table = apportion(sizes, totals, seed=7)
    n = sum(sizes)
    assert [sum(row) for row in table] == sizes
    assert [sum(col) for col in zip(*table)] == totals
    for r, row in enumerate(table):
        for c, cell in enumerate(row):
            exact = sizes[r] * totals[c] / n
            assert int(exact) <= cell <= -(-sizes[r] * totals[c] // n)
    assert apportion(sizes, totals, seed=7) == table


def test_apportion_refuses_unequal_sums():
    with pytest.raises(ValueError, match="differ"):
        apportion([3, 4], [5, 1], seed=0)


@pytest.mark.parametrize("samples,seed", [(40, 0), (40, 11), (200, 3)])
def test_splits_are_stratified_by_level_with_exact_sizes(samples, seed):
    spec = ReleaseSpec(samples=samples, seed=seed)
    rows = _rows(spec)
    out = assign_splits(spec, rows)
    assert [len(out[s]) for s in layout.SPLITS] == split_counts(samples, spec.splits)
    assert sorted(p for paths in out.values() for p in paths) == sorted(r["relpath"] for r in rows)
    level_of = {r["relpath"]: r["level"] for r in rows}
    per_level = Counter(level_of.values())
    for split, share in zip(layout.SPLITS, spec.splits):
        got = Counter(level_of[p] for p in out[split])
        for level, n in per_level.items():  # floor or ceiling of the level's proportional share
            assert int(n * share / 100) <= got[level] <= int(n * share / 100) + 1, (split, level, got)
    assert out == assign_splits(spec, list(reversed(rows)))  # a function of the rows, not of their order
    assert out != assign_splits(ReleaseSpec(samples=samples, seed=seed + 1), rows)


def test_each_template_is_spread_in_proportion():
    spec = ReleaseSpec(samples=200, seed=5, quotas=(0, 0, 100, 0), templates=["knob", "gear_blank"])
    rows = _rows(spec)
    out = assign_splits(spec, rows)
    template_of = {r["relpath"]: r["template"] for r in rows}
    sizes = Counter(template_of.values())
    for split, share in zip(layout.SPLITS, spec.splits):
        got = Counter(template_of[p] for p in out[split])
        for template, n in sizes.items():
            assert abs(got[template] - n * share / 100) < 2, (split, template, got[template], n)


def test_template_disjoint_splits_keep_families_apart_and_fill_every_split():
    spec = ReleaseSpec(samples=120, seed=2, template_disjoint_splits=True)
    rows = _rows(spec)
    out = assign_splits(spec, rows)
    template_of = {r["relpath"]: r["template"] for r in rows}
    homes = [{template_of[p] for p in out[s]} for s in layout.SPLITS]
    assert not (homes[0] & homes[1]) and not (homes[0] & homes[2]) and not (homes[1] & homes[2])
    assert all(out[s] for s in layout.SPLITS) and empty_splits(spec, out) == []


def test_template_disjoint_with_too_few_families_leaves_a_split_empty():
    spec = ReleaseSpec(samples=20, seed=1, quotas=(0, 0, 100, 0), templates=["knob", "gear_blank"],
                       template_disjoint_splits=True)
    out = assign_splits(spec, _rows(spec))
    assert len(empty_splits(spec, out)) == 1  # two families, three non-zero splits
    with pytest.raises(EmptySplitError, match="at least 3 families"):
        check_split_sizes(spec)


def test_empty_split_problems_name_the_split_and_the_count():
    assert empty_split_problems(5, (80.0, 10.0, 10.0)) == [
        "the test split (10% of 5 samples) would hold no sample (raise the sample count or change the split percentages)"]
    assert empty_split_problems(5, (80.0, 20.0, 0.0)) == []
    assert empty_split_problems(8, (80.0, 10.0, 10.0)) == []
    with pytest.raises(EmptySplitError, match="validation split"):
        check_split_sizes(ReleaseSpec(samples=3, splits=(90.0, 5.0, 5.0)))


@pytest.mark.parametrize("args,message", [
    (["--samples", "5"], "the test split (10% of 5 samples) would hold no sample"),
    (["--samples", "20", "--quotas", "0,0,100,0", "--template", "knob", "--template", "gear_blank",
      "--template-disjoint"], "need at least 3 families"),
])
def test_generate_refuses_an_empty_split_up_front(tmp_path, args, message):
    out = tmp_path / "refused"
    res = cli_zygote.run(["generate", "--out", str(out), "--no-progress", *args], timeout=120)
    assert res.returncode == 2, res.stderr
    assert message in res.stderr
    assert not out.exists()
