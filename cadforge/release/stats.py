"""Dataset statistics of a packaged release, side by side with the real dataset's figures.

:func:`compute_stats` streams the samples listed in ``dataset_manifest.json`` (one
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

import json
import math
import sys
from array import array
from collections import Counter
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from cadforge.errors import ManifestError

MANIFEST_FILE = "dataset_manifest.json"
QUALITY_FILE = "quality_report.json"
STATS_KEY = "statistics"
LEVELS = (1, 2, 3, 4)
SPLITS = ("train", "val", "test")

INT_MEASURES = ("program_lines", "tree_nodes", "features", "depth", "dependency_edges", "parameters",
                "ir_tokens", "faces", "edges", "vertices")
"""Integer measures of ``metadata.json``'s ``counts``."""

COMPLEXITY_MEASURES = (*INT_MEASURES, "bbox_aspect_ratio")
"""Measures of the complexity table (``bbox_aspect_ratio`` is ``metadata.json``'s ``bbox.aspect_ratio``)."""

LEVEL_MEANS = ("features", "depth", "faces")

PLOT_FILES = ("operation_prevalence.png", "depth_histogram.png", "face_count_histogram.png", "template_share.png")

READ_THREADS = 4
READ_CHUNK = 256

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
        "per_split": {"train": 80_000, "val": 10_000, "test": 10_000},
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


def counter_summary(hist: Counter) -> dict[str, float | None]:
    """Mean, median (average of the two middle values for an even count), min and max of a histogram."""
    n = sum(hist.values())
    if n == 0:
        return {"mean": None, "median": None, "min": None, "max": None}
    keys = sorted(hist)
    mean = sum(k * hist[k] for k in keys) / n

    def kth(rank: int):  # 0-based rank in sorted order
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


def _pct(part: float, whole: float) -> float:
    return 100.0 * part / whole if whole else 0.0


# reading the release ----------------------------------------------------------------------------


def read_manifest(root: Path) -> tuple[dict, Iterator[dict]]:
    """The manifest without its sample list, and an iterator over the sample entries.

    The packager writes the sample list one compact JSON object per line after a
    ``"samples": [`` line, so it is streamed line by line; a manifest in any other JSON layout is
    loaded whole instead.
    """
    path = Path(root) / MANIFEST_FILE
    if not path.is_file():
        raise ManifestError(f"{root} holds no {MANIFEST_FILE}")
    head: list[str] = []
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if line.strip() == '"samples": [':
                break
            head.append(line)
        else:
            head = []
    if head:
        text = "".join(head).rstrip()
        try:
            header = json.loads(text.rstrip(",") + "\n}")
        except ValueError:
            header = None
        if isinstance(header, dict):
            return header, _stream_samples(path)
    try:
        whole = json.loads(path.read_text(encoding="utf-8"))
    except ValueError as exc:
        raise ManifestError(f"{path} is not valid JSON: {exc}") from None
    if not isinstance(whole, dict):
        raise ManifestError(f"{path} is not a JSON object")
    samples = whole.pop("samples", []) or []
    return whole, iter(samples)


def _stream_samples(path: Path) -> Iterator[dict]:
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if line.strip() == '"samples": [':
                break
        for line in fh:
            item = line.strip().rstrip(",")
            if not item or item in ("]", "}", "]}"):
                continue
            if item.startswith("{"):
                yield json.loads(item)


def _chunks(items: Iterator[dict], size: int) -> Iterator[list[dict]]:
    chunk: list[dict] = []
    for item in items:
        chunk.append(item)
        if len(chunk) >= size:
            yield chunk
            chunk = []
    if chunk:
        yield chunk


def _read_sample(root: Path, entry: dict) -> dict[str, Any]:
    """Only the numbers and names the statistics need, from one sample folder."""
    folder = root / entry["relpath"]
    out: dict[str, Any] = {"entry": entry, "meta": None, "labels": None, "error": None}
    try:
        meta = json.loads((folder / "metadata.json").read_text(encoding="utf-8"))
        counts = meta["counts"]
        out["meta"] = {
            "level": int(meta.get("level", entry.get("level"))),
            "template": meta.get("template") or meta.get("template_family") or entry.get("template"),
            "counts": {k: int(counts[k]) for k in INT_MEASURES},
            "aspect": float(meta["bbox"]["aspect_ratio"]),
            "ops": sorted(set(meta.get("operations") or [])),
        }
    except (OSError, ValueError, KeyError, TypeError) as exc:
        out["error"] = f"metadata.json: {type(exc).__name__}: {exc}"
        return out
    try:
        tree = json.loads((folder / "feature_tree.json").read_text(encoding="utf-8"))
        out["labels"] = [node["label"] for node in tree["features"]]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        out["error"] = f"feature_tree.json: {type(exc).__name__}: {exc}"
    return out


def _read_all(root: Path, entries: Iterator[dict], threads: int) -> Iterator[dict]:
    """Read sample folders with a small thread pool, in manifest order, a chunk at a time."""
    if threads <= 1:
        for entry in entries:
            yield _read_sample(root, entry)
        return
    with ThreadPoolExecutor(max_workers=threads) as pool:
        for chunk in _chunks(entries, READ_CHUNK):
            yield from pool.map(lambda e: _read_sample(root, e), chunk)


# the statistics ---------------------------------------------------------------------------------
def compute_stats(root: Path, threads: int = READ_THREADS) -> dict:
    """Statistics of the release at ``root`` (see the module docstring for every key)."""
    from cadforge.cad.vocabulary import OPERATIONS, feature_labels

    root = Path(root)
    header, entries = read_manifest(root)
    catalog = header.get("template_catalog")
    if not isinstance(catalog, list) or not catalog:
        from cadforge.templates import all_templates

        catalog = [{"name": t.name, "category": t.category, "level": t.level} for t in all_templates()]
    catalog_names = [c["name"] for c in catalog]

    n = 0
    per_level: Counter = Counter()
    per_split: Counter = Counter()
    level_sums: dict[int, Counter] = {}
    hists: dict[str, Counter] = {m: Counter() for m in INT_MEASURES}
    aspects = array("d")
    per_template: Counter = Counter()
    op_samples: Counter = Counter()
    label_occurrences: Counter = Counter()
    unreadable: list[dict] = []
    unreadable_count = 0
    missing_trees = 0

    for item in _read_all(root, entries, threads):
        entry, meta = item["entry"], item["meta"]
        if meta is None:
            unreadable_count += 1
            if len(unreadable) < 10:
                unreadable.append({"sample_id": entry.get("sample_id"), "error": item["error"]})
            continue
        n += 1
        level = meta["level"]
        per_level[level] += 1
        if entry.get("split"):
            per_split[entry["split"]] += 1
        sums = level_sums.setdefault(level, Counter())
        for m in LEVEL_MEANS:
            sums[m] += meta["counts"][m]
        for m in INT_MEASURES:
            hists[m][meta["counts"][m]] += 1
        aspects.append(meta["aspect"])
        per_template[meta["template"]] += 1
        op_samples.update(meta["ops"])
        if item["labels"] is None:
            missing_trees += 1
        else:
            label_occurrences.update(item["labels"])

    levels = sorted(set(LEVELS) | set(per_level))
    totals = {
        "samples": n,
        "per_level": {f"L{lvl}": per_level.get(lvl, 0) for lvl in levels},
        "per_level_share_pct": {f"L{lvl}": _pct(per_level.get(lvl, 0), n) for lvl in levels},
        "per_level_means": {f"L{lvl}": {m: (level_sums[lvl][m] / per_level[lvl] if per_level.get(lvl) else None)
                                        for m in LEVEL_MEANS} for lvl in levels},
        "per_split": {s: per_split[s] for s in sorted(per_split, key=lambda s: (SPLITS.index(s) if s in SPLITS
                                                                               else len(SPLITS), s))},
        "unreadable": {"count": unreadable_count, "examples": unreadable},
        "missing_feature_trees": missing_trees,
    }
    complexity = {m: counter_summary(hists[m]) for m in INT_MEASURES}
    complexity["bbox_aspect_ratio"] = values_summary(aspects)
    del aspects

    names = catalog_names + sorted(t for t in per_template if t not in set(catalog_names))
    template_counts = [per_template.get(t, 0) for t in names]
    vocabulary = feature_labels()
    used_labels = sorted(label_occurrences)
    label_counts = [label_occurrences[lab] for lab in used_labels]
    vocab_all = vocabulary + [lab for lab in used_labels if lab not in set(vocabulary)]
    ranked = sorted(template_counts, reverse=True)
    op_tokens = list(OPERATIONS) + sorted(t for t in op_samples if t not in OPERATIONS)
    diversity = {
        "templates": {
            "normalized_entropy": normalized_entropy(template_counts),
            "gini": gini(template_counts),
            "catalog_size": len(names),
            "counts": dict(zip(names, template_counts)),
        },
        "feature_labels": {
            "normalized_entropy": normalized_entropy(label_counts),
            "gini": gini(label_counts),
            "k": len(used_labels),
            "occurrences": sum(label_counts),
            "vocabulary_size": len(vocabulary),
            "normalized_entropy_vocabulary": normalized_entropy(label_counts, k=len(vocab_all)),
            "gini_vocabulary": gini([label_occurrences.get(lab, 0) for lab in vocab_all]),
        },
        "top10_template_coverage_pct": _pct(sum(ranked[:10]), n),
        "largest_family_pct": _pct(ranked[0] if ranked else 0, n),
        "largest_family": max(names, key=lambda t: per_template.get(t, 0)) if n else None,
        "templates_in_use": sum(1 for c in template_counts if c),
        "op_tokens_in_use": sum(1 for t in op_tokens if op_samples.get(t)),
        "op_token_vocabulary": len(OPERATIONS),
        "feature_labels_in_use": len(used_labels),
        "feature_label_vocabulary": len(vocabulary),
    }
    prevalence = sorted(((t, _pct(op_samples.get(t, 0), n)) for t in op_tokens), key=lambda kv: (-kv[1], kv[0]))
    return {
        "schema_version": "1.0",
        "totals": totals,
        "complexity": complexity,
        "diversity": diversity,
        "operation_prevalence": dict(prevalence),
        "histograms": {"depth": {str(k): v for k, v in sorted(hists["depth"].items())},
                       "faces": {str(k): v for k, v in sorted(hists["faces"].items())}},
        "reference": REFERENCE,
    }


# printing ---------------------------------------------------------------------------------------
def _fmt(value: Any, digits: int = 2) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        return f"{value:,}"
    if isinstance(value, float):
        return f"{value:,.{digits}f}"
    return str(value)


def print_stats(stats: dict, console=None) -> None:
    """Rich tables: ours next to the real dataset's figures (``-`` where the paper gives none)."""
    from rich.console import Console
    from rich.table import Table

    console = console or Console()
    ref = stats.get("reference") or REFERENCE
    tot, rtot = stats["totals"], ref["totals"]

    table = Table(title="Totals (ours vs FllumaOne-100K)")
    for col in ("", "samples", "share %", "features", "depth", "faces", "ref samples", "ref share %",
                "ref features", "ref depth", "ref faces"):
        table.add_column(col, justify="left" if not col else "right")
    table.add_row("all", _fmt(tot["samples"]), "100.0", _fmt(stats["complexity"]["features"]["mean"]),
                  _fmt(stats["complexity"]["depth"]["mean"]), _fmt(stats["complexity"]["faces"]["mean"]),
                  _fmt(rtot["samples"]), "100.0", _fmt(ref["complexity"]["features"]["mean"], 3),
                  _fmt(ref["complexity"]["depth"]["mean"], 3), _fmt(ref["complexity"]["faces"]["mean"], 1))
    for lvl, count in tot["per_level"].items():
        means = tot["per_level_means"][lvl]
        rmeans = rtot["per_level_means"].get(lvl, {})
        table.add_row(lvl, _fmt(count), _fmt(tot["per_level_share_pct"][lvl], 1), _fmt(means["features"]),
                      _fmt(means["depth"]), _fmt(means["faces"]), _fmt(rtot["per_level"].get(lvl)),
                      _fmt(rtot["per_level_share_pct"].get(lvl), 1), _fmt(rmeans.get("features"), 1),
                      _fmt(rmeans.get("depth"), 1), _fmt(rmeans.get("faces"), 1))
    console.print(table)
    if tot.get("per_split"):
        console.print("splits: " + ", ".join(f"{k} {v:,}" for k, v in tot["per_split"].items())
                      + "   (ref: " + ", ".join(f"{k} {v:,}" for k, v in rtot["per_split"].items()) + ")")
    if tot["unreadable"]["count"] or tot.get("missing_feature_trees"):
        console.print(f"[red]{tot['unreadable']['count']} unreadable sample(s), "
                      f"{tot.get('missing_feature_trees', 0)} without a readable feature_tree.json[/red]")

    table = Table(title="Complexity (ours: mean / median / min / max; ref: mean and range)")
    for col in ("measure", "mean", "median", "min", "max", "ref mean", "ref range"):
        table.add_column(col, justify="left" if col == "measure" else "right")
    for m in COMPLEXITY_MEASURES:
        s, r = stats["complexity"][m], ref["complexity"].get(m, {})
        rng = f"{_fmt(r.get('min'), 1)}-{_fmt(r.get('max'), 1)}" if r.get("min") is not None else "-"
        table.add_row(m, _fmt(s["mean"]), _fmt(s["median"], 1), _fmt(s["min"], 2), _fmt(s["max"], 2),
                      _fmt(r.get("mean"), 3), rng)
    console.print(table)

    d, rd = stats["diversity"], ref["diversity"]
    table = Table(title="Diversity")
    for col in ("measure", "ours", "ref"):
        table.add_column(col, justify="left" if col == "measure" else "right")
    rows = [
        ("template normalized entropy", d["templates"]["normalized_entropy"], rd["templates"]["normalized_entropy"]),
        ("template Gini", d["templates"]["gini"], rd["templates"]["gini"]),
        ("feature-label normalized entropy", d["feature_labels"]["normalized_entropy"],
         rd["feature_labels"]["normalized_entropy"]),
        ("feature-label Gini", d["feature_labels"]["gini"], rd["feature_labels"]["gini"]),
        ("top-10 template coverage %", d["top10_template_coverage_pct"], rd["top10_template_coverage_pct"]),
        ("largest family %", d["largest_family_pct"], rd["largest_family_pct"]),
    ]
    for name, ours, theirs in rows:
        table.add_row(name, _fmt(ours, 3), _fmt(theirs, 3))
    table.add_row("templates in use / catalog", f"{d['templates_in_use']} / {d['templates']['catalog_size']}",
                  f"{rd['templates_in_use']} / {rd['templates']['catalog_size']}")
    table.add_row("OP tokens in use / vocabulary", f"{d['op_tokens_in_use']} / {d['op_token_vocabulary']}",
                  f"{rd['op_tokens_in_use']}")
    table.add_row("feature labels in use / vocabulary",
                  f"{d['feature_labels_in_use']} / {d['feature_label_vocabulary']}", f"{rd['feature_labels_in_use']}")
    console.print(table)
    console.print(f"[dim]template entropy/Gini over K={d['templates']['catalog_size']} catalog templates "
                  f"(zeros included); feature-label figures over K={d['feature_labels']['k']} labels in use "
                  f"({d['feature_labels']['occurrences']:,} occurrences); against the whole vocabulary "
                  f"({d['feature_labels']['vocabulary_size']}): entropy "
                  f"{d['feature_labels']['normalized_entropy_vocabulary']:.3f}, "
                  f"Gini {d['feature_labels']['gini_vocabulary']:.3f}[/dim]")

    table = Table(title="Operation prevalence (% of samples)")
    for col in ("OP token", "ours %", "ref %"):
        table.add_column(col, justify="left" if col == "OP token" else "right")
    rprev = ref.get("operation_prevalence", {})
    for token, share in stats["operation_prevalence"].items():
        table.add_row(token, _fmt(share, 1), _fmt(rprev.get(token), 1))
    console.print(table)


# writing ------------------------------------------------------------------------------------------
def write_stats(root: Path, stats: dict) -> dict:
    """Merge ``stats`` into ``<root>/quality_report.json`` under the key ``statistics`` (atomic).

    Uses the packager's :func:`update_quality_report` (lock + :mod:`cadforge.fsio` durable write; other
    keys are kept). Returns the merged report.
    """
    from cadforge.release.packager import update_quality_report

    return update_quality_report(Path(root), STATS_KEY, stats)


# plotting ---------------------------------------------------------------------------------------
def _save(fig, path: Path) -> None:
    """Save a figure as PNG with fixed metadata (no Software tag), durably (:func:`cadforge.fsio.atomic_write`)."""
    from cadforge.fsio import atomic_write

    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=100, metadata={"Software": None})


def plot_stats(root: Path, stats: dict, out_dir: Path) -> list[Path]:
    """The four distribution figures, as PNG files in ``out_dir`` (see :data:`PLOT_FILES`).

    operation prevalence (bar), history depth histogram, face count histogram on logarithmic
    bins, template share (sorted bar). Drawn with the Agg backend and saved without a
    ``Software`` tag, so the same statistics give byte-identical files with the same matplotlib
    and FreeType versions. ``root`` names the release in the titles.
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    import numpy as np

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    name = Path(root).resolve().name
    n = stats["totals"]["samples"]
    paths: list[Path] = []
    style = {"font.size": 8, "svg.hashsalt": "cadforge", "path.simplify": True}
    with plt.rc_context(style):
        # 1. operation prevalence
        prev = [(t, s) for t, s in stats["operation_prevalence"].items()]
        fig, ax = plt.subplots(figsize=(12, 4.5))
        ax.bar(range(len(prev)), [s for _, s in prev], color="#4c72b0")
        ax.set_xticks(range(len(prev)), [t.removeprefix("OP_") for t, _ in prev], rotation=90, fontsize=6)
        ax.set_ylabel("% of samples")
        ax.set_ylim(0, 100)
        ax.set_title(f"Operation prevalence ({name}, {n:,} samples)")
        fig.tight_layout()
        paths.append(out_dir / PLOT_FILES[0])
        _save(fig, paths[-1])
        plt.close(fig)

        # 2. history depth histogram
        depth = {int(k): v for k, v in stats["histograms"]["depth"].items()}
        fig, ax = plt.subplots(figsize=(6, 4))
        if depth:
            xs = list(range(min(depth), max(depth) + 1))
            ax.bar(xs, [_pct(depth.get(x, 0), n) for x in xs], width=0.8, color="#55a868")
            ax.set_xticks(xs)
        ax.set_xlabel("history depth")
        ax.set_ylabel("% of samples")
        ax.set_title(f"History depth ({name}; ref mean {stats['reference']['complexity']['depth']['mean']})")
        fig.tight_layout()
        paths.append(out_dir / PLOT_FILES[1])
        _save(fig, paths[-1])
        plt.close(fig)

        # 3. face count histogram on log bins
        faces = {int(k): v for k, v in stats["histograms"]["faces"].items()}
        fig, ax = plt.subplots(figsize=(6, 4))
        if faces:
            top = max(max(faces), 2)
            edges = np.unique(np.round(np.geomspace(1, top + 1, num=min(30, top) + 1), 6))
            values, weights = list(faces), [_pct(v, n) for v in faces.values()]
            ax.hist(values, bins=edges, weights=weights, color="#c44e52", edgecolor="white")
            ax.set_xscale("log")
        ax.set_xlabel("faces (log bins)")
        ax.set_ylabel("% of samples")
        ax.set_title(f"Face count ({name}; ref mean {stats['reference']['complexity']['faces']['mean']})")
        fig.tight_layout()
        paths.append(out_dir / PLOT_FILES[2])
        _save(fig, paths[-1])
        plt.close(fig)

        # 4. template share (sorted)
        counts = sorted(stats["diversity"]["templates"]["counts"].items(), key=lambda kv: (-kv[1], kv[0]))
        fig, ax = plt.subplots(figsize=(12, 4.5))
        ax.bar(range(len(counts)), [_pct(c, n) for _, c in counts], color="#8172b2")
        ax.set_xticks(range(len(counts)), [t for t, _ in counts], rotation=90, fontsize=6)
        ax.set_ylabel("% of samples")
        d = stats["diversity"]["templates"]
        ax.set_title(f"Template share ({name}; normalized entropy {d['normalized_entropy']:.3f}, Gini {d['gini']:.3f})")
        fig.tight_layout()
        paths.append(out_dir / PLOT_FILES[3])
        _save(fig, paths[-1])
        plt.close(fig)
    return paths


# the command ------------------------------------------------------------------------------------
def stats_command(root: Path, plot: Path | None = None, as_json: bool = False) -> int:
    """``cadforge stats DIR [--plot DIR] [--json]``: compute, record in the quality report, show.

    Prints rich tables (or, with ``as_json``, only the statistics as JSON on stdout), merges them
    into ``quality_report.json`` under ``statistics`` and, with ``plot``, writes the four figures
    there. Returns 0, or 2 (with a message on stderr) when ``root`` holds no dataset manifest.
    """
    from rich.console import Console

    from cadforge.console import stdout_console

    root = Path(root)
    err = Console(stderr=True)
    if not (root / MANIFEST_FILE).is_file():
        print(f"error: {root} holds no {MANIFEST_FILE} (not a packaged cadforge release)", file=sys.stderr)
        return 2
    try:
        stats = compute_stats(root)
    except (ManifestError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        write_stats(root, stats)
        wrote = f"statistics merged into {root / QUALITY_FILE}"
    except OSError as exc:
        wrote = None
        err.print(f"[yellow]warning: could not update {root / QUALITY_FILE}: {exc}[/yellow]")
    paths = plot_stats(root, stats, Path(plot)) if plot is not None else []
    if as_json:
        sys.stdout.write(json.dumps(stats, indent=2, ensure_ascii=False, allow_nan=False) + "\n")
        sys.stdout.flush()
        for p in paths:
            err.print(f"wrote {p}")
    else:
        console = stdout_console(log_width=140)
        print_stats(stats, console)
        if wrote:
            console.print(f"[dim]{wrote}[/dim]")
        for p in paths:
            console.print(f"wrote {p}")
    return 0
