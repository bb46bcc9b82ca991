"""Conversion commands on a ``.py``: on the host only with ``--trust``; otherwise in the evaluation sandbox.

Tested by attack: a program that writes a canary file and prints to stderr. Without ``--trust`` every
conversion command runs it in the sandbox (or, where none can run, refuses it): the canary never
appears, nothing the program prints reaches us, and the command exits 2 naming the file and
``--trust``; a benign program without ``--trust`` converts as well, through the sandbox. With
``--trust`` it runs here. Data inputs (tree JSON, IR) need no flag.
"""

from __future__ import annotations

import json
import os

import pytest

from cadforge.templates import generate

COMMANDS = (["tree"], ["ir"], ["to-program"], ["replay", "--out", "{out}"])


def _hostile(tmp_path):
    canary = tmp_path / "canary.txt"
    part = generate("rect_stock", 0)
    prog = tmp_path / "evil.py"
    prog.write_text(f"import sys\nopen({str(canary)!r}, 'w').write('pwned')\n"
                    f"print('HOSTILE-RAN', file=sys.stderr)\n" + part.to_program())
    return prog, canary, part


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: c[0])
def test_py_refused_without_trust(tmp_path, cli, command):
    prog, canary, _ = _hostile(tmp_path)
    out = tmp_path / "out"
    args = [a.format(out=out) for a in command]
    res = cli(args[0], prog, *args[1:])
    assert res.returncode == 2, res.stderr
    assert not canary.exists()
    assert "HOSTILE-RAN" not in res.stderr and res.stdout == ""
    assert str(prog) in res.stderr and "--trust" in res.stderr
    assert not out.exists()


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: c[0])
def test_benign_py_without_trust_converts_through_the_sandbox(tmp_path, cli, command):
    from cadforge.evaluation import SandboxConfig, probe_sandbox

    probe = probe_sandbox(SandboxConfig())
    if not probe["ok"] and os.environ.get("CADFORGE_REQUIRE_SANDBOX") != "1":
        pytest.skip(f"bubblewrap cannot run here: {probe['reason']}")
    part = generate("rect_stock", 0)
    prog = tmp_path / "plain.py"
    prog.write_text(part.to_program())
    out = tmp_path / "out"
    args = [a.format(out=out) for a in command]
    res = cli(args[0], prog, *args[1:])
    assert res.returncode == 0, res.stderr
    if args[0] == "tree":
        assert json.loads(res.stdout) == part.to_tree()
    if args[0] == "ir":
        assert res.stdout == part.to_ir()
    if args[0] == "replay":
        assert sorted(p.name for p in out.iterdir()) == ["model.step", "point_cloud.npz"]


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: c[0])
def test_py_runs_with_trust(tmp_path, cli, command):
    prog, canary, part = _hostile(tmp_path)
    out = tmp_path / "out"
    args = [a.format(out=out) for a in command]
    res = cli(args[0], prog, "--trust", *args[1:])
    assert res.returncode == 0, res.stderr
    assert canary.read_text() == "pwned" and "HOSTILE-RAN" in res.stderr
    if args[0] == "tree":
        assert json.loads(res.stdout) == part.to_tree()
    if args[0] == "replay":
        assert sorted(p.name for p in out.iterdir()) == ["model.step", "point_cloud.npz"]


def test_data_inputs_need_no_trust(tmp_path, cli):
    part = generate("rect_stock", 0)
    tree = tmp_path / "t.json"
    tree.write_text(json.dumps(part.to_tree()))
    ir = tmp_path / "t.txt"
    ir.write_text(part.to_ir())
    assert cli("to-program", tree).stdout == part.to_program()
    assert cli("tree", ir).returncode == 0
    res = cli("ir", tree)
    assert res.returncode == 0 and res.stdout == part.to_ir()


def test_readme_example_runs_with_trust(tmp_path, cli):
    from tests.conftest import ROOT

    res = cli("tree", ROOT / "examples" / "mounting_plate.py", "--trust")
    assert res.returncode == 0, res.stderr
    assert [f["op"] for f in json.loads(res.stdout)["features"]] == ["OP_PLATE", "OP_FILLET", "OP_HOLE_PATTERN", "OP_CHAMFER"]
