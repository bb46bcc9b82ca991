"""croissant.json read by mlcroissant for real (validate with no warning, records of each split and of every
FileSet), the manifest's split entries, and verify's empty-split check."""

from __future__ import annotations

import json
import logging
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from cadforge.release import layout
from cadforge.release.embedded import generate_release
from cadforge.release.spec import ReleaseSpec
from cadforge.release.verify import verify_release

mlc = pytest.importorskip("mlcroissant")

N = 10
URL = "https://example.org/datasets/cf-test"


@pytest.fixture(scope="module")
def release(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("croissant") / "release"
    spec = ReleaseSpec(samples=N, seed=4, image_size=64, point_count=64, url=URL, date_published="2025-03-01",
                       version="1.2.0")
    summary = generate_release(out, spec, workers=1, progress=False)
    assert summary.complete
    return out


def test_croissant_validates_with_no_warning(release):
    cli = Path(sys.executable).parent / "mlcroissant"
    run = subprocess.run([str(cli), "validate", "--jsonld", "croissant.json"], cwd=release, capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "warning" not in (run.stdout + run.stderr).lower(), run.stderr[-2000:]
    doc = json.loads((release / "croissant.json").read_text())
    assert (doc["url"], doc["datePublished"], doc["version"]) == (URL, "2025-03-01", "1.2.0")


def test_records_of_each_split(release, caplog):
    manifest = json.loads((release / "dataset_manifest.json").read_text())
    with caplog.at_level(logging.WARNING):
        dataset = mlc.Dataset(jsonld=str(release / "croissant.json"))
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]
    for split in layout.SPLITS:
        records = list(dataset.records(split))
        want = sorted(e["sample_id"] for e in manifest["samples"] if e["split"] == split)
        assert sorted(r[f"{split}/sample_id"].decode() for r in records) == want
        assert {r[f"{split}/split"].decode() for r in records} == {split}
        assert len(records) == manifest["counts"]["per_split"][split] > 0


def test_every_file_set_is_read_by_a_record_set(release):
    doc = json.loads((release / "croissant.json").read_text())
    dataset = mlc.Dataset(jsonld=str(release / "croissant.json"))
    file_sets = {d["@id"] for d in doc["distribution"] if d["@type"] == "cr:FileSet"}
    used = {f["source"]["fileSet"]["@id"] for rs in doc["recordSet"] for f in rs["field"] if "fileSet" in f["source"]}
    assert file_sets == used
    images = list(dataset.records("images"))
    assert len(images) == 8 * N
    first = images[0]
    assert first["images/content"].size == (64, 64)
    assert first["images/file"].decode().startswith("images/canonical/")
    steps = list(dataset.records("step"))
    assert len(steps) == N and b"ISO-10303-21" in steps[0]["step/content"]
    meshes = list(dataset.records("meshes"))
    assert len(meshes) == N
    assert all((release / m["meshes/path"].decode()).is_file() for m in meshes)


def test_manifest_names_the_split_files(release):
    manifest = json.loads((release / "dataset_manifest.json").read_text())
    files = manifest["counts"]["split_files"]
    assert list(files) == ["train", "validation", "test"]
    assert files["validation"]["list"] == "splits/val.txt" and files["validation"]["table"] == "parquet/val.parquet"
    for split, entry in files.items():
        assert entry["samples"] == manifest["counts"]["per_split"][split]
        assert len((release / entry["list"]).read_text().splitlines()) == entry["samples"]
    assert len(manifest["view_conventions"]["views"]) == 8
    assert manifest["view_conventions"]["image"]["width"] == 64


def test_verify_reports_an_empty_split_with_a_share(release, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(release, copy)
    needle = "the test split is empty although the spec gives it 10%"
    assert not any(needle in p for p in verify_release(copy)["problems"])
    path = copy / "dataset_manifest.json"
    manifest = json.loads(path.read_text())
    moved = [e for e in manifest["samples"] if e["split"] == "test"]
    for e in moved:
        e["split"] = "train"
    manifest["counts"]["per_split"]["train"] += len(moved)
    manifest["counts"]["per_split"]["test"] = 0
    path.write_text(json.dumps(manifest))
    train = copy / layout.split_list_path("train")
    test = copy / layout.split_list_path("test")
    train.write_text(train.read_text() + test.read_text())
    test.write_text("")
    report = verify_release(copy)
    assert not report["ok"]
    assert any(needle in p for p in report["problems"]), report
