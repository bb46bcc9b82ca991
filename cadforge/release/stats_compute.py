"""Dataset statistics of a packaged release, side by side with the real dataset's figures.

This module computes them; :mod:`cadforge.release.stats_reading` reads the release,
:mod:`cadforge.release.stats_report` prints and plots them and :mod:`cadforge.release.stats` is
the command. :func:`compute_stats` streams the samples listed in ``dataset_manifest.json`` (one
``metadata.json`` and one ``feature_tree.json`` per sample) and keeps only counters: integer
measures go into :class:`collections.Counter` histograms (exact mean, median, min and max, and
memory bounded by the number of distinct values, not of samples); the one real-valued measure,
the bounding-box aspect ratio, is kept as a packed ``array('d')`` (8 bytes a sample) for its
exact median.

The result has these keys (and ``schema_version``):

``totals``
    samples, per-level counts and shares (%), per-level means of features / depth / faces, per
    split counts, and the samples that could not be read (``unreadable``).
``complexity``
    ``{measure: {mean, median, min, max}}`` for :data:`COMPLEXITY_MEASURES`.
``diversity``
    ``templates``: normalized entropy ``H / ln K`` and Gini coefficient of the per-template
    sample counts, with ``K`` the number of templates of the release's catalog (the manifest's
    ``template_catalog``, plus any template a sample names that the catalog lacks); catalog
    templates without samples count as zeros in both. ``feature_labels``: the same two over
    feature-label *occurrences*, a label counted once for every node of every sample's
    ``feature_tree.json`` that carries it (construction nodes included, as in the label
    vocabulary and the packager's label coverage). Here ``K`` is the number of distinct labels
    that occur in the release (labels in use), which is how a release that only reads its own
    samples (the real one: 60 labels) can state it; the same figures against the whole label
    vocabulary (zeros included) are given as ``normalized_entropy_vocabulary`` and
    ``gini_vocabulary``. Also top-10 template coverage %, largest family %, and how many
    templates, OP tokens and feature labels are in use.
``operation_prevalence``
    ``{OP token: % of samples whose operations include it}`` for every token of the vocabulary
    (and any unknown token met), sorted by share (descending) then token.
``histograms``
    ``{"depth": {value: samples}, "faces": {value: samples}}`` (what the figures are drawn from).
``reference``
    the real dataset's published figures (:data:`REFERENCE`), for side-by-side comparison.

Degenerate cases: with ``K <= 1`` the normalized entropy is ``0.0`` (nothing to spread over);
the Gini coefficient of an all-zero or empty count vector is ``0.0``; a mean/median of no values
is ``None`` (the report must stay valid JSON, so no NaN).
"""

from __future__ import annotations

import math
from array import array
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cadforge.release.layout import SPLITS
from cadforge.release.stats_reading import INT_MEASURES, READ_THREADS, SampleFigures, read_manifest, read_samples
from cadforge.release.storage import ReleasePath, release_path
from cadforge.templates import LEVELS

COMPLEXITY_MEASURES = (*INT_MEASURES, "bbox_aspect_ratio")
"""Measures of the complexity table (``bbox_aspect_ratio`` is ``metadata.json``'s ``bbox.aspect_ratio``)."""

LEVEL_MEANS = ("features", "depth", "faces")
MAX_UNREADABLE_EXAMPLES = 10

# The real dataset's published figures (FllumaOne-100K paper; /work/shared/reference facts file).
REFERENCE: dict[str, Any] = {
    "name": "FllumaOne-100K",
    "totals": {
        "samples": 100_000,
        "per_level": {"L1": 3_056, "L2": 16_966, "L3": 55_219, "L4": 24_759},
        "level_targets_pct": {"L1": 3.0, "L2": 17.0, "L3": 55.0, "L4": 25.0},
        "per_level_share_pct": {"L1": 3.056, "L2": 16.966, "L3": 55.219, "L4": 24.759},
        "per_level_means": {
            "L1": {"features": 1.0, "depth": 1.0, "faces": 5.6},
            "L2": {"features": 4.0, "depth": 4.0, "faces": 23.0},
            "L3": {"features": 5.6, "depth": 4.4, "faces": 27.4},
            "L4": {"features": 6.6, "depth": 4.8, "faces": 38.7},
        },
        "per_split": {"train": 80_000, "validation": 10_000, "test": 10_000},
    },
    "complexity": {  # the paper gives means and ranges (no medians)
        "features": {"mean": 5.458, "median": None, "min": None, "max": None},
        "depth": {"mean": 4.348, "median": None, "min": None, "max": None},
        "dependency_edges": {"mean": 4.678, "median": None, "min": None, "max": None},
        "parameters": {"mean": 6.983, "median": None, "min": None, "max": None},
        "program_lines": {"mean": 17.4, "median": None, "min": 7, "max": 26},
        "tree_nodes": {"mean": 8.2, "median": None, "min": 2, "max": 16},
        "ir_tokens": {"mean": 179.9, "median": None, "min": 28, "max": 307},
        "faces": {"mean": 28.8, "median": None, "min": 1, "max": 191},
        "edges": {"mean": 72.1, "median": None, "min": 2, "max": 415},
        "vertices": {"mean": 46.6, "median": None, "min": 1, "max": 227},
        "bbox_aspect_ratio": {"mean": 6.0, "median": None, "min": 1.0, "max": 28.4},
    },
    "diversity": {
        "templates": {"normalized_entropy": 0.915, "gini": 0.446, "catalog_size": 53},
        "feature_labels": {"normalized_entropy": 0.747, "gini": 0.734},
        "top10_template_coverage_pct": 47.4,
        "largest_family_pct": 8.0,
        "templates_in_use": 53,
        "op_tokens_in_use": 44,
        "feature_labels_in_use": 60,
    },
    "operation_prevalence": {"OP_HOLE_PATTERN": 88.1},
    "operation_tokens": {"vocabulary": 44, "instance_share_pct": {"OP_HOLE_PATTERN": 17.8}, "top10_instance_coverage_pct": 82.2,
                         "real_vocabulary_instance_share_pct": 100.0},
    "parametric_coverage": {"mean": 0.29},  # the facts file: about 29% of a real program's numbers reach a parameter
    "duplicate_signature_retries": 77,
}


# small exact helpers ------------------------------------------------------------------------------
def normalized_entropy(counts: Iterable[float], k: int | None = None) -> float:
    """Shannon entropy of the distribution given by ``counts``, divided by ``ln K``.

    ``K`` defaults to the number of entries of ``counts`` (zeros included); pass ``k`` to
    normalize over another category count. Returns 0.0 when ``K <= 1`` or the counts sum to 0.
    """
    values = [float(c) for c in counts]
    k = len(values) if k is None else int(k)
    total = sum(values)
    if k <= 1 or total <= 0:
        return 0.0
    h = -sum((c / total) * math.log(c / total) for c in values if c > 0)
    return h / math.log(k)


def gini(counts: Iterable[float]) -> float:
    """Gini coefficient of non-negative ``counts`` (0 = all equal, (n-1)/n = one holds everything).

    ``G = sum_i sum_j |x_i - x_j| / (2 n^2 mean)``, computed from the sorted values. Returns 0.0
    for an empty or all-zero vector.
    """
    values = sorted(float(c) for c in counts)
    n, total = len(values), sum(values)
    if n == 0 or total <= 0:
        return 0.0
    weighted = sum((i + 1) * x for i, x in enumerate(values))
    return (2.0 * weighted) / (n * total) - (n + 1.0) / n


def counter_summary(hist: Counter[int]) -> dict[str, float | None]:
    """Mean, median (average of the two middle values for an even count), min and max of a histogram."""
    n = sum(hist.values())
    if n == 0:
        return {"mean": None, "median": None, "min": None, "max": None}
    keys = sorted(hist)
    mean = sum(k * hist[k] for k in keys) / n

    def kth(rank: int) -> int:  # 0-based rank in sorted order
        seen = 0
        for key in keys:
            seen += hist[key]
            if rank < seen:
                return key
        return keys[-1]

    median = kth(n // 2) if n % 2 else (kth(n // 2 - 1) + kth(n // 2)) / 2
    return {"mean": mean, "median": median, "min": keys[0], "max": keys[-1]}


def values_summary(values: Sequence[float]) -> dict[str, float | None]:
    """Mean, median, min and max of a sequence of numbers."""
    n = len(values)
    if n == 0:
        return {"mean": None, "median": None, "min": None, "max": None}
    ordered = sorted(values)
    median = ordered[n // 2] if n % 2 else (ordered[n // 2 - 1] + ordered[n // 2]) / 2
    return {"mean": math.fsum(ordered) / n, "median": median, "min": ordered[0], "max": ordered[-1]}


def pct(part: float, whole: float) -> float:
    """``part`` as a percentage of ``whole`` (0.0 of nothing)."""
    return 100.0 * part / whole if whole else 0.0


# the statistics ---------------------------------------------------------------------------------
def _int_counters() -> dict[str, Counter[int]]:
    return {m: Counter() for m in INT_MEASURES}


@dataclass
class _Tally:
    """The counters of one pass over the samples (memory bounded by distinct values, not samples)."""

    n: int = 0
    per_level: Counter[int] = field(default_factory=Counter)
    per_split: Counter[str] = field(default_factory=Counter)
    level_sums: dict[int, Counter[str]] = field(default_factory=dict)
    hists: dict[str, Counter[int]] = field(default_factory=_int_counters)
    aspects: array[float] = field(default_factory=lambda: array("d"))
    per_template: Counter[Any] = field(default_factory=Counter)  # keyed by template name (None if unnamed)
    op_samples: Counter[str] = field(default_factory=Counter)
    op_instances: Counter[str] = field(default_factory=Counter)
    coverages: array[float] = field(default_factory=lambda: array("d"))
    label_occurrences: Counter[str] = field(default_factory=Counter)
    unreadable: list[dict[str, Any]] = field(default_factory=list)
    unreadable_count: int = 0
    missing_trees: int = 0

    def add(self, sample: SampleFigures) -> None:
        entry = sample.entry
        if sample.level is None or sample.counts is None:
            self.unreadable_count += 1
            if len(self.unreadable) < MAX_UNREADABLE_EXAMPLES:
                self.unreadable.append({"sample_id": entry.get("sample_id"), "error": sample.error})
            return
        self.n += 1
        level, counts = sample.level, sample.counts
        self.per_level[level] += 1
        if entry.get("split"):
            self.per_split[entry["split"]] += 1
        sums = self.level_sums.setdefault(level, Counter())
        for m in LEVEL_MEANS:
            sums[m] += counts[m]
        for m in INT_MEASURES:
            self.hists[m][counts[m]] += 1
        self.aspects.append(sample.aspect)
        self.per_template[sample.template] += 1
        self.op_samples.update(sample.ops)
        for token, count in sample.op_counts:
            self.op_instances[token] += count
        if sample.coverage is not None:
            self.coverages.append(sample.coverage)
        if sample.labels is None:
            self.missing_trees += 1
        else:
            self.label_occurrences.update(sample.labels)


def _split_order(split: str) -> tuple[int, str]:
    return (SPLITS.index(split) if split in SPLITS else len(SPLITS), split)


def _totals(t: _Tally) -> dict[str, Any]:
    n = t.n
    levels = sorted(set(LEVELS) | set(t.per_level))
    return {
        "samples": n,
        "per_level": {f"L{lvl}": t.per_level.get(lvl, 0) for lvl in levels},
        "per_level_share_pct": {f"L{lvl}": pct(t.per_level.get(lvl, 0), n) for lvl in levels},
        "per_level_means": {f"L{lvl}": {m: (t.level_sums[lvl][m] / t.per_level[lvl] if t.per_level.get(lvl) else None)
                                        for m in LEVEL_MEANS} for lvl in levels},
        "per_split": {s: t.per_split[s] for s in sorted(t.per_split, key=_split_order)},
        "unreadable": {"count": t.unreadable_count, "examples": t.unreadable},
        "missing_feature_trees": t.missing_trees,
    }


def _complexity(t: _Tally) -> dict[str, dict[str, float | None]]:
    complexity = {m: counter_summary(t.hists[m]) for m in INT_MEASURES}
    complexity["bbox_aspect_ratio"] = values_summary(t.aspects)
    return complexity


def _label_diversity(t: _Tally, vocabulary: list[str]) -> dict[str, Any]:
    used_labels = sorted(t.label_occurrences)
    label_counts = [t.label_occurrences[lab] for lab in used_labels]
    vocab_all = vocabulary + [lab for lab in used_labels if lab not in set(vocabulary)]
    return {
        "normalized_entropy": normalized_entropy(label_counts),
        "gini": gini(label_counts),
        "k": len(used_labels),
        "occurrences": sum(label_counts),
        "vocabulary_size": len(vocabulary),
        "normalized_entropy_vocabulary": normalized_entropy(label_counts, k=len(vocab_all)),
        "gini_vocabulary": gini([t.label_occurrences.get(lab, 0) for lab in vocab_all]),
    }


def _diversity(t: _Tally, catalog_names: list[str], vocabulary: list[str], op_tokens: list[str],
               op_vocabulary: int) -> dict[str, Any]:
    n = t.n
    names: list[str] = catalog_names + sorted(tpl for tpl in t.per_template if tpl not in set(catalog_names))
    template_counts = [t.per_template.get(name, 0) for name in names]
    ranked = sorted(template_counts, reverse=True)
    return {
        "templates": {
            "normalized_entropy": normalized_entropy(template_counts),
            "gini": gini(template_counts),
            "catalog_size": len(names),
            "counts": dict(zip(names, template_counts, strict=True)),
        },
        "feature_labels": _label_diversity(t, vocabulary),
        "top10_template_coverage_pct": pct(sum(ranked[:10]), n),
        "largest_family_pct": pct(ranked[0] if ranked else 0, n),
        "largest_family": max(names, key=lambda name: t.per_template.get(name, 0)) if n else None,
        "templates_in_use": sum(1 for c in template_counts if c),
        "op_tokens_in_use": sum(1 for tok in op_tokens if t.op_samples.get(tok)),
        "op_token_vocabulary": op_vocabulary,
        "feature_labels_in_use": len(t.label_occurrences),
        "feature_label_vocabulary": len(vocabulary),
    }


def _operation_tokens(t: _Tally) -> dict[str, Any]:
    """Op-token instances: the share of each, the top ten's coverage, and the share in the real vocabulary."""
    from cadforge.cad.ir_grammar import OPS

    total = sum(t.op_instances.values())
    ranked = sorted(t.op_instances.items(), key=lambda kv: (-kv[1], kv[0]))
    real = sum(c for tok, c in t.op_instances.items() if tok in OPS)
    return {
        "instances": total,
        "instance_share_pct": {tok: pct(c, total) for tok, c in ranked},
        "top10_instance_coverage_pct": pct(sum(c for _, c in ranked[:10]), total),
        "real_vocabulary_instance_share_pct": pct(real, total),
        "real_vocabulary_tokens_in_use": sorted(tok for tok in t.op_instances if tok in OPS),
        "own_tokens_in_use": sorted(tok for tok in t.op_instances if tok not in OPS),
        "real_vocabulary": len(OPS),
    }


def _catalog_names(header: dict[str, Any]) -> list[str]:
    """The template names of the release's catalog (the library's own where the manifest has none)."""
    catalog = header.get("template_catalog")
    if not isinstance(catalog, list) or not catalog:
        from cadforge.templates import all_templates

        catalog = [{"name": t.name, "category": t.category, "level": t.level} for t in all_templates()]
    return [c["name"] for c in catalog]


def compute_stats(root: Path | str | ReleasePath, threads: int = READ_THREADS) -> dict[str, Any]:
    """Statistics of the release at ``root`` (see the module docstring for every key)."""
    from cadforge.cad.vocabulary import OPERATIONS, feature_labels

    root = release_path(root)
    header, entries = read_manifest(root)
    catalog_names = _catalog_names(header)
    tally = _Tally()
    for sample in read_samples(root, entries, threads):
        tally.add(sample)
    n = tally.n
    op_tokens = list(OPERATIONS) + sorted(tok for tok in tally.op_samples if tok not in OPERATIONS)
    prevalence = sorted(((tok, pct(tally.op_samples.get(tok, 0), n)) for tok in op_tokens),
                        key=lambda kv: (-kv[1], kv[0]))
    return {
        "schema_version": "1.0",
        "totals": _totals(tally),
        "complexity": _complexity(tally),
        "diversity": _diversity(tally, catalog_names, feature_labels(), op_tokens, len(OPERATIONS)),
        "operation_prevalence": dict(prevalence),
        "operation_tokens": _operation_tokens(tally),
        "parametric_coverage": values_summary(tally.coverages),
        "histograms": {"depth": {str(k): v for k, v in sorted(tally.hists["depth"].items())},
                       "faces": {str(k): v for k, v in sorted(tally.hists["faces"].items())}},
        "reference": REFERENCE,
    }
