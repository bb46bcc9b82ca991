"""The crash-point matrix of ``cadforge generate``: SIGKILL at every step of a commit and of packaging.

For each seed, ``cadforge generate`` runs as a subprocess with the test-only hook
``CADFORGE_CRASH_AT=<point>:<n>`` (:mod:`cadforge.crashpoint`) once per point, in commit-then-package
order: each run must die by SIGKILL at its point, leave no partial sample folder in place and no
file of mode 0600, and the next run (the same command, with the next point) resumes. The last run
has no hook. The resumed release must then equal an uninterrupted run of the same command byte for
byte, file by file, over the whole tree; only these are masked, as they hold wall times by design:
the ``timings`` object of each ``metadata.json``, ``worker_seconds`` and ``stage_seconds_mean`` of
``scheduler_report.json``, and the wall times / worker names of the SQLite state (whose other rows are
compared). No temporary file may be left and ``verify`` must be clean. Which occurrence of each point
is hit varies with the seed, so different samples and files are caught mid-commit.

A SIGKILL keeps the page cache, so it cannot show a missing fsync: :func:`test_commit_fsyncs_before_and_after_the_rename`
and :func:`test_packaging_fsyncs_every_file_and_folder` trace the fsyncs and renames instead. The
replacement of an existing folder (aside rename or exchange) is killed between its renames in
``tests/test_fsio.py``; here a resume also meets an aside folder left by such a kill.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import signal
import sqlite3
import stat
import subprocess
import sys
import time
from functools import partial
from pathlib import Path

import pytest

from bench.stack import proc_stats
from cadforge import fsio
from cadforge.crashpoint import ENV
from cadforge.release.engine import verified_metadata
from cadforge.release.verify import verify_release
from tests import cli_zygote

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = 6
SEEDS = (1, 2, 3)
ARGS = ("--samples", str(SAMPLES), "--splits", "50,25,25", "--workers", "1", "--points", "16", "--image-size", "64", "--no-progress")


def _chain(k: int) -> list[tuple[str, int]]:
    """The crash points of seed number ``k`` in the order a run reaches them, with the occurrence to kill at."""
    return [("commit.staged", 1 + (k == 0)), ("commit.fsynced", 1 + (k == 1)), ("commit.renamed", 1 + (k == 2)),
            ("commit.synced", 1), ("commit.recorded", 1),
            ("fsio.written", (1, 3, 4)[k]),   # a Parquet file (its siblings' temporaries open) / the manifest
            ("package.file", (2, 5, 16)[k]),     # after the quality report / a split / the Croissant file
            ("package.done", 1)]


def _generate(out: Path, seed: int, crash: str | None = None, fresh: bool = False) -> subprocess.CompletedProcess:
    """``cadforge generate`` in a session of its own: forked by the warm server of :mod:`tests.cli_zygote`, or
    (``fresh``) a new interpreter, with its own hash seed, as the references are (so comparing a resumed
    release with its reference also compares two interpreters)."""
    env = {k: v for k, v in os.environ.items() if k != ENV}
    if crash:
        env[ENV] = crash
    args = ["generate", "--out", str(out), "--seed", str(seed), *ARGS]
    start = (partial(subprocess.Popen, [sys.executable, "-m", "cadforge.cli", *args]) if fresh
             else partial(cli_zygote.popen, args))
    proc = start(cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        stdout, stderr = proc.communicate(timeout=600)
    finally:
        _kill_session(proc.pid)  # pool workers outlive a killed main process; a power cut takes them all
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


def _kill_session(sid: int) -> None:
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        left = [pid for pid, f in proc_stats() if int(f[3]) == sid and f[0] != "Z"]  # same session, alive
        if not left:
            return
        for pid in left:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        time.sleep(0.05)
    raise AssertionError(f"processes of session {sid} survive SIGKILL")


_MASKS = {"scheduler_report.json": re.compile(rb'("(?:worker_seconds|stage_seconds_mean)": )\{[^{}]*\}')}
_TIMINGS = re.compile(rb'("timings": )\{[^{}]*\}')


def _digest(rel: str, data: bytes) -> str:
    if rel in _MASKS:
        data = _MASKS[rel].sub(rb"\1{}", data)
    elif rel.endswith("/metadata.json"):
        data = _TIMINGS.sub(rb"\1{}", data)
    return hashlib.sha256(data).hexdigest()


def _state_rows(root: Path) -> dict:
    db = sqlite3.connect(root / ".cadforge" / "state.sqlite")
    try:
        return {"release": db.execute("SELECT spec, status FROM release").fetchall(),
                "slots": db.execute("SELECT * FROM slots ORDER BY slot").fetchall(),
                "attempts": db.execute("SELECT slot, attempt, template, seed, outcome, message FROM attempts "
                                       "ORDER BY slot, attempt").fetchall(),
                "signatures": db.execute("SELECT * FROM signatures ORDER BY signature").fetchall(),
                "samples": db.execute("SELECT slot, sample_id, relpath, level, template, category, attempt, seed, "
                                      "signature, hashes FROM samples ORDER BY slot").fetchall()}
    finally:
        db.close()


def _tree(root: Path) -> dict[str, str]:
    """Every path under ``root`` with its (masked) sha256; folders as ``"dir"``; the state compared apart."""
    out: dict[str, str] = {}
    for path in sorted(root.rglob("*")):
        rel = path.relative_to(root).as_posix()
        if rel.startswith(".cadforge/state.sqlite") or (rel == ".staging" and not any(path.iterdir())):
            continue  # the state: _state_rows; an empty staging folder exists only while candidates ran
        out[rel] = "dir" if path.is_dir() else _digest(rel, path.read_bytes())
    return out


def _check_crashed(out: Path) -> None:
    """What a kill may leave: staging and temporaries, never a partial folder in place nor a 0600 file."""
    for folder in out.glob("shard_*/*"):
        if not fsio._ASIDE_RE.match(folder.name):
            assert verified_metadata(folder) is not None, f"partial sample folder in place: {folder}"
    for path in out.rglob("*"):
        if path.is_file() and not path.name.startswith(".") and ".staging" not in path.parts:
            mode = stat.S_IMODE(path.stat().st_mode)
            assert mode & 0o044 == 0o044, f"{path} has mode {mode:o} under umask 022"


@pytest.fixture(scope="module")
def references(tmp_path_factory):
    """The uninterrupted release of each seed, made once for the module."""
    made: dict[int, Path] = {}

    def get(seed: int) -> Path:
        if seed not in made:
            out = tmp_path_factory.mktemp("reference") / f"seed{seed}"
            res = _generate(out, seed, fresh=True)
            assert res.returncode == 0, res.stderr[-3000:]
            made[seed] = out
        return made[seed]

    return get


@pytest.fixture(autouse=True)
def _umask_022():
    old = os.umask(0o022)
    yield
    os.umask(old)


@pytest.mark.parametrize("k", range(len(SEEDS)), ids=[f"seed{s}" for s in SEEDS])
def test_crash_at_every_point_then_resume_is_byte_identical(tmp_path, references, k):
    seed = SEEDS[k]
    out = tmp_path / "release"
    for point, n in _chain(k):
        res = _generate(out, seed, f"{point}:{n}")
        assert res.returncode == -signal.SIGKILL, f"{point}:{n} was not reached (rc {res.returncode}): {res.stderr[-2000:]}"
        _check_crashed(out)
        if point == "commit.renamed" and k == 0:
            # as if a replacement of the unrecorded folder died after moving it aside: the resume must put it back
            recorded = {row[2] for row in _state_rows(out)["samples"]}
            (folder,) = [p for p in out.glob("shard_*/cf_*") if f"{p.parent.name}/{p.name}" not in recorded]
            os.rename(folder, fsio.aside_name(folder))
        if point == "commit.synced" and k == 1:
            # an aside beside the folder that replaced it: the resume must remove it
            folder = max(p for p in out.glob("shard_*/cf_*"))
            shutil.copytree(folder, fsio.aside_name(folder))
    res = _generate(out, seed)
    assert res.returncode == 0, res.stderr[-3000:]
    reference = references(seed)
    got, want = _tree(out), _tree(reference)
    assert sorted(got) == sorted(want), (sorted(set(got) - set(want)), sorted(set(want) - set(got)))
    assert [p for p in want if got[p] != want[p]] == []
    assert _state_rows(out) == _state_rows(reference)
    assert not any(fsio._TEMP_RE.match(p.name) or fsio._ASIDE_RE.match(p.name) for p in out.rglob("*"))
    report = verify_release(out)
    assert report["ok"], report["problems"]


# fsync traces ---------------------------------------------------------------------------------
class _Trace:
    """Records os.fsync (by path), os.rename and os.replace, in order, from every thread."""

    def __init__(self, monkeypatch):
        self.events: list[tuple[str, str, str]] = []
        real_fsync, real_rename, real_replace = os.fsync, os.rename, os.replace

        def fsync(fd):
            self.events.append(("fsync", os.readlink(f"/proc/self/fd/{fd}"), ""))
            return real_fsync(fd)

        def rename(src, dst, *a, **kw):
            real_rename(src, dst, *a, **kw)
            self.events.append(("rename", os.fspath(src), os.fspath(dst)))

        def replace(src, dst, *a, **kw):
            real_replace(src, dst, *a, **kw)
            self.events.append(("rename", os.fspath(src), os.fspath(dst)))

        monkeypatch.setattr(os, "fsync", fsync)
        monkeypatch.setattr(os, "rename", rename)
        monkeypatch.setattr(os, "replace", replace)

    def index(self, kind: str, a: str, b: str = "", after: int = -1) -> int:
        for i, event in enumerate(self.events):
            if i > after and event[0] == kind and event[1] == a and (not b or event[2] == b):
                return i
        raise AssertionError(f"no {kind} {a} {b} after event {after}: {self.events}")


def test_commit_fsyncs_before_and_after_the_rename(tmp_path, monkeypatch):
    from cadforge.release.execution import commit_sample, staging_path

    root = tmp_path / "release"
    staging = staging_path(root, 7, 0)
    for rel in ("metadata.json", "model.step", "images/canonical/front.png", "text/descriptions.json"):
        (staging / rel).parent.mkdir(parents=True, exist_ok=True)
        (staging / rel).write_text(rel)
    tree = [str(p) for p in staging.rglob("*")] + [str(staging)]
    trace = _Trace(monkeypatch)
    final = commit_sample(root, staging, 7)
    moved = trace.index("rename", str(staging), str(final))
    for path in tree:
        assert trace.index("fsync", path) < moved, f"{path} not fsynced before the rename"
    trace.index("fsync", str(final.parent), after=moved)  # the rename itself is made durable
    # a second commit onto the same slot replaces the folder without a gap, and is durable too
    again = staging_path(root, 7, 1)
    shutil.copytree(final, again)
    (again / "model.step").write_text("v2")
    trace.events.clear()
    commit_sample(root, again, 7)
    assert (final / "model.step").read_text() == "v2" and len(list(final.parent.iterdir())) == 1
    assert any(e[0] == "fsync" and e[1] == str(final.parent) for e in trace.events)


def test_packaging_fsyncs_every_file_and_folder(tmp_path, references, monkeypatch):
    from cadforge.release.packager import package_release
    from cadforge.release.planner import Planner
    from cadforge.release.spec import ReleaseSpec
    from cadforge.release.sqlite_store import SqliteReleaseStore

    root = tmp_path / "release"
    shutil.copytree(references(SEEDS[0]), root)
    for name in ("dataset_manifest.json", "quality_report.json", "splits", "parquet", "schema", "vocab"):
        path = root / name
        shutil.rmtree(path) if path.is_dir() else path.unlink()
    state = SqliteReleaseStore(root / ".cadforge" / "state.sqlite")
    try:
        spec = ReleaseSpec.model_validate_json(state.stored_spec())
        samples, attempts = state.samples(), state.attempts()
    finally:
        state.close()
    trace = _Trace(monkeypatch)
    summary = package_release(root, spec, samples, attempts, Planner(spec).targets)
    for rel in summary["files"]:
        dest = str(root / rel)
        moved = next(i for i, e in enumerate(trace.events) if e[0] == "rename" and e[2] == dest)
        assert trace.index("fsync", trace.events[moved][1]) < moved, f"{rel} not fsynced before its rename"
        trace.index("fsync", str((root / rel).parent), after=moved)  # its folder, after the rename
    last_root_fsync = max(i for i, e in enumerate(trace.events) if e == ("fsync", str(root), ""))
    for folder in ("splits", "parquet", "schema", "vocab"):  # created anew: their entries in the root are durable
        first_in = next(i for i, e in enumerate(trace.events) if e[0] == "rename" and e[2].startswith(f"{root}/{folder}/"))
        assert last_root_fsync > first_in, f"{folder}/ was created but the root was not fsynced after it"
    assert verify_release(root)["ok"]
