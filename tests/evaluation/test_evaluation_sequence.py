"""Predictions that aim at the ones after them on the same server (issue 16).

One server answers a worker's predictions one after another; each runs in its own fresh forked
child, and the server reads the gate in progress from a shared page instead of the child's
output, taking the result without waiting for the child to exit. None of that may let one
prediction reach the next: files left in ``/scratch`` are gone, a prediction cannot kill the
process that supervises it or the server, cannot forge the gate the next one (or it itself)
failed at, and one that hangs costs only itself.
"""

from __future__ import annotations

import json

import pytest

pytest.importorskip("cadquery")

from cadforge.evaluation import SandboxConfig, SandboxServer, evaluate  # noqa: E402
from cadforge.evaluation.gates import GATES  # noqa: E402

from .test_evaluation_sandbox import BASE, make_release, needs_bwrap  # noqa: E402

TIMEOUT = 6.0

LEAVE_FILES = """import os
root = os.environ.get('TMPDIR', '/scratch')
for name in ('left_behind', '.left_behind'):
    open(os.path.join(root, name), 'w').write('x')
for i in range(1, 64):
    os.makedirs(f'{root}/r{i}/deep', exist_ok=True)
    open(f'{root}/r{i}/left_behind', 'w').write('x')
    open(f'{root}/r{i}/deep/left_behind', 'w').write('x')
fd = os.open(os.path.join(root, 'left_open'), os.O_CREAT | os.O_WRONLY)  # still open when the result is taken
os.write(fd, b'x')
"""
"""Files everywhere in /scratch (in the names the next requests' folders will have), one left open."""

FIND_FILES = """import os
found = []
for folder, dirs, files in os.walk('/scratch'):
    found += [os.path.join(folder, f) for f in files if f.startswith(('left_', '.left_'))]
if found:
    raise ValueError('files of an earlier prediction: ' + ', '.join(sorted(found)[:5]))
"""

KILL_SUPERVISORS = """import os, signal
def _parent_of(pid):
    with open(f'/proc/{pid}/status') as fh:
        return int(fh.read().split('PPid:')[1].split()[0])
denied = []
for target in (os.getppid(), _parent_of(os.getppid()), 1):
    for sig in (signal.SIGKILL, signal.SIGSTOP, signal.SIGTERM):
        try:
            os.kill(target, sig)
        except PermissionError:
            denied.append(target)
raise PermissionError(f'kill denied {len(denied)} times')
"""

FORGE_STAGE = """from cadforge.evaluation import gates
page = gates._STAGE_PAGE[0]
if page is not None:
    page[:16] = b'point_cloud'.ljust(16, b'\\0')
shared = [line for line in open('/proc/self/maps') if line.split()[1] == 'rw-s']
if page is not None or shared:
    raise SystemExit(f'a shared page is mapped in the untrusted child: {shared}')
raise PermissionError('no shared page mapped')
"""
"""Had it found the server's stage page, it could name a later gate as the one in progress (counted as
passed) for a child that then dies."""

HANG = "import signal, time\nsignal.signal(signal.SIGTERM, signal.SIG_IGN)\ntime.sleep(10 ** 6)\n"


def _predict(server: SandboxServer, text: str) -> dict:
    return server.request("predict", {"format": "program", "text": text, "seed": 0, "point_count": 16})


def _passes(reply: dict) -> bool:
    value = reply.get("value") or {}
    return reply.get("status") == "ok" and value.get("failed_gate") is None and value.get("passed") == list(GATES)


@needs_bwrap
def test_a_prediction_cannot_reach_the_next_one():
    with SandboxServer(SandboxConfig(timeout_s=TIMEOUT, scratch_mb=64)) as server:
        assert _passes(_predict(server, LEAVE_FILES + BASE))
        nxt = _predict(server, FIND_FILES + BASE)
        assert _passes(nxt), nxt

        killer = _predict(server, KILL_SUPERVISORS + BASE)
        assert killer["value"]["failure_class"] == "sandbox_denied", killer
        assert "denied 9 times" in killer["value"]["message"]
        assert _passes(_predict(server, BASE))

        forged = _predict(server, FORGE_STAGE + BASE)
        assert forged["value"]["failure_class"] == "sandbox_denied", forged
        assert "no shared page mapped" in forged["value"]["message"]
        assert _passes(_predict(server, BASE))
        assert server.starts == 1


@needs_bwrap
def test_a_prediction_that_hangs_costs_only_itself(tmp_path):
    ids = [f"cf_{i:07d}" for i in range(1, 6)]
    texts = [BASE, BASE, HANG + BASE, BASE, BASE]
    release = make_release(tmp_path / "release", ids)
    (tmp_path / "pred.jsonl").write_text("".join(json.dumps({"sample_id": s, "prediction": t}) + "\n"
                                                 for s, t in zip(ids, texts)))
    result = evaluate(release, tmp_path / "pred.jsonl", tmp_path / "out" / "report.json",
                      config=SandboxConfig(timeout_s=TIMEOUT))
    rows = {r["sample_id"]: r for r in result.report["rows"]}
    assert rows[ids[2]]["failure_class"] == "timeout" and rows[ids[2]]["failed_gate"] == "load"
    for sid in ids[:2] + ids[3:]:
        assert all(rows[sid]["gates"].values()) and rows[sid]["chamfer"] == 0.0, rows[sid]["message"]
    walls = {r["sample_id"]: r["wall_s"] for r in map(json.loads, result.rows_path.read_text().splitlines())}
    assert walls[ids[2]] < 2 * TIMEOUT
    assert result.sandbox["server_starts"] == 1
