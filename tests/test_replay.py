"""``cadforge replay`` reproduces a release sample's files byte for byte (issue 14, item 8)."""

from __future__ import annotations

import json

import pytest

from cadforge.release.embedded import generate_release
from cadforge.release.spec import ReleaseSpec

POINTS = 512


@pytest.fixture(scope="module")
def release(tmp_path_factory):
    out = tmp_path_factory.mktemp("replay") / "release"
    generate_release(out, ReleaseSpec(samples=3, seed=3, point_count=POINTS, splits=(100, 0, 0)), workers=1, progress=False)
    samples = sorted(out.glob("shard_*/cf_*"))
    assert len(samples) == 3
    return samples


def test_replay_of_a_sample_folder_gives_its_files_byte_for_byte(tmp_path, cli, release):
    for sample in release:
        meta = json.loads((sample / "metadata.json").read_text())
        out = tmp_path / sample.name
        res = cli("replay", sample, "--out", out)
        assert res.returncode == 0, res.stderr
        summary = json.loads(res.stdout)
        assert (summary["seed"], summary["points"], summary["product"]) == (meta["seed"], POINTS, meta["template"])
        for name in ("point_cloud.npz", "model.step"):
            assert (out / name).read_bytes() == (sample / name).read_bytes(), (sample.name, name)


def test_replay_of_the_tree_with_the_recorded_seed_and_count(tmp_path, cli, release):
    """The tree file with --seed/--points gives the same cloud (the STEP differs only in its product name)."""
    sample = release[0]
    meta = json.loads((sample / "metadata.json").read_text())
    out = tmp_path / "r"
    res = cli("replay", sample / "feature_tree.json", "--out", out, "--seed", meta["seed"], "--points", POINTS)
    assert res.returncode == 0, res.stderr
    assert (out / "point_cloud.npz").read_bytes() == (sample / "point_cloud.npz").read_bytes()
    res = cli("replay", sample / "feature_tree.json", "--out", tmp_path / "other", "--seed", meta["seed"] + 1,
              "--points", POINTS)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "other" / "point_cloud.npz").read_bytes() != (sample / "point_cloud.npz").read_bytes()


def test_replay_of_a_folder_that_is_not_a_sample(tmp_path, cli):
    folder = tmp_path / "not_a_sample"
    folder.mkdir()
    res = cli("replay", folder, "--out", tmp_path / "out")
    assert res.returncode == 2
    assert "not a release sample" in res.stderr and "metadata.json" in res.stderr
    assert not (tmp_path / "out").exists()
