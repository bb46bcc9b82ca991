"""``cadforge export --to hf``: the Hub-ready folder read by its real consumers (datasets, duckdb, pyarrow).

One 24-sample release (six samples a level) is exported twice, with the default shard bound and with a
tiny one; the tests load per-level configs with ``datasets`` (map-style and streaming), count levels with
duckdb, trace every row's STEP bytes to the release's hashes, check the shard names and bounds, and check
that bad requests leave the output folder as it was.
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from cadforge.release.embedded import generate_release
from cadforge.release.export import ExportError, export_release, parse_size
from cadforge.release.export_hf import HfExportError
from cadforge.release.export_schema import EXPORT_COLUMNS, VIEW_COLUMNS, export_features
from cadforge.release.spec import ReleaseSpec

datasets = pytest.importorskip("datasets")
pq = pytest.importorskip("pyarrow.parquet")

SHARD_NAME = re.compile(r"^(train|validation|test)-(\d{5})-of-(\d{5})\.parquet$")


@pytest.fixture(scope="module")
def release(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("hf") / "release"
    spec = ReleaseSpec(samples=24, seed=3, quotas=(25.0, 25.0, 25.0, 25.0))
    assert generate_release(out, spec, workers=1, progress=False).complete
    return out


@pytest.fixture(scope="module")
def exported(release, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("hf-out") / "export"
    result = export_release(release, "hf", out)
    assert result.rows == 24 and result.out == out and result.files == len(result.shards) + 2
    return out


def _manifest(release: Path) -> dict:
    return json.loads((release / "dataset_manifest.json").read_text())


def _level_with_validation(release: Path) -> int:
    levels = {e["level"] for e in _manifest(release)["samples"] if e["split"] == "validation"}
    assert levels, "the fixture release has no validation rows"
    return 3 if 3 in levels else min(levels)


def _shards(out: Path) -> list[Path]:
    return sorted(out.glob("data/*/*.parquet"))


def test_load_level_config_images_and_points(release, exported):
    level = _level_with_validation(release)
    expected = sorted(e["sample_id"] for e in _manifest(release)["samples"]
                      if e["level"] == level and e["split"] == "validation")
    ds = datasets.load_dataset(str(exported), f"L{level}", split="validation")
    assert sorted(ds["sample_id"]) == expected
    assert isinstance(ds.features["view_iso_posx_posy_posz"], datasets.Image)
    row = ds[0]
    for column in VIEW_COLUMNS:
        assert row[column].size == (512, 512), column
    assert np.asarray(row["points"], dtype=np.float32).shape == (2048, 3)
    assert np.asarray(row["normals"]).shape == (2048, 3) and len(row["face_ids"]) == 2048
    assert row["level"] == level and row["split"] == "validation"
    numpy_row = ds.with_format("numpy")[0]
    assert numpy_row["points"].shape == (2048, 3) and numpy_row["points"].dtype == np.float32
    folder = release / next(e["relpath"] for e in _manifest(release)["samples"] if e["sample_id"] == row["sample_id"])
    cloud = np.load(folder / "point_cloud.npz")
    assert np.array_equal(numpy_row["points"], cloud["points"]) and list(row["face_ids"]) == cloud["face_ids"].tolist()
    assert row["program"] == (folder / "program.py").read_text()
    tree = json.loads((folder / "feature_tree.json").read_text())
    assert [p["name"] for p in row["parameters"]] == [p["name"] for p in tree["parameters"]]
    meta = json.loads((folder / "metadata.json").read_text())
    assert {e["op"]: e["count"] for e in row["op_counts"]} == meta["op_counts"]
    assert row["brep"]["counts"]["faces"] == meta["counts"]["faces"] == len(row["brep"]["faces"])
    texts = json.loads((folder / "text" / "descriptions.json").read_text())
    assert row["caption"] == texts["caption"] and row["construction_steps"] == texts["construction_steps"]
    assert row["llm_descriptions"] and row["llm_descriptions"][0]["caption"]


def test_streaming_reads_the_same_rows(release, exported):
    level = _level_with_validation(release)
    streamed = list(datasets.load_dataset(str(exported), f"L{level}", split="validation", streaming=True))
    mapped = datasets.load_dataset(str(exported), f"L{level}", split="validation")
    assert [r["sample_id"] for r in streamed] == mapped["sample_id"]
    assert streamed[0]["view_pos_x"].size == (512, 512)
    assert np.asarray(streamed[0]["points"]).shape == (2048, 3)
    train = datasets.load_dataset(str(exported), "default", split="train", streaming=True)
    assert sum(1 for _ in train) == _manifest(release)["counts"]["per_split"]["train"]


def test_default_config_and_card(release, exported):
    counts = _manifest(release)["counts"]
    for split, n in counts["per_split"].items():
        if n:
            assert datasets.load_dataset(str(exported), split=split).num_rows == n
    card = (exported / "README.md").read_text()
    from huggingface_hub import DatasetCard

    data = DatasetCard(card).data.to_dict()
    names = [c["config_name"] for c in data["configs"]]
    assert names == ["default", *(f"L{lvl}" for lvl in (1, 2, 3, 4) if counts["per_level"].get(f"L{lvl}"))]
    info = {d["config_name"]: d for d in data["dataset_info"]}
    assert {s["name"]: s["num_examples"] for s in info["default"]["splits"]} == {
        s: n for s, n in counts["per_split"].items() if n}
    assert datasets.Features._from_yaml_list(info["default"]["features"]) == export_features(2048)


def test_duckdb_levels_equal_the_manifest(release, exported):
    duckdb = pytest.importorskip("duckdb")
    con = duckdb.connect()
    glob = str(exported / "data" / "*" / "*.parquet")
    rows = con.execute(f"SELECT level, count(*) FROM read_parquet('{glob}') GROUP BY level ORDER BY level").fetchall()
    assert {f"L{lvl}": n for lvl, n in rows} == _manifest(release)["counts"]["per_level"]
    ops = con.execute(f"SELECT sample_id, map_from_entries(op_counts) FROM read_parquet('{glob}')").fetchall()
    assert len(ops) == 24 and all(sum(m.values()) >= 1 for _, m in ops)


def test_every_row_traces_back_to_the_release(release, exported):
    by_id = {e["sample_id"]: e for e in _manifest(release)["samples"]}
    seen = []
    for shard in _shards(exported):
        level = int(shard.parent.name[1:])
        table = pq.read_table(shard, columns=["sample_id", "level", "split", "step", "mesh_glb", "hashes"])
        for row in table.to_pylist():
            entry = by_id[row["sample_id"]]
            meta = json.loads((release / entry["relpath"] / "metadata.json").read_text())
            step_sha = hashlib.sha256(row["step"]).hexdigest()
            assert step_sha == entry["hashes"]["step"] == meta["hashes"]["step"] == row["hashes"]["step"]
            listed = {f["path"]: f["sha256"] for f in meta["files"]}
            assert hashlib.sha256(row["mesh_glb"]).hexdigest() == listed["model.glb"] == row["hashes"]["mesh_glb"]
            assert row["level"] == level == entry["level"] and row["split"] == entry["split"]
            assert shard.name.startswith(f"{row['split']}-")
            seen.append(row["sample_id"])
    assert sorted(seen) == sorted(by_id)


def test_schema_metadata_features_and_descriptions(exported):
    schema = pq.read_schema(_shards(exported)[0])
    stored = json.loads(schema.metadata[b"huggingface"])["info"]["features"]
    assert datasets.Features.from_dict(stored) == export_features(2048)
    assert schema.names == [c.name for c in EXPORT_COLUMNS]
    for col in EXPORT_COLUMNS:
        assert schema.field(col.name).metadata[b"description"].decode() == col.description


def test_tiny_shard_bound_gives_several_consistent_shards(release, exported, tmp_path):
    bound = 600_000
    out = tmp_path / "tiny"
    result = export_release(release, "hf", out, max_shard_bytes=bound)
    shards = _shards(out)
    assert len(shards) > len(_shards(exported)) and result.shards == sorted(result.shards, key=result.shards.index)
    groups: dict[tuple[str, str], list[tuple[int, int]]] = {}
    for shard in shards:
        m = SHARD_NAME.match(shard.name)
        assert m, shard.name
        groups.setdefault((shard.parent.name, m.group(1)), []).append((int(m.group(2)), int(m.group(3))))
        rows = pq.ParquetFile(shard).metadata.num_rows
        assert rows >= 1 and (rows == 1 or shard.stat().st_size <= bound), (shard, rows, shard.stat().st_size)
    assert any(len(v) > 1 for v in groups.values())
    for names in groups.values():
        assert sorted(i for i, _ in names) == list(range(len(names))) and {t for _, t in names} == {len(names)}
    ds = datasets.load_dataset(str(out), split="train")
    assert sorted(ds["sample_id"]) == sorted(datasets.load_dataset(str(exported), split="train")["sample_id"])


def test_existing_output_is_refused_and_left_alone(release, tmp_path, cli):
    out = tmp_path / "taken"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    with pytest.raises(ExportError, match="already exists"):
        export_release(release, "hf", out)
    run = cli("export", str(release), str(out), "--to", "hf")
    assert run.returncode == 2 and "already exists" in run.stderr
    assert [p.name for p in out.iterdir()] == ["keep.txt"] and (out / "keep.txt").read_text() == "mine"
    assert not list(tmp_path.glob("taken.tmp-*"))
    bad = cli("export", str(release), str(tmp_path / "new"), "--to", "parquet")
    assert bad.returncode == 2 and "unknown export format" in bad.stderr and not (tmp_path / "new").exists()
    size = cli("export", str(release), str(tmp_path / "new"), "--to", "hf", "--max-shard-size", "lots")
    assert size.returncode == 2 and "not a size" in size.stderr and not (tmp_path / "new").exists()


def test_cli_export_into_an_empty_folder(release, tmp_path, cli):
    out = tmp_path / "empty"
    out.mkdir()
    run = cli("export", str(release), str(out), "--to", "hf", "--max-shard-size", "64MiB")
    assert run.returncode == 0, run.stderr
    summary = json.loads(run.stdout)
    assert summary["rows"] == 24 and summary["shards"] == len(_shards(out))
    listed = json.loads((out / "cadforge_export.json").read_text())
    assert Counter(s["split"] for s in listed["shards"]) and sum(s["rows"] for s in listed["shards"]) == 24
    assert all(hashlib.sha256((out / s["path"]).read_bytes()).hexdigest() == s["sha256"] for s in listed["shards"])


def test_an_altered_sample_fails_naming_it_and_writes_nothing(release, tmp_path):
    copy = tmp_path / "release"
    shutil.copytree(release, copy)
    entry = _manifest(copy)["samples"][5]
    png = copy / entry["relpath"] / "images" / "canonical" / "03_neg_y.png"
    png.write_bytes(png.read_bytes() + b"\0")
    out = tmp_path / "out"
    with pytest.raises(HfExportError, match=rf"{entry['sample_id']}: images/canonical/03_neg_y.png sha256"):
        export_release(copy, "hf", out)
    assert not out.exists() and not list(tmp_path.glob("out.tmp-*"))


@pytest.mark.parametrize(("text", "size"), [("500MB", 500_000_000), ("64MiB", 64 * 2**20), ("1000", 1000),
                                            ("1.5 GB", 1_500_000_000), (4096, 4096)])
def test_parse_size(text, size):
    assert parse_size(text) == size


@pytest.mark.parametrize("text", ["", "MB", "-1MB", "0", "12 parsecs"])
def test_parse_size_refuses(text):
    with pytest.raises(ExportError):
        parse_size(text)
