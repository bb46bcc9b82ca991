"""The dataset cards, read by their real consumers: huggingface_hub's card parser and ``datasets.load_dataset``."""

from __future__ import annotations

import io
import json
import re
from pathlib import Path

import pytest

from cadforge.release import layout
from cadforge.release.dataset_card import (
    TASK_CATEGORIES,
    CardColumn,
    CardConfig,
    ExportCard,
    dataset_card,
    level_split_counts,
    render_export_card,
)
from cadforge.release.spec import ReleaseSpec
from tests import cli_zygote

datasets = pytest.importorskip("datasets")
hub = pytest.importorskip("huggingface_hub")

# the Hub's task ids (huggingface.co/tasks) a cadforge card may name
HUB_TASKS = {"text-to-3d", "image-to-3d", "text-generation", "image-to-text", "feature-extraction",
             "text2text-generation", "image-text-to-text", "any-to-any"}
SECTIONS = ("## How to load", "## Fields", "## How the data was made", "## View conventions", "## Splits",
            "## Limitations", "## License", "## Citation", "## Verify")


@pytest.fixture(autouse=True)
def _offline(monkeypatch, tmp_path):
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("HF_DATASETS_OFFLINE", "1")
    monkeypatch.setenv("HF_HOME", str(tmp_path / "hf"))


def _manifest(per_split: dict[str, int]) -> dict:
    spec = ReleaseSpec(name="tiny-release", samples=sum(per_split.values()), seed=7, point_count=128, image_size=64)
    from cadforge.release.manifest import template_catalog

    return {"schema_version": "1.0", "name": "tiny-release", "spec": spec.model_dump(mode="json"),
            "versions": {"cadforge": "0.1.0", "cadquery": "2.8.0", "ocp": "7.9.3.1"},
            "template_catalog": template_catalog(spec),
            "counts": {"samples": sum(per_split.values()), "targets": {"L2": 3, "L3": 3},
                       "per_level": {"L2": 3, "L3": 3}, "per_split": per_split,
                       "split_targets": per_split, "per_template": {"drilled_plate": 3, "l_bracket": 3},
                       "per_category": {"plate": 3, "bracket": 3}}}


def _quality() -> dict:
    return {"completeness": {"code": {"complete": 6}}, "duplicates": {"signature": {"duplicates": 0},
                                                                     "solid": {"duplicates": 0}},
            "operation_coverage": {"used": 5, "vocabulary": 40}, "feature_label_coverage": {"used": 3, "vocabulary": 20},
            "warnings": ["a warning | with a pipe"]}


def _run_snippets(text: str, paths: dict[str, str], skip: str | None = None) -> int:
    """Execute the card's ```python blocks with its placeholder paths replaced; returns how many ran."""
    ran = 0
    for block in re.findall(r"```python\n(.*?)```", text, re.S):
        if skip and skip in block:
            continue
        for placeholder, path in paths.items():
            block = block.replace(placeholder, path)
        exec(compile(block, "<card>", "exec"), {})
        ran += 1
    return ran


def _card_data(text: str, tmp_path: Path):
    path = tmp_path / "README.md"
    path.write_text(text)
    return hub.DatasetCard.load(path).data


def test_release_card_front_matter_is_complete(tmp_path):
    per_split = {"train": 5, "validation": 1, "test": 0}
    manifest = _manifest(per_split)
    parquet = {s: {"path": layout.split_table_path(s), "rows": n} for s, n in per_split.items()}
    level_splits = level_split_counts([(2, "train"), (2, "train"), (3, "train"), (3, "train"), (3, "train"),
                                       (2, "validation")])
    assert level_splits == {"train": {"L2": 2, "L3": 3}, "validation": {"L2": 1}, "test": {}}
    text = dataset_card(ReleaseSpec(**manifest["spec"]), manifest, _quality(), parquet, level_splits)
    data = _card_data(text, tmp_path)
    assert data.license == "cc-by-4.0" and data.pretty_name == "tiny-release"
    assert data.language == ["en"] and data.annotations_creators == ["machine-generated"]
    assert data.language_creators == ["machine-generated"] and data.source_datasets == ["original"]
    assert data.size_categories == ["n<1K"]
    assert set(data.task_categories) == set(TASK_CATEGORIES) and set(TASK_CATEGORIES) <= HUB_TASKS
    assert "cad" in data.tags
    # the empty test split is left out, so load_dataset does not fail on it; validation points at val.parquet
    assert data.configs == [{"config_name": "default", "data_files": [
        {"split": "train", "path": "parquet/train.parquet"}, {"split": "validation", "path": "parquet/val.parquet"}]}]
    for section in (*SECTIONS, "## Counts", "## Layout", "## Quality"):
        assert section in text, section
    for name in ("00_pos_x.png", "07_iso_negx_negy_posz.png"):
        assert f"| `{name}` |" in text
    assert "| `sample_id` | string |" in text  # the field table comes from the Parquet schema
    assert "- warning: a warning | with a pipe" in text
    assert "@software{cadforge," in text and "FllumaOne-100K" in text
    assert "| split | L2 | L3 | all |" in text and "| validation | 1 | 0 | 1 |" in text and "| test | 0 | 0 | 0 |" in text
    assert "Version 1.0.0." in text and "@misc{tiny_release," in text
    # deterministic: no dates, the same inputs give the same bytes
    assert text == dataset_card(ReleaseSpec(**manifest["spec"]), manifest, _quality(), parquet, level_splits)


def _export_folder(tmp_path: Path) -> tuple[Path, ExportCard, object]:
    """A tiny Hub-style folder: typed Parquet shards per level and split, and the card rendered for it."""
    from datasets import Array2D, Dataset, Features, Image, Value

    features = Features({"sample_id": Value("string"), "level": Value("int32"), "split": Value("string"),
                         "view_00_pos_x": Image(), "points": Array2D((4, 3), "float32"), "caption": Value("string")})
    from PIL import Image as PILImage

    buffer = io.BytesIO()
    PILImage.new("L", (8, 8), 255).save(buffer, format="PNG")
    png = {"bytes": buffer.getvalue(), "path": None}
    layout_rows = {("L2", "train"): 2, ("L3", "train"): 2, ("L3", "validation"): 1}
    infos: dict[str, dict] = {}
    for (level, split), n in layout_rows.items():
        rows = {"sample_id": [f"{level}-{split}-{i}" for i in range(n)], "level": [int(level[1])] * n,
                "split": [split] * n, "view_00_pos_x": [png] * n,
                "points": [[[float(i)] * 3] * 4 for i in range(n)], "caption": ["a plate"] * n}
        ds = Dataset.from_dict(rows, features=features)
        path = tmp_path / "export" / "data" / level / f"{split}-00000-of-00001.parquet"
        path.parent.mkdir(parents=True, exist_ok=True)
        ds.to_parquet(str(path))
        for config in (level, "default"):
            info = infos.setdefault(config, {"config_name": config, "features": features._to_yaml_list(),
                                             "splits": [], "download_size": 0, "dataset_size": 0})
            size = path.stat().st_size
            info["splits"].append({"name": split, "num_examples": n, "num_bytes": size})
            info["download_size"] += size
            info["dataset_size"] += size
    for info in infos.values():  # one entry per split name (default sums the levels)
        merged: dict[str, dict] = {}
        for s in info["splits"]:
            m = merged.setdefault(s["name"], {"name": s["name"], "num_examples": 0, "num_bytes": 0})
            m["num_examples"] += s["num_examples"]
            m["num_bytes"] += s["num_bytes"]
        info["splits"] = list(merged.values())
    configs = [CardConfig("default", {"train": "data/*/train-*.parquet", "validation": "data/*/validation-*.parquet"}),
               CardConfig("L2", {"train": "data/L2/train-*.parquet"}),
               CardConfig("L3", {"train": "data/L3/train-*.parquet", "validation": "data/L3/validation-*.parquet"})]
    columns = [CardColumn("sample_id", "string", "sample id"), CardColumn("view_00_pos_x", "Image (PNG)", "view +X"),
               CardColumn("points", "float32[4,3]", "surface points (mm)"), CardColumn("caption", "string", "caption")]
    manifest = _manifest({"train": 4, "validation": 1, "test": 0})
    card = ExportCard(manifest, configs, [infos["default"], infos["L2"], infos["L3"]], columns, "3 shards, 12 kB")
    (tmp_path / "export" / "README.md").write_text(render_export_card(card))
    return tmp_path / "export", card, features


def test_export_card_is_read_by_the_hub_parser_and_datasets(tmp_path):
    from datasets import load_dataset

    folder, card, features = _export_folder(tmp_path)
    text = (folder / "README.md").read_text()
    data = _card_data(text, tmp_path)
    assert [c["config_name"] for c in data.configs] == ["default", "L2", "L3"]
    assert data.configs[0].get("default") is True
    assert [d["config_name"] for d in data.dataset_info] == ["default", "L2", "L3"]
    # datasets reads the features back from the card's dataset_info
    infos = datasets.info.DatasetInfosDict.from_dataset_card_data(data)
    assert infos["L3"].features == features
    assert {s.name: s.num_examples for s in infos["L3"].splits.values()} == {"train": 2, "validation": 1}
    for section in (*SECTIONS, "## Files", "3 shards, 12 kB", "| `points` | float32[4,3] |"):
        assert section in text, section
    assert 'load_dataset("path/or/hub-id", "L3", split="validation")' in text
    assert "| train | 2 | 2 | 4 |" in text and "| validation | 0 | 1 | 1 |" in text  # rows per level from dataset_info
    assert "streaming=True" in text
    rows = load_dataset(str(folder), "L3", split="validation")
    assert len(rows) == 1 and rows[0]["split"] == "validation"
    assert rows[0]["view_00_pos_x"].size == (8, 8)
    import numpy as np

    assert np.asarray(rows[0]["points"]).shape == (4, 3)
    assert len(load_dataset(str(folder), split="train")) == 4  # the default config: every level
    streamed = list(load_dataset(str(folder), "L2", split="train", streaming=True))
    assert [r["sample_id"] for r in streamed] == ["L2-train-0", "L2-train-1"]
    assert _run_snippets(text, {"path/or/hub-id": str(folder)}, skip="open_release") == 1
    assert text == render_export_card(card)


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """A small release made by ``cadforge generate`` (L2/L3 parts, small views and clouds)."""
    out = tmp_path_factory.mktemp("card") / "release"
    run = cli_zygote.run(["generate", "--out", str(out), "--samples", "10", "--workers", "1", "--quotas", "0,50,50,0",
                          "--splits", "60,20,20", "--points", "128", "--image-size", "64", "--no-progress"], timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    return out


def test_load_dataset_reads_a_generated_release(generated):
    from datasets import load_dataset

    text = (generated / "README.md").read_text()
    data = hub.DatasetCard.load(generated / "README.md").data
    assert data.task_categories and data.configs[0]["config_name"] == "default"
    manifest = json.loads((generated / "dataset_manifest.json").read_text())
    ids = {s: sorted(e["sample_id"] for e in manifest["samples"] if e["split"] == s) for s in layout.SPLITS}
    for split in layout.SPLITS:
        rows = load_dataset(str(generated), split=split)
        assert sorted(rows["sample_id"]) == ids[split] and set(rows["split"]) == {split}
    per_level = {s: {} for s in layout.SPLITS}
    for e in manifest["samples"]:
        per_level[e["split"]][f"L{e['level']}"] = per_level[e["split"]].get(f"L{e['level']}", 0) + 1
    levels = sorted({lv for row in per_level.values() for lv in row})
    assert "| split | " + " | ".join(levels) + " | all |" in text
    for s in layout.SPLITS:
        assert f"| {s} | " + " | ".join(str(per_level[s].get(lv, 0)) for lv in levels) + f" | {len(ids[s])} |" in text
    assert _run_snippets(text, {"path/to/this/folder": str(generated)}) == 2  # datasets and cadforge.data, as written


def test_the_export_card_snippets_run_on_an_export(generated, tmp_path):
    out = tmp_path / "export"
    run = cli_zygote.run(["export", str(generated), str(out), "--to", "hf", "--workers", "1"], timeout=600)
    if "No such command" in run.stderr:
        pytest.skip("this checkout has no `cadforge export`")
    assert run.returncode == 0, run.stderr[-3000:]
    text = (out / "README.md").read_text()
    assert hub.DatasetCard.load(out / "README.md").data.dataset_info
    assert _run_snippets(text, {"path/or/hub-id": str(out), "path/to/export": str(out)}) == 2
