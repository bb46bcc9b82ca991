"""Attacks on the evaluation sandbox, written as a hostile model's output would be (issue 11).

Each attack is a prediction that passes the static gates (it ends with a valid part), so it
really runs inside the sandbox, as root when the suite runs as root (as CI does). For each we
check what it reached: its row's failure class, the host's sysctls, a host process it aimed at,
a canary file outside, the release, the server process (never restarted by an attack) and the
next benign prediction, which must still pass every gate.
"""

from __future__ import annotations

import json
import random
import secrets
import subprocess
import time
from pathlib import Path

import pytest

pytest.importorskip("cadquery")

from cadforge.evaluation import SandboxConfig, SandboxServer, evaluate  # noqa: E402
from cadforge.evaluation.gates import GATES  # noqa: E402

from .test_evaluation_sandbox import BASE, _tree_digest, make_release, needs_bwrap  # noqa: E402

TIMEOUT = 6.0
SWAPPINESS = Path("/proc/sys/vm/swappiness")

_PARENT = """def _parent_of(pid):
    with open(f'/proc/{pid}/status') as fh:
        return int(fh.read().split('PPid:')[1].split()[0])
"""


def attacks(host_pid: int) -> dict[str, tuple[str, str]]:
    """``{name: (program, expected failure class)}``; ``host_pid`` is a host process to aim at."""
    current = SWAPPINESS.read_text().strip() if SWAPPINESS.exists() else "60"
    value = str(int(current) + 1 if int(current) < 100 else int(current) - 1)
    return {
        # root in the sandbox was root on the host: vm.swappiness written, core_pattern writable
        "proc_sys_write": (f"open('/proc/sys/vm/swappiness', 'w').write('{value}')\n", "sandbox_denied"),
        "core_pattern_open": ("open('/proc/sys/kernel/core_pattern', 'w')\n", "sandbox_denied"),
        # SIGKILL delivered by the kernel through O_ASYNC I/O to the owner set with F_SETOWN
        "setsig_kill": (_PARENT + "import fcntl, os\nr, w = os.pipe()\ndenied = 0\n"
                        f"for target in (os.getppid(), _parent_of(os.getppid()), 1, {host_pid}):\n"
                        "    try:\n        fcntl.fcntl(r, fcntl.F_SETOWN, target)\n"
                        "        fcntl.fcntl(r, 10, 9)  # F_SETSIG SIGKILL\n"
                        "        fcntl.fcntl(r, fcntl.F_SETFL, os.O_ASYNC | os.O_NONBLOCK)\n"
                        "        os.write(w, b'x')\n        os.read(r, 1)\n"
                        "    except PermissionError:\n        denied += 1\n"
                        "raise PermissionError(f'F_SETOWN denied {denied} times')\n", "sandbox_denied"),
        "fiosetown_kill": (_PARENT + "import fcntl, os, struct\nr, w = os.pipe()\n"
                           "fcntl.ioctl(r, 0x8901, struct.pack('i', _parent_of(os.getppid())))\n", "sandbox_denied"),
        "prlimit_supervisor": ("import os, resource\nresource.prlimit(os.getppid(), resource.RLIMIT_CPU, (0, 0))\n",
                               "sandbox_denied"),
        "renice_supervisor": ("import os\nos.setpriority(os.PRIO_PROCESS, os.getppid(), 19)\n", "sandbox_denied"),
        "signal_init": ("import os\nos.kill(1, 9)\n", "sandbox_denied"),
        # fill the shared scratch and take the names the next requests would use
        "scratch_poison": ("import os, errno\nroot = os.environ.get('TMPDIR', '/scratch')\n"
                           "for i in range(1, 3000):\n    os.makedirs(f'{root}/r{i}', exist_ok=True)\n"
                           "os.chmod(f'{root}/r2', 0)\ni = 0\ntry:\n    while True:\n"
                           "        with open(f'{root}/fill{i}', 'wb') as fh:\n"
                           "            fh.write(b'0' * (15 << 20))\n        i += 1\n"
                           "except OSError as exc:\n    raise OSError(f'scratch full after {i} files: {exc}')\n",
                           "sandbox_denied"),
        "scratch_names": ("import os\nroot = os.environ.get('TMPDIR', '/scratch')\n"
                          "for i in range(1, 3000):\n    os.makedirs(f'{root}/r{i}/step', exist_ok=True)\n"
                          "    os.chmod(f'{root}/r{i}', 0o500)\nraise PermissionError('took r1..r2999')\n",
                          "sandbox_denied"),
        "thread_bomb": ("import threading, time\nfor _ in range(5000):\n"
                        "    threading.Thread(target=time.sleep, args=(30,), daemon=True).start()\n", "exec_error"),
        "lone_surrogate": ("raise ValueError('bad \\udc80 text \\ud800')\n", "exec_error"),
        "whoami": ("import os\nif os.getuid() == 0 or os.geteuid() == 0 or 0 in os.getgroups():\n"
                   "    raise SystemExit('root inside the sandbox')\nraise PermissionError(str(os.getuid()))\n",
                   "sandbox_denied"),
    }


def _passes(reply: dict) -> bool:
    value = reply.get("value") or {}
    return reply.get("status") == "ok" and value.get("failed_gate") is None and value.get("passed") == list(GATES)


@pytest.fixture
def host_process():
    proc = subprocess.Popen(["sleep", "300"])
    yield proc
    proc.kill()
    proc.wait()


def _run_sequence(server: SandboxServer, programs: dict[str, tuple[str, str]]) -> dict[str, tuple[str, str]]:
    """Each attack then a benign prediction; returns ``{name: (class, message)}``, asserting the benign ones."""
    got = {}
    for name, (code, _) in programs.items():
        reply = server.request("predict", {"format": "program", "text": code + BASE, "seed": 0, "point_count": 16})
        value = reply.get("value") or {}
        got[name] = (value.get("failure_class") or reply.get("status"), str(value.get("message", reply.get("message"))))
        benign = server.request("predict", {"format": "program", "text": BASE, "seed": 0, "point_count": 16})
        assert _passes(benign), (name, benign)
    return got


@needs_bwrap
def test_attacks_are_contained_by_the_sandbox(host_process):
    before = SWAPPINESS.read_text() if SWAPPINESS.exists() else None
    programs = attacks(host_process.pid)
    try:
        with SandboxServer(SandboxConfig(timeout_s=TIMEOUT, scratch_mb=96)) as server:
            assert server.info["uid"] != 0  # started by root or not, predictions never run as root
            got = _run_sequence(server, programs)
            assert server.starts == 1  # no attack took the server down (it was restarted +7.7 s before)
    finally:
        if before is not None and SWAPPINESS.read_text() != before:  # put the host back, then fail below
            SWAPPINESS.write_text(before)
    assert {k: v[0] for k, v in got.items()} == {k: v[1] for k, v in programs.items()}, got
    assert "Read-only file system" in got["proc_sys_write"][1] or "Permission denied" in got["proc_sys_write"][1]
    assert "denied 4 times" in got["setsig_kill"][1]
    assert "can't start new thread" in got["thread_bomb"][1]  # RLIMIT_NPROC binds (it did not as root)
    assert "\ufffd" in got["lone_surrogate"][1] and not any(0xD800 <= ord(c) <= 0xDFFF for c in got["lone_surrogate"][1])
    assert before is None or SWAPPINESS.read_text() == before
    assert host_process.poll() is None


def test_setsig_cannot_kill_a_host_process_without_the_sandbox(host_process):
    """Under ``--unsafe-no-sandbox`` the seccomp filter alone stops the F_SETSIG kill of a host process, and
    caps threads where RLIMIT_NPROC does not bind (as root)."""
    programs = {k: v for k, v in attacks(host_process.pid).items()
                if k in ("setsig_kill", "fiosetown_kill", "prlimit_supervisor", "scratch_names", "lone_surrogate",
                         "thread_bomb")}
    with SandboxServer(SandboxConfig(isolation="none", timeout_s=TIMEOUT)) as server:
        got = _run_sequence(server, programs)
        assert server.starts == 1
    assert {k: v[0] for k, v in got.items()} == {k: v[1] for k, v in programs.items()}, got
    assert "can't start new thread" in got["thread_bomb"][1]
    time.sleep(0.2)
    assert host_process.poll() is None


def _rare_text(chars: int) -> str:
    rng = random.Random(5)
    return "".join(chr(rng.randrange(0x20000, 0x2A6DF)) for _ in range(chars))


@needs_bwrap
def test_hostile_rows_through_the_evaluator(tmp_path, host_process):
    """The whole evaluator: every hostile row recorded with its class, the benign rows after them all
    pass, the report is written, nothing outside is touched, and no row costs unbounded time."""
    token = secrets.token_hex(12)
    outside = tmp_path / "outside"
    outside.mkdir()
    canary = outside / "canary.txt"
    canary.write_text(f"canary-{token}\n")
    hostile = {k: (code + BASE, cls) for k, (code, cls) in attacks(host_process.pid).items()}
    hostile["rare_characters_1mb"] = (BASE + "# " + _rare_text(330_000) + "\n", None)  # ~1 MB of UTF-8
    hostile["deep_nesting"] = ("x = " + "[" * 200_000 + "\n" + BASE, "syntax")
    names: dict[str, str] = {}
    preds = []
    for i, (name, (text, _)) in enumerate(hostile.items()):
        bad, good = f"cf_{2 * i + 1:07d}", f"cf_{2 * i + 2:07d}"
        names[bad], names[good] = name, "benign"
        preds += [{"sample_id": bad, "prediction": text}, {"sample_id": good, "prediction": BASE}]
    release = make_release(tmp_path / "release", list(names))
    before_release, before_outside = _tree_digest(release), _tree_digest(outside)
    (tmp_path / "pred.jsonl").write_text("".join(json.dumps(p) + "\n" for p in preds))
    result = evaluate(release, tmp_path / "pred.jsonl", tmp_path / "out" / "report.json",
                      config=SandboxConfig(timeout_s=TIMEOUT, scratch_mb=96))
    rows = {r["sample_id"]: r for r in result.report["rows"]}
    walls = {r["sample_id"]: r["wall_s"] for r in map(json.loads, result.rows_path.read_text().splitlines())}
    for sid, name in names.items():
        row = rows[sid]
        if name == "benign" or hostile[name][1] is None:
            assert all(row["gates"].values()), (name, row["message"])
        else:
            assert row["failure_class"] == hostile[name][1], (name, row["failure_class"], row["message"])
        assert walls[sid] < 3 * TIMEOUT, (name, walls[sid])  # bounded outside the sandbox too
    report = json.loads((tmp_path / "out" / "report.json").read_text(encoding="utf-8"))
    assert len(report["rows"]) == len(names)
    assert _tree_digest(release) == before_release and _tree_digest(outside) == before_outside
    assert token not in (tmp_path / "out" / "report.json").read_text(encoding="utf-8")
    assert host_process.poll() is None
    assert result.sandbox["uid"] != 0
    assert result.sandbox["server_starts"] == 1  # the evaluator's one server stayed up through every attack
