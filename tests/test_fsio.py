"""cadforge.fsio: a crash mid-write leaves the old bytes, modes follow the umask, no temp is left,
folders are replaced without a moment in which the path is empty, and the crash hook parses."""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import threading

import pytest

from cadforge import crashpoint, fsio


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_write_replaces_and_leaves_no_temp(tmp_path):
    path = tmp_path / "sub" / "deeper" / "a.json"
    fsio.write_json(path, {"b": 1, "a": [1, 2]})
    assert path.read_text() == '{\n  "b": 1,\n  "a": [\n    1,\n    2\n  ]\n}\n'
    fsio.write_text(path, "new \ud800 text\n")
    assert path.read_bytes() == "new \ufffd text\n".encode()
    fsio.write_bytes(path, b"\x00\x01")
    assert path.read_bytes() == b"\x00\x01"
    assert sorted(p.name for p in path.parent.iterdir()) == ["a.json"]
    with pytest.raises(ValueError):
        fsio.write_json(path, {"x": float("nan")})
    assert path.read_bytes() == b"\x00\x01" and sorted(os.listdir(path.parent)) == ["a.json"]


def test_exception_mid_write_keeps_old_bytes(tmp_path):
    path = tmp_path / "f.txt"
    path.write_text("old")
    with pytest.raises(RuntimeError), fsio.atomic_write(path) as fh:
        fh.write("half of the new")
        raise RuntimeError("boom")
    assert path.read_text() == "old" and os.listdir(tmp_path) == ["f.txt"]


_KILL_MID_WRITE = """
import os, signal, sys
from cadforge import fsio
with fsio.atomic_write(sys.argv[1], "wb") as fh:
    fh.write(b"N" * 1_000_000)
    fh.flush()
    os.kill(os.getpid(), signal.SIGKILL)
"""


def test_sigkill_mid_write_keeps_old_bytes_and_the_temp_is_cleaned(tmp_path):
    path = tmp_path / "f.bin"
    path.write_bytes(b"old bytes")
    res = subprocess.run([sys.executable, "-c", _KILL_MID_WRITE, str(path)], capture_output=True)
    assert res.returncode == -signal.SIGKILL
    assert path.read_bytes() == b"old bytes"
    leftovers = [n for n in os.listdir(tmp_path) if n != "f.bin"]
    assert len(leftovers) == 1 and leftovers[0].startswith(".f.bin.tmp-")
    assert fsio.remove_stale_temps(tmp_path) == leftovers  # its writer is dead
    assert os.listdir(tmp_path) == ["f.bin"]


def test_remove_stale_temps_spares_live_writers(tmp_path):
    live = fsio.temp_name(tmp_path / "x")  # this process's own name: a writer at work
    live.write_bytes(b"")
    other = tmp_path / ".y.tmp-1-0-0"  # pid 1 is alive (init)
    other.write_bytes(b"")
    assert fsio.remove_stale_temps(tmp_path) == []
    assert live.exists() and other.exists()


@pytest.mark.parametrize("umask", [0o022, 0o027, 0o077])
def test_modes_follow_the_umask(tmp_path, umask):
    old = os.umask(umask)
    try:
        fsio.write_text(tmp_path / "new" / "a.txt", "x")
        with fsio.atomic_write(tmp_path / "b.bin", "wb") as fh:
            fh.write(b"y")
    finally:
        os.umask(old)
    assert _mode(tmp_path / "new" / "a.txt") == 0o666 & ~umask
    assert _mode(tmp_path / "b.bin") == 0o666 & ~umask
    assert _mode(tmp_path / "new") == 0o777 & ~umask


def test_concurrent_writers_never_share_a_temp(tmp_path):
    path = tmp_path / "shared.txt"
    errors = []

    def hammer(k: int) -> None:
        try:
            for i in range(50):
                fsio.write_text(path, f"{k}:{i}\n" * 100, fsync=False)
        except Exception as exc:  # noqa: BLE001
            errors.append(exc)

    threads = [threading.Thread(target=hammer, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    lines = set(path.read_text().splitlines())
    assert len(lines) == 1 and os.listdir(tmp_path) == ["shared.txt"]


def test_new_folders_are_fsynced_into_their_parent(tmp_path, monkeypatch):
    synced = []
    real = fsio.fsync_path
    monkeypatch.setattr(fsio, "fsync_path", lambda p: (synced.append(os.fspath(p)), real(p)))
    fsio.write_text(tmp_path / "a" / "b" / "c.txt", "x")
    assert synced == [str(tmp_path), str(tmp_path / "a"), str(tmp_path / "a" / "b")]


def _folder(path, text):
    (path / "inner").mkdir(parents=True)
    (path / "inner" / "f.txt").write_text(text)
    (path / "g.txt").write_text(text)
    return path


def _content(path):
    return {p.relative_to(path).as_posix(): p.read_text() for p in path.rglob("*") if p.is_file()}


@pytest.mark.parametrize("exchange", [True, False])
def test_replace_folder(tmp_path, exchange):
    final = _folder(tmp_path / "shard" / "cf", "old")
    new = _folder(tmp_path / "staging" / "cf.a1", "new")
    fsio.replace_folder(new, final, exchange=exchange)
    assert _content(final) == {"inner/f.txt": "new", "g.txt": "new"}
    assert os.listdir(tmp_path / "shard") == ["cf"] and os.listdir(tmp_path / "staging") == []
    fresh = _folder(tmp_path / "staging" / "cf2.a0", "fresh")
    fsio.replace_folder(fresh, tmp_path / "shard" / "cf2")
    assert _content(tmp_path / "shard" / "cf2")["g.txt"] == "fresh"


_KILL_IN_REPLACE = """
import sys
from pathlib import Path
from cadforge import fsio
fsio.replace_folder(Path(sys.argv[1]), Path(sys.argv[2]), exchange=sys.argv[3] == "1")
"""


@pytest.mark.parametrize("point,exchange", [("commit.aside", "0"), ("commit.renamed", "0"),
                                            ("commit.exchanged", "1")])
def test_a_crash_inside_replace_folder_never_loses_the_sample(tmp_path, point, exchange):
    """Killed between the renames, the slot holds the old or the new folder after recovery, complete."""
    final = _folder(tmp_path / "shard" / "cf", "old")
    new = _folder(tmp_path / "staging" / "cf.a1", "new")
    env = dict(os.environ, **{crashpoint.ENV: f"{point}:1"})
    res = subprocess.run([sys.executable, "-c", _KILL_IN_REPLACE, str(new), str(final), exchange], env=env,
                         capture_output=True)
    assert res.returncode == -signal.SIGKILL, res.stderr
    fsio.recover_asides(tmp_path / "shard")
    assert os.listdir(tmp_path / "shard") == ["cf"]
    content = _content(final)
    assert content in ({"inner/f.txt": "old", "g.txt": "old"}, {"inner/f.txt": "new", "g.txt": "new"})
    if point == "commit.aside":
        assert content["g.txt"] == "old"  # the new one never moved in: the old one is put back
    else:
        assert content["g.txt"] == "new"


def test_crash_point_parsing():
    assert crashpoint.parse("a:2, b") == {"a": 2, "b": 1}
    assert crashpoint.parse("") == {}
    for bad in ("a:x", "a:0", ":3"):
        with pytest.raises(ValueError):
            crashpoint.parse(bad)
