"""``write_webdataset``: tar shards that the real ``webdataset`` package reads back, sample by sample.

A 10-sample release (default image size and point count) is exported; ``webdataset.WebDataset`` must iterate
every sample of every split from its own shards, decode each view to a 512x512 image and the point cloud to
(2048, 3), and every member must be the release's file byte for byte. Shards are bounded, deterministic, and a
bad release is refused without leaving a shard behind.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import tarfile
from pathlib import Path

import pytest

from cadforge.geometry.view_set import VIEW_NAMES
from cadforge.release.export_webdataset import WebDatasetExportError, member_suffix, write_webdataset
from cadforge.release.layout import SPLITS, split_list_path
from cadforge.release.spec import ReleaseSpec

wds = pytest.importorskip("webdataset")

BIG = 1 << 30


@pytest.fixture(scope="module")
def release(shared_release) -> Path:
    return shared_release(ReleaseSpec(samples=10, seed=7))  # one generation for the loader and webdataset tests


@pytest.fixture(scope="module")
def export(release, tmp_path_factory):
    out = tmp_path_factory.mktemp("wds_out") / "export"
    out.mkdir()
    return out, write_webdataset(release, out, max_shard_bytes=BIG)


def _split_relpaths(release: Path, split: str) -> list[str]:
    return (release / split_list_path(split)).read_text().split()


def test_webdataset_iterates_every_sample_of_each_split(release, export):
    out, result = export
    assert result.samples == 10 and sorted(out.iterdir()) == sorted(result.shards)
    assert result.total_bytes == sum(p.stat().st_size for p in result.shards)
    for split in SPLITS:
        relpaths = _split_relpaths(release, split)
        urls = [str(p) for p in result.shards if p.name.startswith(f"{split}-")]
        assert bool(urls) == bool(relpaths)
        if not urls:
            continue
        seen = []
        for sample in wds.WebDataset(urls, shardshuffle=False, empty_check=False).decode("pil"):
            key = sample["__key__"]
            folder = release / next(r for r in relpaths if r.endswith(key))
            meta = json.loads((folder / "metadata.json").read_text())
            assert sample["json"]["sample_id"] == key == meta["sample_id"]
            for view in VIEW_NAMES:
                assert sample[view].size == (512, 512)
            assert sample["npz"]["points"].shape == (2048, 3)
            assert sample["npz"]["face_ids"].shape == (2048,)
            assert hashlib.sha256(sample["step"]).hexdigest() == meta["hashes"]["step"]
            assert sample["py"] == (folder / "program.py").read_bytes()  # webdataset leaves .py undecoded
            assert sample["txt"] == (folder / "training_ir.txt").read_text()
            assert sample["tree.json"] == json.loads((folder / "feature_tree.json").read_text())
            assert sample["descriptions.json"]["caption"]
            if (folder / "model.glb").is_file():
                assert sample["glb"] == (folder / "model.glb").read_bytes()
            seen.append(key)
        assert seen == [r.rsplit("/", 1)[-1] for r in relpaths]


def test_members_are_the_listed_files_with_fixed_headers(release, export):
    _, result = export
    with tarfile.open(result.shards[0]) as tar:
        members = tar.getmembers()
    assert all(m.mtime == 0 and m.uid == 0 and m.gid == 0 and m.uname == "" and m.mode == 0o644 for m in members)
    first = _split_relpaths(release, result.shards[0].name.split("-")[0])[0]
    meta = json.loads((release / first / "metadata.json").read_text())
    key = meta["sample_id"]
    names = [m.name for m in members if m.name.startswith(key + ".")]
    expected = sorted([f"{key}.json", *(f"{key}.{member_suffix(f['path'])}" for f in meta["files"])])
    assert names == expected and len(expected) == len(meta["files"]) + 1


def test_shards_are_bounded_and_deterministic(release, export, tmp_path):
    _, whole = export
    largest = max(p.stat().st_size for p in whole.shards)
    bound = 700_000
    out = tmp_path / "small"
    try:
        small = write_webdataset(release, out, max_shard_bytes=bound)
    except ValueError as err:  # one sample alone needs more than the bound: say so, and pick a larger one
        assert "max_shard_bytes" in str(err)
        bound = 2_000_000
        shutil.rmtree(out)
        small = write_webdataset(release, out, max_shard_bytes=bound)
    assert largest > bound and len(small.shards) > len(whole.shards)
    assert all(p.stat().st_size <= bound for p in small.shards)
    assert small.samples == whole.samples
    keys = [s["__key__"] for s in wds.WebDataset([str(p) for p in small.shards], shardshuffle=False)]
    assert len(keys) == len(set(keys)) == 10
    again = write_webdataset(release, tmp_path / "again", max_shard_bytes=bound)
    assert [p.name for p in again.shards] == [p.name for p in small.shards]
    assert all(a.read_bytes() == b.read_bytes() for a, b in zip(again.shards, small.shards, strict=True))


def test_bad_input_is_refused_without_leaving_shards(release, tmp_path):
    with pytest.raises(ValueError, match="max_shard_bytes"):
        write_webdataset(release, tmp_path / "tiny", max_shard_bytes=10_000)
    assert not list((tmp_path / "tiny").glob("*"))
    with pytest.raises(FileNotFoundError, match="no such release"):
        write_webdataset(tmp_path / "missing", tmp_path / "o1", max_shard_bytes=BIG)
    broken = tmp_path / "broken"
    shutil.copytree(release, broken)
    last = _split_relpaths(broken, "test")[-1]
    (broken / last / "program.py").write_text("# altered\n")
    with pytest.raises(WebDatasetExportError, match=r"program\.py does not match its sha256"):
        write_webdataset(broken, tmp_path / "o2", max_shard_bytes=BIG)
    assert not list((tmp_path / "o2").glob("*"))
