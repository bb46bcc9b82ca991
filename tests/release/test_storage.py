"""Releases on object storage: ``cadforge generate --out s3://...`` against a real S3 server (SeaweedFS).

One small release (4 samples, 16 points, 64 px views) is generated into a bucket and, with the same
arguments, into a local folder: every sample file and every packaged file is byte-identical (``metadata.json``
but its timings; the scheduler report, a record of the run, left out), ``cadforge verify``, ``stats`` and
``export`` read the URL. A run killed between a sample's upload and its record, with the server restarted
before the resume, leaves no orphan: the uploaded sample is adopted (its hashes verify), or removed when it
was tampered with, and the release completes identical to the local one.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import signal
import subprocess
import sys
import uuid
from functools import partial
from pathlib import Path

import pytest

from cadforge.crashpoint import ENV
from cadforge.errors import ReleaseFolderError
from cadforge.release.embedded import generate_release
from cadforge.release.export import export_release
from cadforge.release.spec import ReleaseSpec
from cadforge.release.storage import ObjectStorage, list_files, release_path, storage_for
from cadforge.release.verify import verify_release
from tests import cli_zygote
from tests.storage_fixtures import s3_server  # noqa: F401 - the session fixture

ROOT = Path(__file__).resolve().parents[2]
ARGS = ("--samples", "4", "--seed", "11", "--splits", "50,25,25", "--workers", "1", "--points", "16",
        "--image-size", "64", "--date", "2026-01-01", "--no-progress")
_TIMINGS = re.compile(rb'("timings": )\{[^{}]*\}')


def _cli(*args: str, crash: str | None = None, timeout: float = 300, fresh: bool = False) -> subprocess.CompletedProcess[str]:
    """``cadforge ARGS`` in its own process group, which is killed afterwards (pool workers of a killed run):
    forked by the warm server of :mod:`tests.cli_zygote`, or (``fresh``) a new interpreter, as the local
    reference release is made (the bucket releases compared with it come from another interpreter)."""
    env = {k: v for k, v in os.environ.items() if k != ENV}
    if crash:
        env[ENV] = crash
    start = (partial(subprocess.Popen, [sys.executable, "-m", "cadforge.cli", *args]) if fresh
             else partial(cli_zygote.popen, args))
    proc = start(cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        stdout, stderr = proc.communicate(timeout=timeout)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


def _generate(out: str, state: Path | None = None, crash: str | None = None,
              fresh: bool = False) -> subprocess.CompletedProcess[str]:
    extra = ("--state", str(state)) if state is not None else ()
    return _cli("generate", "--out", out, *ARGS, *extra, crash=crash, fresh=fresh)


def _digests(location: str) -> dict[str, str]:
    """sha256 of every file of a release but its state and scheduler report; metadata.json without timings,
    quality_report.json without the statistics that ``cadforge stats`` adds."""
    root = release_path(location)
    out = {}
    for rel in list_files(root):
        if rel.startswith(".cadforge/") or rel == "scheduler_report.json":
            continue
        data = (root / rel).read_bytes()
        if rel.endswith("/metadata.json"):
            data = _TIMINGS.sub(rb"\1{}", data)
        elif rel == "quality_report.json":
            report = json.loads(data)
            report.pop("statistics", None)
            data = json.dumps(report, sort_keys=True).encode()
        out[rel] = hashlib.sha256(data).hexdigest()
    return out


@pytest.fixture(scope="module")
def bucket(s3_server) -> str:  # noqa: F811
    import s3fs

    name = f"cf-{uuid.uuid4().hex[:10]}"
    s3fs.S3FileSystem(endpoint_url=s3_server.endpoint).mkdir(name)
    return f"s3://{name}"


@pytest.fixture(scope="module")
def local_release(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("local") / "release"
    done = _generate(str(out), fresh=True)
    assert done.returncode == 0, done.stderr[-2000:]
    return out


@pytest.fixture(scope="module")
def bucket_release(bucket, tmp_path_factory) -> str:
    url = f"{bucket}/release"
    done = _generate(url, state=tmp_path_factory.mktemp("state"))
    assert done.returncode == 0, done.stderr[-2000:]
    summary = json.loads(done.stdout)
    assert summary["complete"] and summary["out"] == url
    return url


def test_release_on_a_bucket_is_byte_identical_to_a_local_one(bucket_release, local_release):
    remote, local = _digests(bucket_release), _digests(str(local_release))
    assert any(rel.endswith("/model.step") for rel in remote) and "parquet/train.parquet" in remote
    assert remote == local
    store = storage_for(bucket_release)
    assert isinstance(store, ObjectStorage)
    assert store.exists(".cadforge/state.sqlite")  # the state is uploaded beside the release
    assert not store.exists(".staging")


def test_verify_reads_the_bucket_and_finds_tampering(bucket_release, bucket):
    done = _cli("verify", bucket_release)
    assert done.returncode == 0, done.stdout[-2000:]
    report = json.loads(done.stdout)
    assert report["ok"] and report["samples"] == 4 and report["checks"]["files_hashed"] > 40
    # a copy of the release with one altered file and one stray object: verify must say so
    copy = storage_for(f"{bucket}/tampered")
    assert isinstance(copy, ObjectStorage)
    copy.fs.copy(storage_for(bucket_release).key(""), copy.key(""), recursive=True)
    copy.fs.pipe_file(copy.key("shard_0000/cf_0000001/program.py"), b"# altered\n")
    copy.fs.pipe_file(copy.key("shard_0000/cf_0000001/extra.txt"), b"stray")
    bad = verify_release(copy.location)
    assert not bad["ok"]
    problems = bad["problems"]
    assert any("program.py sha256 mismatch" in p for p in problems), problems
    assert any("unlisted file extra.txt" in p for p in problems), problems


def test_stats_and_export_read_the_bucket(bucket_release, tmp_path):
    done = _cli("stats", bucket_release, "--json")
    assert done.returncode == 0, done.stderr[-2000:]
    assert json.loads(done.stdout)["totals"]["samples"] == 4
    report = json.loads((release_path(bucket_release) / "quality_report.json").read_text())
    assert report["statistics"]["totals"]["samples"] == 4 and "completeness" in report  # merged, keys kept
    wds = _cli("export", bucket_release, str(tmp_path / "wds"), "--to", "webdataset")
    assert wds.returncode == 0, wds.stderr[-2000:]
    assert json.loads(wds.stdout)["rows"] == 4
    assert export_release(bucket_release, "hf", tmp_path / "hf").rows == 4


def test_kill_between_upload_and_record_then_server_restart_loses_nothing(bucket, local_release, s3_server,  # noqa: F811
                                                                           tmp_path):
    url, state = f"{bucket}/crash", tmp_path / "state"
    killed = _generate(url, state, crash="commit.synced:2")  # the 2nd sample uploaded whole, not recorded
    assert killed.returncode == -9, killed.stderr[-2000:]
    store = storage_for(url)
    assert len([e for _, is_dir, es in store.shard_entries() if is_dir for e in es]) == 2
    s3_server.stop()  # the server restarted between the two runs keeps every object
    s3_server.start()
    resumed = _generate(url, state)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    summary = json.loads(resumed.stdout)
    assert summary["adopted"] == 1 and summary["removed"] == 0 and summary["complete"]
    assert _digests(url) == _digests(str(local_release))
    assert _cli("verify", url).returncode == 0


def test_a_tampered_or_partial_upload_without_a_row_is_removed(bucket, local_release, tmp_path):
    url, state = f"{bucket}/tamper", tmp_path / "state"
    killed = _generate(url, state, crash="commit.synced:1")
    assert killed.returncode == -9
    store = storage_for(url)
    assert isinstance(store, ObjectStorage)
    (slot_rel,) = [f"{s}/{e}" for s, is_dir, es in store.shard_entries() if is_dir for e, _ in es]
    store.fs.pipe_file(store.key(f"{slot_rel}/program.py"), b"# tampered\n")
    # and a partial upload (files but no metadata.json) of another slot, as a kill mid-upload leaves
    partial = next(f"shard_0000/cf_{slot:07d}" for slot in (3, 4) if f"shard_0000/cf_{slot:07d}" != slot_rel)
    store.fs.pipe_file(store.key(f"{partial}/model.step"), b"partial")
    resumed = _generate(url, state)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    summary = json.loads(resumed.stdout)
    assert summary["adopted"] == 0 and summary["removed"] == 2 and summary["complete"]
    assert _digests(url) == _digests(str(local_release))


def test_a_url_holding_other_objects_is_refused(bucket, tmp_path):
    store = storage_for(f"{bucket}/foreign")
    assert isinstance(store, ObjectStorage)
    store.fs.pipe_file(store.key("notes.txt"), b"not a release")
    with pytest.raises(ReleaseFolderError, match="holds no cadforge release"):
        generate_release(store.location, ReleaseSpec(samples=4, splits=(50, 25, 25)), state=tmp_path / "state")
    assert list_files(store.root) == {"notes.txt": 13}  # nothing written
    assert not (tmp_path / "state" / ".cadforge").exists()
