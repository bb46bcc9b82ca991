"""The CLI on good and bad input: exit 2 with a message naming the line or field, nothing written."""

from __future__ import annotations

import json

import numpy as np

from cadforge.templates import generate


def _tree_file(tmp_path, name="circular_flange", seed=2):
    part = generate(name, seed)
    path = tmp_path / "tree.json"
    path.write_text(json.dumps(part.to_tree(), indent=2))
    return part, path


def test_to_program_ir_tree_and_replay(tmp_path, cli):
    part, path = _tree_file(tmp_path)
    res = cli("to-program", path)
    assert res.returncode == 0, res.stderr
    assert res.stdout == part.to_program()
    res = cli("ir", path)
    assert res.returncode == 0 and res.stdout == part.to_ir()
    (tmp_path / "p.py").write_text(part.to_program())
    res = cli("tree", tmp_path / "p.py", "--trust")
    assert res.returncode == 0 and json.loads(res.stdout) == part.to_tree()
    out = tmp_path / "replay"
    res = cli("replay", path, "--out", out)
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout)
    assert summary["signature"] == part.signature()
    assert sorted(p.name for p in out.iterdir()) == ["model.step", "point_cloud.npz"]
    cloud = np.load(out / "point_cloud.npz")
    assert cloud["points"].shape == (2048, 3) and cloud["normals"].dtype == np.float32
    from cadforge.geometry.step import read_step

    assert abs(read_step(out / "model.step").Volume() - part.build().Volume()) < 1e-6 * part.build().Volume()


def test_ops_lists_the_vocabulary(fresh_cli):
    """Through a fresh interpreter: the ``python -m cadforge.cli`` start itself (the other tests fork a warm one)."""
    res = fresh_cli("ops", "--json")
    assert res.returncode == 0
    ops = json.loads(res.stdout)
    assert len(ops) >= 44 and {"token", "method", "args", "id_base", "role"} <= set(ops[0])
    holes = next(o for o in ops if o["method"] == "hole_pattern")
    assert (holes["token"], holes["id_base"], holes["role"]) == ("OP_HOLE_PATTERN", "hole", "functional_feature")
    assert [a["name"] for a in holes["args"]] == ["target", "radius", "depth", "positions"]


def test_ir_tree_and_replay_of_a_real_dialect_program(tmp_path, cli):
    """A program with no import line, as the real dataset writes them: ir, tree and replay accept it."""
    from pathlib import Path

    corpus = Path(__file__).parent / "data" / "dialect"
    program = corpus / "demo_plate.py"
    res = cli("ir", program, "--trust")
    assert res.returncode == 0, res.stderr
    assert res.stdout == (corpus / "demo_plate.ir").read_text()
    res = cli("tree", corpus / "demo_plate.ir")
    assert res.returncode == 0 and [f["op"] for f in json.loads(res.stdout)["features"]] == [
        "OP_PLATE", "OP_HOLE_PATTERN", "OP_CHAMFER"]
    res = cli("replay", corpus / "demo_plate.ir", "--out", tmp_path / "r")
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in (tmp_path / "r").iterdir()) == ["model.step", "point_cloud.npz"]


def test_malformed_json_gives_line_and_exit_2(tmp_path, cli):
    bad = tmp_path / "bad.json"
    bad.write_text('{\n  "schema_version": "1.0",\n  "part": ,\n}')
    out = tmp_path / "out"
    res = cli("replay", bad, "--out", out)
    assert res.returncode == 2
    assert "line 3" in res.stderr and "malformed JSON" in res.stderr
    assert not out.exists()


def test_schema_violation_gives_field_and_exit_2(tmp_path, cli):
    _, path = _tree_file(tmp_path)
    tree = json.loads(path.read_text())
    tree["features"][2]["role"] = 7
    path.write_text(json.dumps(tree))
    out = tmp_path / "out"
    res = cli("replay", path, "--out", out)
    assert res.returncode == 2
    assert "$.features[2].role" in res.stderr
    assert not out.exists()


def test_malformed_ir_gives_line_and_exit_2(tmp_path, cli):
    part = generate("l_bracket", 1)
    lines = part.to_ir().splitlines()
    lines[3] = lines[3].replace(" SEM ", " SEMX ")
    ir = tmp_path / "bad.txt"
    ir.write_text("\n".join(lines) + "\n")
    res = cli("to-program", ir)
    assert res.returncode == 2
    assert "line 4" in res.stderr
    assert res.stdout == ""


def test_missing_file_and_unknown_template(tmp_path, cli):
    res = cli("ir", tmp_path / "nope.json")
    assert res.returncode == 2 and "no such file" in res.stderr
    res = cli("sample", "no_such_family")
    assert res.returncode == 2 and "unknown template 'no_such_family'" in res.stderr


def test_templates_lists_families(cli):
    res = cli("templates", "--json")
    assert res.returncode == 0
    rows = json.loads(res.stdout)
    assert {r["level"] for r in rows} == {1, 2, 3, 4}
    assert all(r["operations"] for r in rows)
