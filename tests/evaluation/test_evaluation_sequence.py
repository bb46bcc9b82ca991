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


CLOSE_AND_LINGER = """import os, time
os.closerange(3, 4096)  # its own answer pipe too: the supervisor sees the end of its answer at once
while True:
    time.sleep(0.01)
"""
"""Closes every descriptor (the answer pipe included) and stays: the supervisor must not take the closed pipe
for the end of the program, nor wait past its budget for it to exit."""


@needs_bwrap
def test_a_prediction_that_closes_its_pipe_and_stays_is_a_timeout():
    with SandboxServer(SandboxConfig(timeout_s=TIMEOUT, scratch_mb=64)) as server:
        lingering = _predict(server, CLOSE_AND_LINGER + BASE)
        assert lingering["value"]["failure_class"] == "timeout", lingering
        assert lingering["value"]["failed_gate"] == "load" and lingering["value"]["passed"] == ["syntax", "part_defined"]
        assert lingering["wall_s"] < TIMEOUT, lingering  # its budget is half the request's
        assert _passes(_predict(server, BASE))
        assert server.starts == 1


def _rows_without_timings(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in row.items() if k not in ("wall_s", "sandbox_wall_s", "timings")} for row in rows]


@needs_bwrap
def test_pipelined_rows_equal_rows_one_at_a_time(tmp_path):
    """evaluate_rows sends a prediction before the last one's metrics are computed: the rows must be those of
    evaluate_row, in order, whatever mix of passing, statically failing and sandbox-failing predictions."""
    from cadforge.evaluation.references import load_references
    from cadforge.evaluation.runner import evaluate_row, evaluate_rows

    ids = [f"cf_{i:07d}" for i in range(1, 7)]
    refs = load_references(make_release(tmp_path / "release", ids), "test")
    texts = [BASE, "part = (", FORGE_STAGE + BASE, BASE.replace("10.0", "12.0"), "x = 1\n", KILL_SUPERVISORS + BASE]
    items = [(ref, text, f"k{i}") for i, (ref, text) in enumerate(zip(refs, texts))]
    with SandboxServer(SandboxConfig(timeout_s=TIMEOUT, scratch_mb=64)) as server:
        seen: list[str] = []
        piped = evaluate_rows(items, "program", server, 2048, on_row=lambda row: seen.append(row["key"]))
        single = [evaluate_row(ref, text, "program", key, server, 2048) for ref, text, key in items]
    assert seen == [key for _, _, key in items]
    assert _rows_without_timings(piped) == _rows_without_timings(single)
    assert [r["failure_class"] for r in piped] == [None, "syntax", "sandbox_denied", None, "no_part", "sandbox_denied"]
    assert piped[3]["code_similarity"] < 1.0 and piped[0]["code_similarity"] == 1.0


class _Recorder:
    """A stand-in server that records the order of sends and receives (no sandbox)."""

    def __init__(self, events: list[str]):
        self.events = events

    def send(self, kind, payload, timeout_s=None):
        self.events.append(f"send {payload['text'][:2]}")
        return payload["text"][:2]

    def receive(self, pending):
        self.events.append(f"receive {pending}")
        return {"status": "crash", "message": "recorded", "stage": None}


def test_a_prediction_tried_before_overlaps_nothing(tmp_path):
    """A prediction that was being evaluated when the evaluator died (its key has an attempt) is sent only after
    the last row is made, and its own row is made before the next one is sent: a second death is its own."""
    from cadforge.evaluation.references import load_references
    from cadforge.evaluation.runner import evaluate_rows

    ids = [f"cf_{i:07d}" for i in range(1, 5)]
    refs = load_references(make_release(tmp_path / "release", ids), "test")
    items = [(ref, f"p{i}" + BASE[2:], f"k{i}") for i, ref in enumerate(refs)]
    events: list[str] = []
    evaluate_rows(items, "program", _Recorder(events), 2048, on_row=lambda row: events.append(f"row {row['key']}"),
                  alone=lambda key: key == "k2")
    assert events == ["send p0", "receive p0", "send p1", "row k0", "receive p1", "row k1",
                      "send p2", "receive p2", "row k2", "send p3", "receive p3", "row k3"]
