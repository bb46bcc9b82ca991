"""The embedded release pipeline: verify, determinism across worker counts, kill -9 and resume,
sandboxed hostile candidates, point clouds on the solid, bad input to the CLI."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cadforge.release.embedded import generate_release
from cadforge.release.planner import level_targets
from cadforge.release.records import AttemptOutcome, Candidate
from cadforge.release.sample import produce_sample
from cadforge.release.spec import ReleaseSpec
from cadforge.release.verify import verify_release

ROOT = Path(__file__).resolve().parents[2]


def _manifest(root: Path) -> dict:
    return json.loads((root / "dataset_manifest.json").read_text())


@pytest.fixture(scope="module")
def release_30(tmp_path_factory):
    out = tmp_path_factory.mktemp("rel") / "r30"
    summary = generate_release(out, ReleaseSpec(samples=30, seed=11), workers=2, progress=False)
    return out, summary


def test_largest_remainder_quotas():
    assert level_targets(100, (3, 17, 55, 25)) == {1: 3, 2: 17, 3: 55, 4: 25}
    assert level_targets(30, (3, 17, 55, 25)) == {1: 1, 2: 5, 3: 17, 4: 7}  # .5 tie goes to the lower level
    assert sum(level_targets(7, (3, 17, 55, 25)).values()) == 7


def test_30_samples_with_2_workers_verify(release_30):
    out, summary = release_30
    assert summary.complete and summary.accepted == summary.targets
    report = verify_release(out)
    assert report["ok"], report["problems"]
    manifest = _manifest(out)
    assert len(manifest["samples"]) == 30
    levels = {}
    for s in manifest["samples"]:
        levels[s["level"]] = levels.get(s["level"], 0) + 1
    assert levels == {int(k): v for k, v in level_targets(30, (3, 17, 55, 25)).items() if v}


def test_points_lie_on_the_solid_and_cover_faces(release_30):
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape
    from OCP.gp import gp_Pnt

    from cadforge.cad.validity import mass_properties
    from cadforge.geometry.pointcloud import face_map
    from cadforge.geometry.step import read_step

    out, _ = release_30
    for entry in _manifest(out)["samples"][:4]:
        folder = out / entry["relpath"]
        solid = read_step(folder / "model.step")
        cloud = np.load(folder / "point_cloud.npz")
        assert cloud["points"].shape == (2048, 3) and cloud["points"].dtype == np.float32
        assert np.allclose(np.linalg.norm(cloud["normals"], axis=1), 1.0, atol=1e-5)
        faces = face_map(solid)
        diag = solid.BoundingBox().DiagonalLength
        for i in range(0, 2048, 16):
            p = cloud["points"][i]
            face = faces[int(cloud["face_ids"][i])]
            dist = BRepExtrema_DistShapeShape(face, BRepBuilderAPI_MakeVertex(gp_Pnt(*map(float, p))).Vertex())
            assert dist.Value() < 1e-6 * diag + 1e-5  # float32 storage of the coordinates
        total = mass_properties(solid)["area"]
        present = set(cloud["face_ids"].tolist())
        for fid, face in enumerate(faces):
            if mass_properties(type(solid)(face))["area"] > 0.01 * total:
                assert fid in present


def test_one_and_two_workers_give_identical_hashes(tmp_path, release_30):
    out2, _ = release_30
    out1 = tmp_path / "r1"
    generate_release(out1, ReleaseSpec(samples=30, seed=11), workers=1, progress=False)
    a, b = _manifest(out1)["samples"], _manifest(out2)["samples"]
    assert [s["hashes"] for s in a] == [s["hashes"] for s in b]
    for name in ("splits/train.txt", "splits/test.txt", "dataset_manifest.json"):
        assert (out1 / name).read_bytes() == (out2 / name).read_bytes(), name


def test_kill_and_resume(tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "cadforge.cli", "generate", "--out", str(out), "--samples", "24", "--seed", "5",
           "--workers", "2", "--no-progress"]
    rng = random.Random(3)
    kills = 0
    for _ in range(12):
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        time.sleep(rng.uniform(1.5, 4.0))
        if proc.poll() is not None:
            break
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        kills += 1
        partial = [p for p in out.glob("shard_*/*") if not (p / "metadata.json").exists()]
        assert partial == []  # never a partial sample folder in place
        if kills >= 5:
            break
    assert kills >= 5
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    report = verify_release(out)
    assert report["ok"], report["problems"]
    manifest = _manifest(out)
    assert len(manifest["samples"]) == 24
    assert not (out / ".staging").exists() or not any((out / ".staging").iterdir())
    counts = {}
    for s in manifest["samples"]:
        counts[s["level"]] = counts.get(s["level"], 0) + 1
    assert counts == {k: v for k, v in level_targets(24, (3, 17, 55, 25)).items() if v}
    # the resumed release equals an uninterrupted one
    clean = tmp_path / "clean"
    generate_release(clean, ReleaseSpec(samples=24, seed=5), workers=2, progress=False)
    assert [s["hashes"] for s in _manifest(clean)["samples"]] == [s["hashes"] for s in manifest["samples"]]


def hostile_producer(candidate: Candidate, spec_json: str, staging: str) -> AttemptOutcome:
    """Test producer: slots 2, 3 and 4 misbehave on their first attempt like a broken kernel would."""
    if candidate.attempt == 0:
        if candidate.slot == 2:
            import ctypes

            ctypes.string_at(0)  # segfault
        if candidate.slot == 3:
            signal.signal(signal.SIGALRM, signal.SIG_IGN)
            while True:
                pass
        if candidate.slot == 4:
            block = bytearray(10 * 1024**3)  # 10 GB
            block[-1] = 1
    return produce_sample(candidate, spec_json, staging)


def test_sandbox_contains_crash_hang_and_memory(tmp_path):
    spec = ReleaseSpec(samples=6, seed=2, timeout_s=15.0, memory_mb=1500, splits=(50, 25, 25))
    out = tmp_path / "hostile"
    summary = generate_release(out, spec, workers=2, progress=False, producer=hostile_producer)
    assert summary.complete, summary
    from cadforge.release.sqlite_store import SqliteReleaseStore

    state = SqliteReleaseStore(out / ".cadforge" / "state.sqlite")
    reasons = {(a["slot"], a["attempt"]): a["outcome"] for a in state.attempts()}
    state.close()
    assert reasons[(2, 0)] == "crash"
    assert reasons[(3, 0)] == "timeout"
    assert reasons[(4, 0)] == "oom"
    assert all(reasons[(s, 1)] == "accepted" for s in (2, 3, 4)), reasons
    report = json.loads((out / "scheduler_report.json").read_text())
    assert report["failures"]["crash"]["count"] == 1
    assert verify_release(out)["ok"]


def _cli(*args):
    from tests import cli_zygote  # a child of the warm cadforge server (test_kill_and_resume starts fresh ones)

    return cli_zygote.run(args, timeout=300)


@pytest.mark.parametrize("args, message", [
    (["--samples", "0"], "--samples must be at least 1"),
    (["--samples", "-3"], "--samples must be at least 1"),
    (["--samples", "5", "--quotas", "3,17,55,20"], "sum to 100"),
    (["--samples", "5", "--template", "no_such_family"], "unknown template(s): no_such_family"),
])
def test_generate_bad_input(tmp_path, args, message):
    out = tmp_path / "out"
    res = _cli("generate", "--out", out, "--no-progress", *args)
    assert res.returncode == 2, res.stderr
    assert message in res.stderr
    assert not out.exists()


def test_generate_refuses_a_different_release(tmp_path, release_30):
    out, _ = release_30
    before = (out / "dataset_manifest.json").read_bytes()
    res = _cli("generate", "--out", out, "--samples", "31", "--seed", "11", "--no-progress")
    assert res.returncode == 2 and "different release" in res.stderr
    other = tmp_path / "foreign"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    res = _cli("generate", "--out", other, "--samples", "3", "--splits", "100,0,0", "--no-progress")
    assert res.returncode == 2 and "holds no cadforge release" in res.stderr
    assert (out / "dataset_manifest.json").read_bytes() == before
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]
