"""The train/val/test assignment of a release's samples (``splits/<split>.txt``), a pure function of the spec."""

from __future__ import annotations

import random
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from cadforge.release.layout import SPLITS
from cadforge.release.package_rows import PackagedSample
from cadforge.release.planner import derive_seed
from cadforge.release.spec import ReleaseSpec


def split_counts(n: int, percentages: Iterable[float]) -> list[int]:
    """Samples per split by largest-remainder rounding (ties go to the earlier split)."""
    exact = [n * p / 100.0 for p in percentages]
    counts = [int(x) for x in exact]
    order = sorted(range(len(exact)), key=lambda i: (-(exact[i] - counts[i]), i))
    for i in order[: n - sum(counts)]:
        counts[i] += 1
    return counts


def assign_splits(spec: ReleaseSpec, samples: Sequence[Mapping[str, Any] | PackagedSample]) -> dict[str, list[str]]:
    """``{split: sorted relpaths}`` for the sample rows (needs ``slot``, ``relpath`` and ``template``).

    Without ``template_disjoint_splits`` the relpaths (slot order) are shuffled with a seed derived
    from ``spec.seed`` and cut into train/val/test at the largest-remainder counts of
    ``spec.splits``: the sizes are exact.

    With ``template_disjoint_splits`` whole template families go to one split. The families
    (sorted by name) are shuffled with a seed derived from ``spec.seed``; in that order each
    family goes to the split whose remaining quota (target count minus samples already given to
    it) is largest, ties to the earlier split. A split with a 0% share never receives a family,
    and a split ends at most one family's sample count above its target, so the ratios are met up
    to the granularity of the families (few families or one dominant family give coarse splits;
    the achieved counts are in the manifest and deviations are warned about in the quality report).
    """
    rows = sorted((_key(s) for s in samples), key=lambda r: r[0])
    targets = split_counts(len(rows), spec.splits)
    if not spec.template_disjoint_splits:
        return _shuffled_cut(spec, [relpath for _slot, relpath, _template in rows], targets)
    out: dict[str, list[str]] = {name: [] for name in SPLITS}
    families: dict[str, list[str]] = {}
    for _slot, relpath, template in rows:
        families.setdefault(template, []).append(relpath)
    order = sorted(families)
    random.Random(derive_seed(spec.seed, "split-families")).shuffle(order)
    assigned = [0, 0, 0]
    for family in order:
        i = max(range(3), key=lambda k: (targets[k] - assigned[k], -k))
        assigned[i] += len(families[family])
        out[SPLITS[i]].extend(families[family])
    return {name: sorted(paths) for name, paths in out.items()}


def _key(sample: Mapping[str, Any] | PackagedSample) -> tuple[int, str, str]:
    if isinstance(sample, PackagedSample):
        return sample.slot, sample.relpath, sample.template
    return sample["slot"], sample["relpath"], sample["template"]


def _shuffled_cut(spec: ReleaseSpec, relpaths: list[str], targets: list[int]) -> dict[str, list[str]]:
    random.Random(derive_seed(spec.seed, "splits")).shuffle(relpaths)
    out: dict[str, list[str]] = {}
    start = 0
    for name, count in zip(SPLITS, targets, strict=False):
        out[name] = sorted(relpaths[start:start + count])
        start += count
    return out
