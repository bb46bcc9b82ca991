"""Showing a release's statistics: rich tables beside the real dataset's figures, and four figures.

:func:`print_stats` prints the totals, complexity, diversity and operation-prevalence tables (``-``
where the paper gives no figure); :func:`plot_stats` draws the four distribution figures
(:data:`PLOT_FILES`) as PNG files with fixed metadata.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from cadforge.release.stats_compute import COMPLEXITY_MEASURES, REFERENCE, pct
from cadforge.release.storage import ReleasePath

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.typing import RcKeyType
    from rich.console import Console
    from rich.table import Table

PLOT_FILES = ("operation_prevalence.png", "depth_histogram.png", "face_count_histogram.png", "template_share.png")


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


def _table(title: str, columns: tuple[str, ...], left: str) -> Table:
    """A table whose column ``left`` is left-aligned and every other right-aligned."""
    from rich.table import Table

    table = Table(title=title)
    for col in columns:
        table.add_column(col, justify="left" if col == left else "right")
    return table


def _print_totals(stats: dict[str, Any], ref: dict[str, Any], console: Console) -> None:
    tot, rtot = stats["totals"], ref["totals"]
    table = _table("Totals (ours vs FllumaOne-100K)", ("", "samples", "share %", "features", "depth", "faces",
                                                        "ref samples", "ref share %", "ref features", "ref depth",
                                                        "ref faces"), left="")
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


def _print_complexity(stats: dict[str, Any], ref: dict[str, Any], console: Console) -> None:
    table = _table("Complexity (ours: mean / median / min / max; ref: mean and range)",
                   ("measure", "mean", "median", "min", "max", "ref mean", "ref range"), left="measure")
    for m in COMPLEXITY_MEASURES:
        s, r = stats["complexity"][m], ref["complexity"].get(m, {})
        rng = f"{_fmt(r.get('min'), 1)}-{_fmt(r.get('max'), 1)}" if r.get("min") is not None else "-"
        table.add_row(m, _fmt(s["mean"]), _fmt(s["median"], 1), _fmt(s["min"], 2), _fmt(s["max"], 2),
                      _fmt(r.get("mean"), 3), rng)
    console.print(table)


def _print_diversity(stats: dict[str, Any], ref: dict[str, Any], console: Console) -> None:
    d, rd = stats["diversity"], ref["diversity"]
    table = _table("Diversity", ("measure", "ours", "ref"), left="measure")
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


def _print_prevalence(stats: dict[str, Any], ref: dict[str, Any], console: Console) -> None:
    table = _table("Operation prevalence (% of samples)", ("OP token", "ours %", "ref %"), left="OP token")
    rprev = ref.get("operation_prevalence", {})
    for token, share in stats["operation_prevalence"].items():
        table.add_row(token, _fmt(share, 1), _fmt(rprev.get(token), 1))
    console.print(table)


def _print_tokens(stats: dict[str, Any], ref: dict[str, Any], console: Console) -> None:
    ops = stats.get("operation_tokens")
    if not ops:
        return
    rops = ref.get("operation_tokens", {})
    table = _table("Operation tokens (% of instances)", ("OP token", "ours %", "ref %"), left="OP token")
    rshare = rops.get("instance_share_pct", {})
    for token, share in ops["instance_share_pct"].items():
        table.add_row(token, _fmt(share, 1), _fmt(rshare.get(token), 1))
    table.add_row("top-10 tokens' coverage", _fmt(ops["top10_instance_coverage_pct"], 1), _fmt(rops.get("top10_instance_coverage_pct"), 1))
    table.add_row("in the real vocabulary", _fmt(ops["real_vocabulary_instance_share_pct"], 1),
                  _fmt(rops.get("real_vocabulary_instance_share_pct"), 1))
    console.print(table)
    cov = stats.get("parametric_coverage") or {}
    if cov.get("mean") is not None:
        console.print(f"parametric coverage (share of numbers in modeling calls that are params[...]): mean "
                      f"{cov['mean']:.3f}, min {cov['min']:.3f} (real data: about "
                      f"{(ref.get('parametric_coverage') or {}).get('mean', 0.29):.2f})")
    console.print(f"[dim]own tokens (not in the real vocabulary): {', '.join(ops['own_tokens_in_use']) or 'none'}[/dim]")


def print_stats(stats: dict[str, Any], console: Console | None = None) -> None:
    """Rich tables: ours next to the real dataset's figures (``-`` where the paper gives none)."""
    from rich.console import Console

    console = console or Console()
    ref = stats.get("reference") or REFERENCE
    for show in (_print_totals, _print_complexity, _print_diversity, _print_prevalence, _print_tokens):
        show(stats, ref, console)


# plotting ---------------------------------------------------------------------------------------
def _save(fig: Figure, path: Path) -> None:
    """Save a figure as PNG with fixed metadata (no Software tag), durably (:func:`cadforge.fsio.atomic_write`)."""
    from cadforge.fsio import atomic_write

    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=100, metadata={"Software": None})


def _labelled_bars(ax: Axes, items: list[tuple[str, float]], color: str) -> None:
    """One bar a label, the labels under the bars, turned upright."""
    ax.bar(range(len(items)), [v for _, v in items], color=color)
    ax.set_xticks(range(len(items)), [label for label, _ in items], rotation=90, fontsize=6)


def _percent_axes(ax: Axes, title: str, xlabel: str | None = None) -> None:
    """The labels of a figure whose y axis is a share of the samples."""
    if xlabel is not None:
        ax.set_xlabel(xlabel)
    ax.set_ylabel("% of samples")
    ax.set_title(title)


def _histogram(stats: dict[str, Any], measure: str) -> dict[int, int]:
    return {int(k): v for k, v in stats["histograms"][measure].items()}


def _ref_mean(stats: dict[str, Any], measure: str) -> str:
    return f"ref mean {stats['reference']['complexity'][measure]['mean']}"


def _draw_prevalence(ax: Axes, stats: dict[str, Any], name: str, n: int) -> None:
    _labelled_bars(ax, [(t.removeprefix("OP_"), s) for t, s in stats["operation_prevalence"].items()], "#4c72b0")
    _percent_axes(ax, f"Operation prevalence ({name}, {n:,} samples)")
    ax.set_ylim(0, 100)


def _draw_depth(ax: Axes, stats: dict[str, Any], name: str, n: int) -> None:
    depth = _histogram(stats, "depth")
    if depth:
        xs = list(range(min(depth), max(depth) + 1))
        ax.bar(xs, [pct(depth.get(x, 0), n) for x in xs], width=0.8, color="#55a868")
        ax.set_xticks(xs)
    _percent_axes(ax, f"History depth ({name}; {_ref_mean(stats, 'depth')})", xlabel="history depth")


def _draw_faces(ax: Axes, stats: dict[str, Any], name: str, n: int) -> None:
    import numpy as np

    faces = _histogram(stats, "faces")
    if faces:
        top = max(max(faces), 2)
        edges = np.unique(np.round(np.geomspace(1, top + 1, num=min(30, top) + 1), 6))
        weights = [pct(v, n) for v in faces.values()]
        ax.hist(list(faces), bins=list(edges), weights=weights, color="#c44e52", edgecolor="white")
        ax.set_xscale("log")
    _percent_axes(ax, f"Face count ({name}; {_ref_mean(stats, 'faces')})", xlabel="faces (log bins)")


def _draw_templates(ax: Axes, stats: dict[str, Any], name: str, n: int) -> None:
    d = stats["diversity"]["templates"]
    counts = sorted(d["counts"].items(), key=lambda kv: (-kv[1], kv[0]))
    _labelled_bars(ax, [(t, pct(c, n)) for t, c in counts], "#8172b2")
    _percent_axes(ax, f"Template share ({name}; normalized entropy {d['normalized_entropy']:.3f}, Gini {d['gini']:.3f})")


_FIGURES = ((PLOT_FILES[0], (12.0, 4.5), _draw_prevalence), (PLOT_FILES[1], (6.0, 4.0), _draw_depth),
            (PLOT_FILES[2], (6.0, 4.0), _draw_faces), (PLOT_FILES[3], (12.0, 4.5), _draw_templates))
"""Each figure: its file, its size in inches and what draws it."""


def plot_stats(root: Path | ReleasePath, stats: dict[str, Any], out_dir: Path) -> list[Path]:
    """The four distribution figures, as PNG files in ``out_dir`` (see :data:`PLOT_FILES`).

    operation prevalence (bar), history depth histogram, face count histogram on logarithmic
    bins, template share (sorted bar). Drawn with the Agg backend and saved without a
    ``Software`` tag, so the same statistics give byte-identical files with the same matplotlib
    and FreeType versions. ``root`` names the release in the titles.
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    name = Path(root).resolve().name if isinstance(root, (str, Path)) else root.name  # a URL: its last part
    n = stats["totals"]["samples"]
    paths: list[Path] = []
    style: dict[RcKeyType, Any] = {"font.size": 8, "svg.hashsalt": "cadforge", "path.simplify": True}
    with plt.rc_context(style):
        for file, size, draw in _FIGURES:
            fig, ax = plt.subplots(figsize=size)
            draw(ax, stats, name, n)
            fig.tight_layout()
            paths.append(out_dir / file)
            _save(fig, paths[-1])
            plt.close(fig)
    return paths
