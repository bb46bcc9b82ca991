"""Deterministic sample text: facts against the kernel record, descriptions, paraphrases, files."""

from __future__ import annotations

import json
import re
from collections import Counter
from functools import cache

import pytest

from cadforge.cad.expressions import parse_expression
from cadforge.cad.vocabulary import OPERATIONS
from cadforge.templates import all_templates, generate, get_template
from cadforge.text.descriptions import (
    HOLE_OPS,
    OP_PHRASES,
    STEP_TEMPLATES,
    allowed_numbers,
    construction_step,
    deterministic_descriptions,
    fmt_mm,
    record_facts,
    sig,
    template_paraphrases,
    text_numbers,
    write_text_files,
)
from tests.cad.test_operations import BASE, CASES, _part
from tests.conftest import STARTERS as _STARTERS

KEYS = ["caption", "short_caption", "summary", "description", "deterministic_caption", "construction_steps"]
TEXT_KEYS = KEYS[:5]
STARTERS = set(_STARTERS)
SAMPLES = [(t.name, seed) for t in all_templates() for seed in ((0, 1, 2) if t.name in STARTERS else (0,))]
SAMPLES += [("drilled_plate", seed) for seed in range(3, 8)] + [("circular_flange", seed) for seed in range(3, 6)]


@cache
def _record(name: str, seed: int):
    part = generate(name, seed)
    shape = part.build()
    tree = part.to_tree()
    facts = record_facts(tree, shape, level=get_template(name).level, template=name)
    return part, shape, tree, facts


def _texts(desc: dict, rows: list[dict]) -> list[str]:
    out = [desc[k] for k in TEXT_KEYS] + list(desc["construction_steps"])
    for row in rows:
        out += [row["caption"], row["description"], *row["prompts"]]
    return out


def _unfaithful(facts: dict, texts: list[str]) -> list[tuple[float, str]]:
    allowed = allowed_numbers(facts)
    return [(n, t[:100]) for t in texts for n in text_numbers(t) if n not in allowed]


# helpers -----------------------------------------------------------------------------------
def test_number_helpers():
    assert [fmt_mm(x) for x in (12.0, 12.5, 12.04, 12.96, -0.04, 0, 7, -48.5, 115.75)] == [
        "12", "12.5", "12", "13", "0", "0", "7", "-48.5", "115.8"]
    assert sig(123456.7) == 123000 and isinstance(sig(123456.7), int) and sig(0.012345) == 0.0123
    text = "Step 3 (boss 'boss_1'): add boss_2 at (-48.5, 19.8) mm; four 5 mm holes, a 4-hole circle, l_bracket2, 90°."
    assert text_numbers(text) == [3, -48.5, 19.8, 4, 5, 4, 90]
    assert text_numbers("none, height, stone, twelve") == [12]
    assert 999.0 not in allowed_numbers({"a": 1, "b": [2.25, {"c": 30.04}], "flag": True})
    assert allowed_numbers({"a": 1, "b": [2.25, {"c": 30.04}]}) >= {1.0, 2.25, 2.2, 30.04, 30.0}


def test_every_token_has_a_phrase_and_a_step():
    assert set(OP_PHRASES) == set(OPERATIONS) == set(STEP_TEMPLATES)
    assert all(OP_PHRASES[t].strip() and not OP_PHRASES[t].startswith("OP_") for t in OPERATIONS)
    assert len(set(OP_PHRASES.values())) == len(OP_PHRASES)


def test_every_operation_renders_faithfully():
    """Each operation of the vocabulary (the single-operation parts of test_operations) renders without error."""
    for method in sorted(CASES):
        part, p = _part(**BASE)
        CASES[method](part, p)
        tree = part.to_tree()
        facts = record_facts(tree, part.build(), level=1, template="op_case")
        desc = deterministic_descriptions(facts, tree)
        rows = [template_paraphrases(facts, tree, seed) for seed in (0, 1)]
        assert len(desc["construction_steps"]) == len(tree["features"]), method
        assert not any("{" in t or "}" in t or "None" in t for t in _texts(desc, rows)), method
        assert not _unfaithful(facts, _texts(desc, rows)), method


# facts ---------------------------------------------------------------------------------------
def _expected_holes(tree: dict) -> int:
    """Hole count straight from the tree's arguments (independent of the module's own reading)."""
    total = 0
    for node in tree["features"]:
        args = node["args"]
        if node["op"] in ("OP_HOLE", "OP_COUNTERBORE", "OP_COUNTERSINK", "OP_THREADED_HOLE"):
            total += 1
        elif node["op"] in ("OP_HOLE_PATTERN", "OP_BOLT_CIRCLE"):
            total += args["count"]
        elif node["op"] == "OP_HOLE_GRID":
            total += args["rows"] * args["columns"]
    return total


@pytest.mark.parametrize("name,seed", SAMPLES)
def test_facts_match_the_record(name, seed):
    part, shape, tree, facts = _record(name, seed)
    bb = shape.BoundingBox()
    assert facts["bbox"] == pytest.approx({"x": round(bb.xlen, 1), "y": round(bb.ylen, 1), "z": round(bb.zlen, 1)})
    assert list(facts["size"].values()) == sorted(facts["bbox"].values(), reverse=True)
    assert list(facts["size"]) == ["length", "width", "height"]
    assert (facts["faces"], facts["edges"], facts["vertices"]) == (
        len(shape.Faces()), len(shape.Edges()), len(shape.Vertices()))
    assert facts["volume_raw"] == pytest.approx(shape.Volume(), rel=1e-6)
    assert facts["volume"] == pytest.approx(float(f"{shape.Volume():.3g}"))
    assert facts["surface_area_raw"] == pytest.approx(shape.Area(), rel=1e-6)
    assert (facts["category"], facts["template"], facts["level"], facts["units"]) == (
        part.category, name, get_template(name).level, "mm")
    assert facts["feature_count"] == len(part.nodes) == len(facts["features"])
    assert facts["op_counts"] == dict(Counter(n.op for n in part.nodes))
    assert facts["hole_count"] == _expected_holes(tree)
    assert facts["fillet_count"] == sum(n.op == "OP_FILLET" for n in part.nodes)
    assert facts["chamfer_count"] == sum(n.op == "OP_CHAMFER" for n in part.nodes)
    assert facts["pattern_count"] == sum("PATTERN" in n.op or n.op in ("OP_HOLE_GRID", "OP_BOLT_CIRCLE", "OP_MIRROR")
                                         for n in part.nodes)
    for node, feature in zip(part.nodes, facts["features"]):
        assert (feature["id"], feature["op"], feature["label"]) == (node.id, node.op, node.label)
        for dim in feature["dims"]:
            data = node.args.get(dim["arg"])
            if isinstance(data, dict) and "param" in data:
                assert dim["value"] == pytest.approx(part.params.value(data["param"]))
                assert dim["semantic_type"] == part.params.get(data["param"]).semantic_type
            elif isinstance(data, dict):
                assert dim["value"] == pytest.approx(part.params.evaluate(parse_expression(data["expr"])))
    for p, q in zip(facts["parameters"], part.params):
        assert (p["name"], p["semantic_type"]) == (q.name, q.semantic_type)
        assert p["value"] == pytest.approx(part.params.value(q.name))


@pytest.mark.parametrize("seed", range(6))
def test_drilled_plate_and_flange_holes(seed):
    part, _, _, facts = _record("drilled_plate", seed)
    holes = next(n for n in part.nodes if n.id == "holes")
    expected = holes.args["columns"] * 2 if holes.op == "OP_HOLE_GRID" else holes.args["count"]
    assert facts["hole_count"] == expected and facts["hole_feature_count"] == 1
    assert facts["hole_diameters"] == [round(part.params.value("hole_diameter"), 1)]
    assert f"{fmt_mm(part.params.value('hole_diameter'))} mm" in deterministic_descriptions(facts, part.to_tree())["caption"]
    part, _, _, facts = _record("circular_flange", seed % 3)
    bolts = next(n for n in part.nodes if n.op == "OP_BOLT_CIRCLE")
    assert facts["hole_count"] == bolts.args["count"] + 1
    radius = part.params.value("flange_radius") - part.params.value("bolt_inset")
    step = next(s for s in deterministic_descriptions(facts, part.to_tree())["construction_steps"] if "bolt circle" in s)
    assert f"{bolts.args['count']}-hole bolt circle" in step and f"radius {fmt_mm(radius)} mm" in step
    assert "top face of the disc" in step


# descriptions --------------------------------------------------------------------------------
@pytest.mark.parametrize("name,seed", SAMPLES)
def test_descriptions_are_complete_faithful_and_stable(name, seed):
    part, shape, tree, facts = _record(name, seed)
    desc = deterministic_descriptions(facts, tree)
    assert list(desc) == KEYS + ["facts"]
    assert all(isinstance(desc[k], str) and desc[k].strip() for k in TEXT_KEYS)
    steps = desc["construction_steps"]
    assert len(steps) == len(tree["features"])
    assert all(s.startswith(f"{i}. ") and s.endswith(".") for i, s in enumerate(steps, 1))
    assert desc["description"].count(". ") >= 5 and len(desc["description"]) > len(desc["summary"]) > len(desc["caption"])
    assert 2 <= desc["summary"].count(". ") + 1 <= 4 and "\n" not in desc["caption"]
    for f in facts["features"]:  # every feature is described, by a readable phrase
        assert f"Step {f['step']} ({f['phrase']}" in desc["description"]
    rows = [template_paraphrases(facts, tree, s) for s in range(6)]
    assert not _unfaithful(facts, _texts(desc, rows))
    caption = desc["caption"] + " " + " ".join(r["caption"] for r in rows)
    for pattern, ops in ((r"\bholes?\b", HOLE_OPS), (r"\bfillets\b|rounded corners", ("OP_FILLET",)),
                         (r"\bchamfers\b", ("OP_CHAMFER",)), (r"\bboss(es)?\b", ("OP_BOSS",)),
                         (r"\bshell wall\b", ("OP_SHELL",))):
        if re.search(pattern, caption):  # never a feature the record lacks (by operation or by label)
            labels = " ".join(f["label"].replace("_", " ") for f in tree["features"])
            assert any(op in facts["op_counts"] for op in ops) or re.search(pattern, labels), (pattern, caption)
    again = generate(name, seed)
    tree2 = again.to_tree()
    facts2 = record_facts(tree2, again.build(), level=facts["level"], template=name)
    text = json.dumps(desc, indent=2, ensure_ascii=False)
    assert json.dumps(deterministic_descriptions(facts2, tree2), indent=2, ensure_ascii=False) == text
    assert json.dumps(template_paraphrases(facts2, tree2, 3)) == json.dumps(rows[3])


def test_descriptions_refuse_foreign_facts():
    _, _, tree, _ = _record("drilled_plate", 0)
    _, _, _, other = _record("circular_flange", 0)
    with pytest.raises(ValueError):
        deterministic_descriptions(other, tree)
    with pytest.raises(ValueError):
        template_paraphrases(other, tree, 0)


def test_paraphrases():
    seen = set()
    for name, seed in SAMPLES[::2]:
        _, _, tree, facts = _record(name, seed)
        for s in range(4):
            row = template_paraphrases(facts, tree, s)
            assert list(row) == ["caption", "description", "prompts", "source", "prompt_template_version"]
            assert row["source"] == "template" and row["prompt_template_version"] is None
            assert len(row["prompts"]) == 3 and len(set(row["prompts"])) == 3 and all(p.strip() for p in row["prompts"])
            assert row["caption"].strip() and row["description"].strip()
            assert row == template_paraphrases(facts, tree, s)
            seen.add(json.dumps(row))
        assert len({json.dumps(template_paraphrases(facts, tree, s)) for s in range(10)}) > 1
    assert len(seen) > len(SAMPLES[::2])


def test_write_text_files(tmp_path):
    _, _, tree, facts = _record("circular_flange", 1)
    desc, row = deterministic_descriptions(facts, tree), template_paraphrases(facts, tree, 1)
    paths = write_text_files(tmp_path / "sample", desc, [row])
    assert [p.relative_to(tmp_path).as_posix() for p in paths] == [
        "sample/text/descriptions.json", "sample/text/llm_descriptions.jsonl"]
    first = [p.read_bytes() for p in paths]
    assert json.loads(first[0]) == desc and first[0].endswith(b"}\n")
    lines = first[1].decode().splitlines()
    assert len(lines) == 1 and json.loads(lines[0]) == row
    assert list(json.loads(lines[0])) == list(row)
    write_text_files(tmp_path / "sample", desc, [row])
    assert [p.read_bytes() for p in paths] == first
    assert sorted(p.name for p in (tmp_path / "sample" / "text").iterdir()) == [
        "descriptions.json", "llm_descriptions.jsonl"]


def test_construction_step_numbered_and_clause():
    _, _, tree, facts = _record("pipe_bracket", 0)
    f = facts["features"][5]
    assert construction_step(f, facts) == f"6. {construction_step(f, facts, numbered=False).capitalize()}."
    assert construction_step(f, facts) == "6. Join the pipe to the body."
