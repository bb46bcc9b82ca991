"""Release statistics: every figure recomputed here, independently, from the sample files."""

from __future__ import annotations

import json
import math
import statistics
from collections import Counter
from itertools import product
from pathlib import Path

import pytest

from cadforge.cad.vocabulary import OPERATIONS, feature_labels
from cadforge.release.embedded import generate_release
from cadforge.release.spec import ReleaseSpec
from cadforge.release.stats import stats_command, write_stats
from cadforge.release.stats_compute import (
    COMPLEXITY_MEASURES,
    REFERENCE,
    compute_stats,
    counter_summary,
    gini,
    normalized_entropy,
    values_summary,
)
from cadforge.release.stats_reading import read_manifest
from cadforge.release.stats_report import PLOT_FILES, plot_stats

SAMPLES = 40


# hand-computed cases of the helpers -----------------------------------------------------------
def test_normalized_entropy_hand_cases():
    assert normalized_entropy([5, 5]) == pytest.approx(1.0)
    assert normalized_entropy([7, 7, 7, 7]) == pytest.approx(1.0)
    assert normalized_entropy([1, 1, 0, 0]) == pytest.approx(math.log(2) / math.log(4))  # = 0.5
    assert normalized_entropy([1, 1, 0, 0]) == pytest.approx(0.5)
    # p = (3/4, 1/4): H = -(0.75 ln 0.75 + 0.25 ln 0.25) = 0.5623351446; / ln 2 = 0.8112781245
    assert normalized_entropy([3, 1]) == pytest.approx(0.8112781245)
    assert normalized_entropy([3, 1], k=4) == pytest.approx(0.5623351446 / math.log(4))
    assert normalized_entropy([9, 0, 0]) == 0.0
    assert normalized_entropy([4]) == 0.0 and normalized_entropy([]) == 0.0 and normalized_entropy([0, 0]) == 0.0


def test_gini_hand_cases():
    assert gini([2, 2, 2, 2]) == pytest.approx(0.0)
    assert gini([0, 0, 0, 4]) == pytest.approx(0.75)  # (n-1)/n: one holds everything
    # [1, 2, 3]: sum over ordered pairs |xi-xj| = 8; / (2 * 3^2 * mean 2) = 8/36
    assert gini([3, 1, 2]) == pytest.approx(8 / 36)
    assert gini([1, 0]) == pytest.approx(0.5)
    assert gini([]) == 0.0 and gini([0, 0]) == 0.0


def test_summaries_hand_cases():
    assert counter_summary(Counter({1: 2, 3: 1, 10: 1})) == {"mean": 3.75, "median": 2.0, "min": 1, "max": 10}
    assert counter_summary(Counter({4: 3, 9: 2})) == {"mean": 6.0, "median": 4, "min": 4, "max": 9}
    assert counter_summary(Counter()) == {"mean": None, "median": None, "min": None, "max": None}
    assert values_summary([2.5, 1.0, 4.0]) == {"mean": 2.5, "median": 2.5, "min": 1.0, "max": 4.0}
    assert values_summary([1.0, 2.0, 4.0, 8.0])["median"] == 3.0


# independent recomputation ------------------------------------------------------------------------
def pairwise_gini(xs):
    xs = list(xs)
    n, mean = len(xs), sum(xs) / len(xs)
    return sum(abs(a - b) for a, b in product(xs, xs)) / (2 * n * n * mean)


def entropy_over(counts, k):
    total = sum(counts)
    return -sum(c / total * math.log(c / total) for c in counts if c) / math.log(k)


@pytest.fixture(scope="module")
def release(tmp_path_factory):
    out = tmp_path_factory.mktemp("stats") / "release"
    summary = generate_release(out, ReleaseSpec(samples=SAMPLES, seed=23, image_size=96, point_count=256),
                               workers=2, progress=False)
    assert summary.complete
    return out


@pytest.fixture(scope="module")
def stats(release):
    return compute_stats(release)


@pytest.fixture(scope="module")
def files(release):
    """Every sample's metadata and feature tree, found by globbing (not through the manifest)."""
    metas, trees = [], []
    for folder in sorted(release.glob("shard_*/*")):
        metas.append(json.loads((folder / "metadata.json").read_text()))
        trees.append(json.loads((folder / "feature_tree.json").read_text()))
    assert len(metas) == SAMPLES
    return metas, trees


def test_totals(stats, files):
    metas, _ = files
    tot = stats["totals"]
    assert tot["samples"] == SAMPLES
    assert tot["unreadable"]["count"] == 0 and tot["missing_feature_trees"] == 0
    levels = Counter(m["level"] for m in metas)
    for lvl in (1, 2, 3, 4):
        key = f"L{lvl}"
        assert tot["per_level"][key] == levels[lvl]
        assert tot["per_level_share_pct"][key] == pytest.approx(100 * levels[lvl] / SAMPLES)
        of_level = [m for m in metas if m["level"] == lvl]
        for measure in ("features", "depth", "faces"):
            want = statistics.mean(m["counts"][measure] for m in of_level) if of_level else None
            assert tot["per_level_means"][key][measure] == pytest.approx(want)
    assert sum(tot["per_split"].values()) == SAMPLES
    assert list(tot["per_split"]) == ["train", "validation", "test"]


def test_complexity(stats, files):
    metas, _ = files
    assert set(stats["complexity"]) == set(COMPLEXITY_MEASURES)
    for measure in COMPLEXITY_MEASURES:
        values = [m["bbox"]["aspect_ratio"] if measure == "bbox_aspect_ratio" else m["counts"][measure]
                  for m in metas]
        got = stats["complexity"][measure]
        assert got["mean"] == pytest.approx(statistics.mean(values)), measure
        assert got["median"] == pytest.approx(statistics.median(values)), measure
        assert got["min"] == min(values) and got["max"] == max(values), measure
    # the mean faces, spelled out
    assert stats["complexity"]["faces"]["mean"] == pytest.approx(sum(m["counts"]["faces"] for m in metas) / SAMPLES)


def test_diversity(stats, files, release):
    metas, trees = files
    d = stats["diversity"]
    catalog = [c["name"] for c in json.loads((release / "dataset_manifest.json").read_text())["template_catalog"]]
    per_template = Counter(m["template"] for m in metas)
    counts = [per_template.get(t, 0) for t in catalog]
    assert set(per_template) <= set(catalog)
    assert d["templates"]["catalog_size"] == len(catalog)
    assert d["templates"]["counts"] == dict(zip(catalog, counts))
    assert d["templates"]["normalized_entropy"] == pytest.approx(entropy_over(counts, len(catalog)))
    assert d["templates"]["gini"] == pytest.approx(pairwise_gini(counts))
    ranked = sorted(counts, reverse=True)
    assert d["top10_template_coverage_pct"] == pytest.approx(100 * sum(ranked[:10]) / SAMPLES)
    assert d["largest_family_pct"] == pytest.approx(100 * ranked[0] / SAMPLES)
    assert per_template[d["largest_family"]] == ranked[0]
    assert d["templates_in_use"] == len(per_template)

    labels = Counter(node["label"] for tree in trees for node in tree["features"])
    label_counts = list(labels.values())
    fl = d["feature_labels"]
    assert fl["k"] == len(labels) == d["feature_labels_in_use"]
    assert fl["occurrences"] == sum(len(t["features"]) for t in trees)
    assert fl["normalized_entropy"] == pytest.approx(entropy_over(label_counts, len(labels)))
    assert fl["gini"] == pytest.approx(pairwise_gini(label_counts))
    vocabulary = feature_labels()
    assert fl["vocabulary_size"] == len(vocabulary)
    assert fl["normalized_entropy_vocabulary"] == pytest.approx(entropy_over(label_counts, len(vocabulary)))
    assert fl["gini_vocabulary"] == pytest.approx(pairwise_gini([labels.get(lab, 0) for lab in vocabulary]))
    used_ops = {op for m in metas for op in m["operations"]}
    assert d["op_tokens_in_use"] == len(used_ops)
    assert d["op_token_vocabulary"] == len(OPERATIONS)


def test_operation_prevalence(stats, files):
    metas, _ = files
    prev = stats["operation_prevalence"]
    assert set(prev) == set(OPERATIONS)
    for token in OPERATIONS:
        assert prev[token] == pytest.approx(100 * sum(token in m["operations"] for m in metas) / SAMPLES), token
    shares = list(prev.values())
    assert shares == sorted(shares, reverse=True)


def test_operation_tokens_and_parametric_coverage(stats, files):
    """Op-token instance shares (beside the paper's), the share in the real vocabulary, mean coverage."""
    from cadforge.cad.ir_grammar import OPS

    metas, _ = files
    ops = stats["operation_tokens"]
    total = sum(sum(m["op_counts"].values()) for m in metas)
    assert ops["instances"] == total
    for token, share in ops["instance_share_pct"].items():
        assert share == pytest.approx(100 * sum(m["op_counts"].get(token, 0) for m in metas) / total), token
    real = sum(c for m in metas for tok, c in m["op_counts"].items() if tok in OPS)
    assert ops["real_vocabulary_instance_share_pct"] == pytest.approx(100 * real / total)
    assert set(ops["real_vocabulary_tokens_in_use"]) | set(ops["own_tokens_in_use"]) == set(ops["instance_share_pct"])
    ratios = [m["parametric_coverage"]["ratio"] for m in metas]
    assert stats["parametric_coverage"]["mean"] == pytest.approx(sum(ratios) / len(ratios))
    assert stats["parametric_coverage"]["mean"] >= 0.9
    assert stats["reference"]["operation_tokens"]["instance_share_pct"] == {"OP_HOLE_PATTERN": 17.8}


def test_reference_figures(stats):
    ref = stats["reference"]
    assert ref == REFERENCE
    assert ref["totals"]["samples"] == 100_000
    assert ref["totals"]["per_level"] == {"L1": 3056, "L2": 16966, "L3": 55219, "L4": 24759}
    assert sum(ref["totals"]["per_level"].values()) == 100_000
    assert ref["complexity"]["features"]["mean"] == 5.458 and ref["complexity"]["faces"]["max"] == 191
    assert ref["totals"]["per_level_means"]["L4"] == {"features": 6.6, "depth": 4.8, "faces": 38.7}
    assert ref["diversity"]["templates"] == {"normalized_entropy": 0.915, "gini": 0.446, "catalog_size": 53}
    assert ref["diversity"]["feature_labels"] == {"normalized_entropy": 0.747, "gini": 0.734}
    assert ref["operation_prevalence"]["OP_HOLE_PATTERN"] == 88.1


def test_manifest_is_streamed_like_it_loads(release):
    header, entries = read_manifest(release)
    whole = json.loads((release / "dataset_manifest.json").read_text())
    assert list(entries) == whole.pop("samples")
    assert header == whole


def test_plots_written_and_deterministic(release, stats, tmp_path):
    paths = plot_stats(release, stats, tmp_path / "a")
    assert [p.name for p in paths] == list(PLOT_FILES)
    for p in paths:
        data = p.read_bytes()
        assert data.startswith(b"\x89PNG\r\n\x1a\n") and len(data) > 2000
        assert b"Software" not in data and b"matplotlib" not in data.lower()
    again = plot_stats(release, stats, tmp_path / "b")
    assert [p.read_bytes() for p in paths] == [p.read_bytes() for p in again]


def test_write_stats_merges_into_the_quality_report(release, stats):
    before = json.loads((release / "quality_report.json").read_text())
    assert "statistics" not in before or isinstance(before["statistics"], dict)
    write_stats(release, stats)
    after = json.loads((release / "quality_report.json").read_text())
    assert after["statistics"] == json.loads(json.dumps(stats))
    for key, value in before.items():  # the packager's keys survive
        if key != "statistics":
            assert after[key] == value


def test_stats_command_json_output(release, stats, tmp_path, capsys):
    assert stats_command(release, plot=tmp_path / "plots", as_json=True) == 0
    out = capsys.readouterr().out
    parsed = json.loads(out)
    assert parsed == json.loads(json.dumps(stats))
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == sorted(PLOT_FILES)
    report = json.loads((release / "quality_report.json").read_text())
    assert report["statistics"] == parsed


def test_stats_command_prints_tables(release, capsys):
    assert stats_command(release, plot=None, as_json=False) == 0
    out = capsys.readouterr().out
    for word in ("Totals", "Complexity", "Diversity", "Operation prevalence", "FllumaOne", "OP_HOLE_PATTERN",
                 "template normalized entropy"):
        assert word in out


def test_stats_command_without_a_manifest(tmp_path, capsys):
    assert stats_command(tmp_path, plot=None, as_json=True) == 2
    captured = capsys.readouterr()
    assert "dataset_manifest.json" in captured.err and captured.out == ""


# a hand-made release with known numbers (no kernel) ---------------------------------------------
def _fake_sample(root: Path, index: int, level: int, template: str, faces: int, ops: list[str], labels: list[str],
                 aspect: float) -> dict:
    relpath = f"shard_0000/cf_{index:07d}"
    folder = root / relpath
    folder.mkdir(parents=True)
    counts = {"features": len(ops), "tree_nodes": len(ops), "depth": len(ops), "dependency_edges": len(ops) - 1,
              "parameters": 3, "faces": faces, "edges": 2 * faces, "vertices": faces, "program_lines": 10,
              "ir_tokens": 50}
    meta = {"level": level, "template": template, "counts": counts, "bbox": {"aspect_ratio": aspect},
            "operations": ops}
    (folder / "metadata.json").write_text(json.dumps(meta))
    tree = {"features": [{"id": f"n{i}", "op": op, "label": lab} for i, (op, lab) in enumerate(zip(ops, labels))],
            "parameters": []}
    (folder / "feature_tree.json").write_text(json.dumps(tree))
    return {"sample_id": f"cf_{index:07d}", "relpath": relpath, "split": "train", "level": level,
            "template": template}


def test_hand_made_release(tmp_path):
    root = tmp_path / "fake"
    entries = [
        _fake_sample(root, 1, 1, "a", 6, ["OP_BOX"], ["stock_block"], 1.0),
        _fake_sample(root, 2, 2, "b", 10, ["OP_BOX", "OP_HOLE"], ["stock_block", "through_hole"], 2.0),
        _fake_sample(root, 3, 2, "b", 20, ["OP_BOX", "OP_HOLE", "OP_HOLE"], ["base_block", "bore", "bore"], 4.0),
    ]
    entries.append({"sample_id": "cf_0000004", "relpath": "shard_0000/cf_0000004", "split": "validation", "level": 3,
                    "template": "c"})  # listed, but its folder is missing
    catalog = [{"name": n, "category": "x", "level": 1} for n in ("a", "b", "c", "d")]
    # a manifest in plain JSON layout (not the packager's one-sample-a-line layout)
    (root / "dataset_manifest.json").write_text(json.dumps({"template_catalog": catalog, "samples": entries}))
    s = compute_stats(root, threads=1)
    assert s["totals"]["samples"] == 3
    assert s["totals"]["unreadable"]["count"] == 1
    assert s["totals"]["unreadable"]["examples"][0]["sample_id"] == "cf_0000004"
    assert s["totals"]["per_level"] == {"L1": 1, "L2": 2, "L3": 0, "L4": 0}
    assert s["totals"]["per_level_means"]["L2"] == {"features": 2.5, "depth": 2.5, "faces": 15.0}
    assert s["totals"]["per_level_means"]["L3"] == {"features": None, "depth": None, "faces": None}
    assert s["complexity"]["faces"] == {"mean": 12.0, "median": 10, "min": 6, "max": 20}
    assert s["complexity"]["bbox_aspect_ratio"]["median"] == 2.0
    # templates (1, 2, 0, 0) over K = 4: H = -(1/3 ln 1/3 + 2/3 ln 2/3) / ln 4
    h = -(1 / 3 * math.log(1 / 3) + 2 / 3 * math.log(2 / 3))
    assert s["diversity"]["templates"]["normalized_entropy"] == pytest.approx(h / math.log(4))
    assert s["diversity"]["templates"]["gini"] == pytest.approx(pairwise_gini([1, 2, 0, 0]))  # = 0.5833
    assert s["diversity"]["templates"]["gini"] == pytest.approx(7 / 12)
    assert s["diversity"]["largest_family"] == "b" and s["diversity"]["largest_family_pct"] == pytest.approx(200 / 3)
    assert s["diversity"]["top10_template_coverage_pct"] == pytest.approx(100.0)
    # labels: stock_block 2, through_hole 1, base_block 1, bore 2 -> K = 4 labels in use
    assert s["diversity"]["feature_labels"]["k"] == 4
    assert s["diversity"]["feature_labels"]["normalized_entropy"] == pytest.approx(entropy_over([2, 1, 1, 2], 4))
    assert s["diversity"]["feature_labels"]["gini"] == pytest.approx(pairwise_gini([2, 1, 1, 2]))  # = 1/6
    assert s["operation_prevalence"]["OP_BOX"] == pytest.approx(100.0)
    assert s["operation_prevalence"]["OP_HOLE"] == pytest.approx(200 / 3)
    assert s["operation_prevalence"]["OP_SHELL"] == 0.0
    assert list(s["operation_prevalence"])[:2] == ["OP_BOX", "OP_HOLE"]
    assert s["diversity"]["op_tokens_in_use"] == 2
    json.dumps(s, allow_nan=False)
    assert write_stats(root, s)["statistics"] == json.loads(json.dumps(s))
    assert len(plot_stats(root, s, tmp_path / "plots")) == 4
