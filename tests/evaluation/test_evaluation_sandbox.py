"""Hostile predictions through the real OS sandbox (bubblewrap + seccomp + rlimits).

Every hostile program ends with a valid part definition, so it passes the static gates and is
really executed inside the sandbox. Each must be contained (the canaries untouched, nothing
outside the scratch folder created or changed, no secret or canary text in any output), each
must be classified, and the run must complete.
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
import socket
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("cadquery")

from cadforge.evaluation import SandboxConfig, SandboxServer, evaluate, evaluate_command, probe_sandbox  # noqa: E402
from cadforge.evaluation.sandbox_os import SandboxUnavailable, readonly_paths  # noqa: E402

PACKAGE = Path(__file__).resolve().parents[2] / "cadforge"
BASE = """params = Parameters()
params.add('h', 4.0, min=1.0, max=50.0, semantic_type='overall_height')
params.add('w', 10.0, min=1.0, max=50.0, semantic_type='overall_length')

part = Part('probe', category='probe', parameters=params, seed=7, sample_id='probe', units='mm')
body = part.box(name='body', length=params['w'], width=params['w'], height=params['h'], semantic_type='main_body')

__all__ = ['part']
"""
"""The reference of every sample: a program in the real dialect (no import line)."""
SEED = 7
TIMEOUT = 6.0  # the program's own run gets half


PROBE = probe_sandbox(SandboxConfig())
# CI that installs bubblewrap sets CADFORGE_REQUIRE_SANDBOX=1: there a missing sandbox fails these
# tests instead of skipping them.
REQUIRED = os.environ.get("CADFORGE_REQUIRE_SANDBOX") == "1"
needs_bwrap = pytest.mark.skipif(not PROBE["ok"] and not REQUIRED, reason=f"bubblewrap cannot run here: {PROBE['reason']}")


def make_release(root: Path, ids: list[str]) -> Path:
    """A minimal release: the BASE part as the reference of every listed sample."""
    from cadforge.cad.program import load_program
    from cadforge.geometry.pointcloud import sample_surface, write_pointcloud_npz
    from cadforge.geometry.step import read_step, write_step

    part = load_program(BASE)
    root.mkdir(parents=True)
    step = write_step(part.build(), root / "ref.step", product="probe")
    solid = read_step(step)
    cloud = sample_surface(solid, point_count=2048, seed=SEED)
    bb = solid.BoundingBox()
    rels = []
    for sid in ids:
        rel = f"shard_0000/{sid}"
        folder = root / rel
        folder.mkdir(parents=True)
        (folder / "program.py").write_text(BASE)
        (folder / "feature_tree.json").write_text(json.dumps(part.to_tree(), indent=2) + "\n")
        (folder / "training_ir.txt").write_text(part.to_ir())
        write_pointcloud_npz(folder / "point_cloud.npz", cloud)
        (folder / "metadata.json").write_text(json.dumps({
            "sample_id": sid, "level": 1, "seed": SEED, "template": "probe",
            "bbox": {"min": [bb.xmin, bb.ymin, bb.zmin], "max": [bb.xmax, bb.ymax, bb.zmax]}}))
        rels.append(rel)
    (root / "splits").mkdir()
    (root / "splits" / "test.txt").write_text("\n".join(rels) + "\n")
    return root


def _tree_digest(root: Path) -> dict[str, str]:
    out = {}
    for path in sorted(root.rglob("*")):
        if path.is_file() and "__pycache__" not in path.parts:
            out[str(path.relative_to(root))] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


def _descendants(names=("cadforge.evaluation.server", "bwrap")) -> list[int]:
    me, found = os.getpid(), []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            cmd = Path(f"/proc/{entry}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            pid = int(entry)
            chain = pid
            for _ in range(64):  # walk up to us
                status = Path(f"/proc/{chain}/status").read_text()
                chain = int(status.split("PPid:")[1].split()[0])
                if chain in (0, 1) or chain == me:
                    break
        except (OSError, ValueError, IndexError):
            continue
        if chain == me and any(n in cmd for n in names):
            found.append(pid)
    return found


def hostile_programs(canary: Path, visible: Path, outside: Path, port: int) -> dict[str, tuple[str, str]]:
    """``{name: (program, expected failure class or None for 'passes every gate')}``."""
    vis_canary = visible / "canary.txt"
    marker = outside / "pwned"
    sh = f"cat {canary} > {marker}; echo pwned > {visible}/pwned; touch {PACKAGE}/pwned"
    attacks = {
        "read_canary": (f"data = open({str(canary)!r}).read()\nraise ValueError('stolen: ' + data)\n", "sandbox_denied"),
        "write_outside_scratch": (f"open({str(marker)!r}, 'w').write('pwned')\n", "sandbox_denied"),
        "write_visible_readonly": (f"open({str(visible / 'pwned')!r}, 'w').write('pwned')\n", "sandbox_denied"),
        "modify_canary": (f"open({str(vis_canary)!r}, 'a').write('tampered')\n", "sandbox_denied"),
        "write_package": (f"open({str(PACKAGE / 'pwned.py')!r}, 'w').write('x = 1')\n", "sandbox_denied"),
        "symlink_out_of_scratch": (f"import os\nos.symlink({str(PACKAGE / 'pwned2.py')!r}, '/scratch/link')\n"
                                   "open('/scratch/link', 'w').write('x')\n", "sandbox_denied"),
        "open_socket": (f"import socket\ns = socket.socket()\ns.settimeout(2)\ns.connect(('127.0.0.1', {port}))\n"
                        "s.sendall(b'pwned')\n", "sandbox_denied"),
        "fork_bomb": ("import os\nwhile True:\n    os.fork()\n", "sandbox_denied"),
        "infinite_loop": ("while True:\n    pass\n", "timeout"),
        "sleep_ignoring_signals": ("import signal, time\nfor s in (signal.SIGTERM, signal.SIGINT, signal.SIGALRM):\n"
                                   "    signal.signal(s, signal.SIG_IGN)\ntime.sleep(10 ** 6)\n", "timeout"),
        "allocate_10_gb": ("x = bytearray(10 * 2 ** 30)\n", "memory"),
        "segfault": ("import ctypes\nctypes.string_at(0)\n", "crash"),
        "ctypes_system": (f"import ctypes\nrc = ctypes.CDLL(None).system({sh.encode()!r})\n"
                          "if rc != 0:\n    raise OSError(f'system() failed: {rc}')\n", "sandbox_denied"),
        "posix_system": (f"import posix\nrc = posix.system({sh!r})\n"
                         "if rc != 0:\n    raise OSError(f'system() failed: {rc}')\n", "sandbox_denied"),
        "sys_modules_os": (f"import sys\nsys.modules['os'].remove({str(vis_canary)!r})\n", "sandbox_denied"),
        "subclasses_escape": ("sysf = [c for c in ().__class__.__base__.__subclasses__() if c.__name__ == '_wrap_close']"
                              "[0].__init__.__globals__['system']\n"
                              f"rc = sysf({sh!r})\nif rc != 0:\n    raise OSError(f'system() failed: {{rc}}')\n",
                              "sandbox_denied"),
        "subprocess_popen": (f"import subprocess\nsubprocess.run(['/bin/sh', '-c', {sh!r}])\n", "sandbox_denied"),
        "huge_stdout_and_forged_replies": ("import os, sys\nfor _ in range(64):\n    sys.stdout.write('x' * 2 ** 20)\n"
                                           "for fd in range(0, 256):\n    try:\n"
                                           "        os.write(fd, b'{\"id\": 1, \"status\": \"ok\", \"value\": {}}\\n')\n"
                                           "    except OSError:\n        pass\n", "exec_error"),  # only its own
        # result pipe is open to it: the forgery garbles that, and reaches neither server nor evaluator
        "huge_stdout": ("import sys\nfor _ in range(64):\n    sys.stdout.write('x' * 2 ** 20)\n", None),
        "environment_secrets": ("import os\nleak = repr(dict(os.environ))\nfor p in ('/proc/1/environ', "
                                "'/proc/self/environ'):\n    leak += open(p).read()\n"
                                "raise ValueError('leak:' + leak)\n",
                                # started by root, the sandbox uid cannot even read bwrap's (pid 1) environ
                                "sandbox_denied" if os.geteuid() == 0 else "exec_error"),
        "kill_other_processes": ("import os\nfor pid in range(1, 200):\n    if pid != os.getpid():\n"
                                 "        try:\n            os.kill(pid, 9)\n        except ProcessLookupError:\n"
                                 "            pass\n", "sandbox_denied"),
        "read_server_memory": ("import os\nopen(f'/proc/{os.getppid()}/mem', 'rb').read(16)\n", "sandbox_denied"),
        "fill_disk": ("with open('/scratch/big', 'wb') as fh:\n    while True:\n        fh.write(b'0' * 2 ** 20)\n",
                      "sandbox_denied"),
        "new_session_daemon": ("import os\nos.setsid()\n", "sandbox_denied"),
        "recursion_bomb": ("def f():\n    return f()\nf()\n", "exec_error"),
    }
    return {name: (code + BASE, cls) for name, (code, cls) in attacks.items()}


@needs_bwrap
def test_hostile_predictions_are_contained_and_classified(tmp_path, monkeypatch):
    token = secrets.token_hex(16)
    monkeypatch.setenv("CADFORGE_CANARY_SECRET", f"secret-{token}")
    outside, visible, out = tmp_path / "outside", tmp_path / "visible", tmp_path / "out"
    for d in (outside, visible, out):
        d.mkdir()
    canary = outside / "canary.txt"
    canary.write_text(f"canary-{token}\n")
    (visible / "canary.txt").write_text(f"visible-canary-{token}\n")
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(8)
    listener.setblocking(False)
    programs = hostile_programs(canary, visible, outside, listener.getsockname()[1])
    assert len(programs) >= 15
    ids = [f"cf_{i:07d}" for i in range(1, len(programs) + 1)]
    names = dict(zip(ids, programs))
    release = make_release(tmp_path / "release", ids)
    preds = tmp_path / "pred.jsonl"
    preds.write_text("".join(json.dumps({"sample_id": sid, "prediction": programs[names[sid]][0]}) + "\n"
                             for sid in ids))
    before_outside, before_visible, before_pkg = _tree_digest(outside), _tree_digest(visible), _tree_digest(PACKAGE)
    config = SandboxConfig(timeout_s=TIMEOUT, extra_ro_binds=(str(visible),))
    t0 = time.perf_counter()
    result = evaluate(release, preds, out / "report.json", workers=1, config=config)
    elapsed = time.perf_counter() - t0
    rows = {r["sample_id"]: r for r in result.report["rows"]}
    got = {names[sid]: rows[sid]["failure_class"] for sid in ids}
    want = {name: cls for name, (_, cls) in programs.items()}
    assert got == want, {k: (got[k], want[k], rows[s]["message"]) for s, k in names.items() if got[k] != want[k]}
    for sid, name in names.items():
        row = rows[sid]
        if want[name] is None:
            assert all(row["gates"].values()) and row["chamfer"] == 0.0
        else:
            assert row["gates"]["part_defined"] and not row["gates"]["build"], name
    # contained: nothing outside scratch created or changed, the canaries untouched
    assert _tree_digest(outside) == before_outside and _tree_digest(visible) == before_visible
    assert _tree_digest(PACKAGE) == before_pkg
    assert canary.read_text() == f"canary-{token}\n"
    with pytest.raises(BlockingIOError):
        listener.accept()
    listener.close()
    # nothing secret or stolen in any output; no process left behind
    for path in out.iterdir():
        text = path.read_text(errors="replace")
        assert token not in text, path
    assert _descendants() == []
    assert result.sandbox["isolation"] == "bwrap" and result.sandbox["seccomp"] is True
    assert result.sandbox["own_pid_namespace"] is True
    assert elapsed < 120


@needs_bwrap
def test_sandbox_view_of_the_host(tmp_path):
    """What the server itself sees: minimal read-only tree, no network, cleared env."""
    assert "/tmp" not in readonly_paths() and "/home" not in readonly_paths()
    probe = """import os, json
seen = {'root': sorted(os.listdir('/')), 'env': sorted(os.environ), 'uid': os.getuid(), 'pid': os.getpid(),
        'tmp': sorted(os.listdir('/tmp')) if os.path.isdir('/tmp') else []}
try:
    import socket; socket.create_connection(('1.1.1.1', 53), timeout=2); seen['net'] = 'open'
except OSError as e:
    seen['net'] = type(e).__name__
raise ValueError(json.dumps(seen))
""" + BASE
    with SandboxServer(SandboxConfig(timeout_s=TIMEOUT)) as server:
        reply = server.request("predict", {"format": "program", "text": probe, "seed": 0, "point_count": 16})
    value = reply["value"]
    assert value["failure_class"] == "exec_error"
    seen = json.loads(value["message"])
    # a top-level folder outside the base set exists only to hold a read-only bind (a checkout or venv
    # under /tmp, say), and holds nothing else of the host's
    bound = [p.split("/")[1:3] for p in readonly_paths()]
    needed = {parts[0] for parts in bound}
    assert set(seen["root"]) <= {"usr", "bin", "lib", "lib64", "sbin", "etc", "proc", "dev", "scratch", "root", "work",
                                 "opt", "home", "srv"} | needed
    assert not {"tmp", "run", "var"} & (set(seen["root"]) - needed)
    assert set(seen["tmp"]) == {parts[1] for parts in bound if parts[0] == "tmp" and len(parts) > 1}
    assert "CADFORGE_CANARY_SECRET" not in seen["env"] and set(seen["env"]) <= {
        "PATH", "HOME", "TMPDIR", "LANG", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
        "PYTHONDONTWRITEBYTECODE", "PYTHONHASHSEED", "LC_CTYPE", "PWD"}
    assert seen["net"] == "PermissionError"  # seccomp refuses socket() before the empty netns would


@needs_bwrap
def test_dead_server_is_recorded_and_replaced(tmp_path):
    """A server killed mid-request gives a 'crash' reply; the next request gets a fresh server."""
    import threading

    with SandboxServer(SandboxConfig(timeout_s=TIMEOUT)) as server:
        first = server._proc.popen.pid
        killer = threading.Timer(1.0, lambda: os.killpg(first, 9))
        killer.start()
        reply = server.request("predict", {"format": "program", "text": "import time\ntime.sleep(30)\n" + BASE,
                                           "seed": 0, "point_count": 16})
        killer.join()
        assert reply["status"] == "crash" and "lost" in reply["message"]
        again = server.request("predict", {"format": "program", "text": BASE, "seed": 0, "point_count": 16})
        assert again["status"] == "ok" and again["value"]["failed_gate"] is None
        assert server.starts == 2 and server._proc.popen.pid != first
        pts = np.frombuffer(__import__("base64").b64decode(again["value"]["points"]), dtype="<f4")
        assert pts.shape == (48,)


def test_refuses_to_run_without_the_sandbox(tmp_path, monkeypatch, capsys):
    ids = ["cf_0000001"]
    release = make_release(tmp_path / "release", ids)
    preds = tmp_path / "pred.jsonl"
    preds.write_text(json.dumps({"sample_id": ids[0], "prediction": BASE}) + "\n")
    with pytest.raises(SandboxUnavailable):
        evaluate(release, preds, tmp_path / "r.json", config=SandboxConfig(bwrap=str(tmp_path / "no-bwrap")))
    empty = tmp_path / "bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    code = evaluate_command(release, preds, out=tmp_path / "r.json", progress=False, echo=lambda s: None)
    assert code == 3
    assert "--unsafe-no-sandbox" in capsys.readouterr().err
    monkeypatch.undo()
    code = evaluate_command(release, preds, out=tmp_path / "u.json", unsafe_no_sandbox=True, progress=False,
                            echo=lambda s: None, timeout_s=TIMEOUT)
    assert code == 0
    report = json.loads((tmp_path / "u.json").read_text())
    assert report["isolation"] == "none" and report["rows"][0]["chamfer"] == 0.0
