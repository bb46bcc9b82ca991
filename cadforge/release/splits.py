"""The train/validation/test assignment of a release's samples (``splits/<stem>.txt``), a pure function of the spec.

Without ``template_disjoint_splits`` the splits are stratified: every level (and, within a level, every
template family) is spread over the splits in proportion, while the global split sizes stay the exact
largest-remainder counts of ``spec.splits``. With it, whole families go to one split, chosen level by level.
"""

from __future__ import annotations

import random
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from cadforge.errors import ReleaseError
from cadforge.release.layout import SPLITS
from cadforge.release.package_rows import PackagedSample
from cadforge.release.planner import derive_seed
from cadforge.release.spec import ReleaseSpec


class EmptySplitError(ReleaseError, ValueError):
    """A split with a non-zero share would hold no sample (``load_dataset(..., split=...)`` would then fail)."""


@dataclass(frozen=True)
class _Row:
    slot: int
    relpath: str
    template: str
    level: int


def split_counts(n: int, percentages: Iterable[float]) -> list[int]:
    """Samples per split by largest-remainder rounding (ties go to the earlier split)."""
    exact = [n * p / 100.0 for p in percentages]
    counts = [int(x) for x in exact]
    order = sorted(range(len(exact)), key=lambda i: (-(exact[i] - counts[i]), i))
    for i in order[: n - sum(counts)]:
        counts[i] += 1
    return counts


def empty_split_problems(samples: int, percentages: Sequence[float]) -> list[str]:
    """One message per split whose non-zero share gives 0 of ``samples`` samples (``[]`` when every split fits)."""
    counts = split_counts(samples, percentages)
    return [f"the {name} split ({share:g}% of {samples} samples) would hold no sample (raise the sample count or "
            "change the split percentages)"
            for name, share, count in zip(SPLITS, percentages, counts, strict=True) if share > 0 and count == 0]


def check_split_sizes(spec: ReleaseSpec) -> None:
    """Refuse a spec whose non-zero split percentage gives 0 samples, or (template-disjoint) has fewer
    selectable families than non-zero splits. Raises :class:`EmptySplitError` naming the split(s)."""
    problems = empty_split_problems(spec.samples, spec.splits)
    if not problems and spec.template_disjoint_splits:
        from cadforge.templates import all_templates

        chosen = set(spec.templates) if spec.templates is not None else None
        families = [t for t in all_templates() if (chosen is None or t.name in chosen) and spec.quotas[t.level - 1] > 0]
        wanted = [name for name, share in zip(SPLITS, spec.splits, strict=True) if share > 0]
        if len(families) < len(wanted):
            problems.append(f"template-disjoint splits need at least {len(wanted)} families for the non-zero splits "
                            f"({', '.join(wanted)}), but only {len(families)} can be drawn (select more families "
                            "or turn template-disjoint splits off)")
    if problems:
        raise EmptySplitError("; ".join(problems))


def assign_splits(spec: ReleaseSpec, samples: Sequence[Mapping[str, Any] | PackagedSample]) -> dict[str, list[str]]:
    """``{split: sorted relpaths}`` for the sample rows (``slot``, ``relpath``, ``template``; ``level``: one stratum if absent).

    Without ``template_disjoint_splits``: the global split sizes are the largest-remainder counts of
    ``spec.splits``; they are apportioned over the levels (each level's count in a split is the floor or
    ceiling of its proportional share, the rounding chosen so the column sums stay exact, largest remainders
    first, ties by a seed derived from ``spec.seed``), then each level's counts over its template families
    the same way, and each family's samples (shuffled with a seed derived from ``spec.seed``) are cut into
    those counts.

    With ``template_disjoint_splits`` whole template families go to one split. The per-level split targets
    are apportioned as above; the families, level by level (families of a level sorted by name, then shuffled
    with a seed derived from ``spec.seed``), each go to the split whose remaining quota in the family's level
    is largest (then the largest global remaining quota, then the earlier split). A split with a 0% share
    never receives a family. If a non-zero split is left without a family while another split holds two or
    more, the smallest family of the split with the most families moves to it. :func:`empty_splits` tells
    whether a non-zero split is still empty (too few families); the packager refuses such a release.
    """
    rows = sorted((_key(s) for s in samples), key=lambda r: r.slot)
    targets = split_counts(len(rows), spec.splits)
    by_level: dict[int, list[_Row]] = {}
    for r in rows:
        by_level.setdefault(r.level, []).append(r)
    levels = sorted(by_level)
    level_targets = dict(zip(levels, apportion([len(by_level[lv]) for lv in levels], targets,
                                               derive_seed(spec.seed, "split-levels")), strict=True))
    if spec.template_disjoint_splits:
        out = _disjoint(spec, by_level, level_targets, targets)
    else:
        out = {name: [] for name in SPLITS}
        for level in levels:
            _stratified_level(spec, level, by_level[level], level_targets[level], out)
    return {name: sorted(paths) for name, paths in out.items()}


def empty_splits(spec: ReleaseSpec, splits: Mapping[str, Sequence[str]]) -> list[str]:
    """The splits with a non-zero share in ``spec.splits`` that hold no sample."""
    return [name for name, share in zip(SPLITS, spec.splits, strict=True) if share > 0 and not splits.get(name)]


def apportion(sizes: Sequence[int], totals: Sequence[int], seed: int) -> list[list[int]]:
    """An integer table with row sums ``sizes`` and column sums ``totals`` (``sum(sizes) == sum(totals)``)
    whose every cell is the floor or ceiling of ``sizes[r] * totals[c] / sum(sizes)`` (controlled rounding).

    Which cells round up is the 0/1 transportation problem over the fractional parts (always feasible: the
    fractional parts themselves are a solution of its totally unimodular relaxation), solved with
    :func:`scipy.optimize.milp` maximising the rounded-up remainders (largest remainders first) plus a
    seeded tie-break below their resolution.
    """
    n = sum(sizes)
    if n != sum(totals):
        raise ValueError(f"row sums {sum(sizes)} and column sums {sum(totals)} differ")
    if n == 0:
        return [[0] * len(totals) for _ in sizes]
    table = [[s * t // n for t in totals] for s in sizes]
    cells = [(r, c, sizes[r] * totals[c] % n) for r in range(len(sizes)) for c in range(len(totals))
             if sizes[r] * totals[c] % n]
    if not cells:
        return table
    import numpy as np
    from scipy.optimize import Bounds, LinearConstraint, milp

    row_need = [sizes[r] - sum(table[r]) for r in range(len(sizes))]
    col_need = [totals[c] - sum(table[r][c] for r in range(len(sizes))) for c in range(len(totals))]
    jitter = random.Random(seed)
    weight = np.array([rem / n + jitter.random() * 1e-3 / (n * len(cells)) for _r, _c, rem in cells])
    a = np.zeros((len(sizes) + len(totals), len(cells)))
    for k, (r, c, _rem) in enumerate(cells):
        a[r, k] = a[len(sizes) + c, k] = 1.0
    need = np.array(row_need + col_need, dtype=float)
    res = milp(-weight, constraints=LinearConstraint(a, need, need), integrality=np.ones(len(cells)),
               bounds=Bounds(0, 1))
    if res.x is None:  # pragma: no cover - the problem is always feasible
        raise RuntimeError(f"controlled rounding failed: {res.message}")
    for (r, c, _rem), up in zip(cells, res.x, strict=True):
        table[r][c] += int(round(up))
    return table


def _key(sample: Mapping[str, Any] | PackagedSample) -> _Row:
    if isinstance(sample, PackagedSample):
        return _Row(sample.slot, sample.relpath, sample.template, sample.level)
    return _Row(sample["slot"], sample["relpath"], sample["template"], int(sample.get("level", 0)))


def _stratified_level(spec: ReleaseSpec, level: int, rows: list[_Row], counts: list[int],
                      out: dict[str, list[str]]) -> None:
    families: dict[str, list[str]] = {}
    for r in rows:
        families.setdefault(r.template, []).append(r.relpath)
    names = sorted(families)
    table = apportion([len(families[f]) for f in names], counts, derive_seed(spec.seed, "split-templates", level))
    for family, row in zip(names, table, strict=True):
        paths = list(families[family])
        random.Random(derive_seed(spec.seed, "splits", family)).shuffle(paths)
        start = 0
        for name, count in zip(SPLITS, row, strict=True):
            out[name].extend(paths[start:start + count])
            start += count


def _disjoint(spec: ReleaseSpec, by_level: Mapping[int, list[_Row]], level_targets: Mapping[int, list[int]],
              targets: list[int]) -> dict[str, list[str]]:
    allowed = [i for i, share in enumerate(spec.splits) if share > 0]
    homes: dict[str, int] = {}
    families: dict[str, list[str]] = {}
    assigned = [0] * len(SPLITS)
    for level in sorted(by_level):
        in_level: dict[str, list[str]] = {}
        for r in by_level[level]:
            in_level.setdefault(r.template, []).append(r.relpath)
        order = sorted(in_level)
        random.Random(derive_seed(spec.seed, "split-families", level)).shuffle(order)
        level_assigned = [0] * len(SPLITS)
        for family in order:
            goal = level_targets[level]
            i = max(allowed, key=lambda k: (goal[k] - level_assigned[k], targets[k] - assigned[k], -k))
            homes[family], families[family] = i, in_level[family]
            level_assigned[i] += len(in_level[family])
            assigned[i] += len(in_level[family])
    _fill_empty_splits(homes, families, allowed)
    out: dict[str, list[str]] = {name: [] for name in SPLITS}
    for family, i in homes.items():
        out[SPLITS[i]].extend(families[family])
    return out


def _fill_empty_splits(homes: dict[str, int], families: Mapping[str, list[str]], allowed: list[int]) -> None:
    """Give each empty non-zero split the smallest family of the split with the most families (>= 2)."""
    for empty in allowed:
        members = {i: sorted((f for f, h in homes.items() if h == i), key=lambda f: (len(families[f]), f))
                   for i in allowed}
        if members[empty]:
            continue
        donor = max(allowed, key=lambda i: (len(members[i]), -i))
        if len(members[donor]) < 2:
            return
        homes[members[donor][0]] = empty
