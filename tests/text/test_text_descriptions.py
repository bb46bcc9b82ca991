"""Deterministic sample text: facts against the kernel record, descriptions, paraphrases, files.

Operations are exercised through programs in the real dialect (no import line): the hand-written corpus of
``tests/data/dialect`` (built by the kernel) and ``tests/text/data/ext_ops.py`` (every other method, recorded
only, its facts taken on a stand-in solid); the template families through their generated parts.
"""

from __future__ import annotations

import json
import re
from collections import Counter
from functools import cache
from pathlib import Path

import pytest

from cadforge.cad.program import load_program
from cadforge.cad.vocabulary import BY_METHOD, BY_TOKEN, OPERATIONS
from cadforge.evaluation.program_metrics import parse_program
from cadforge.templates import all_templates, generate, get_template
from cadforge.text.descriptions import (
    HOLE_OPS,
    OP_PHRASES,
    SKETCH_PHRASES,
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
from cadforge.text.facts import GENERATOR_WORDS, display_name, parameter_values
from cadforge.text.faithfulness import RecordIndex, check_answer, check_text
from cadforge.text.phrases import phrase, phrase_key
from tests.conftest import STARTERS as _STARTERS

KEYS = ["caption", "short_caption", "summary", "description", "deterministic_caption", "construction_steps"]
TEXT_KEYS = KEYS[:5]
STARTERS = set(_STARTERS)
SAMPLES = [(t.name, seed) for t in all_templates() for seed in ((0, 1, 2) if t.name in STARTERS else (0,))]
SAMPLES += [("drilled_plate", seed) for seed in range(3, 8)] + [("circular_flange", seed) for seed in range(3, 6)]
ROOT = Path(__file__).resolve().parents[2]
CORPUS = sorted((ROOT / "tests" / "data" / "dialect").glob("*.py"))
EXT_OPS = Path(__file__).with_name("data") / "ext_ops.py"


@cache
def _record(name: str, seed: int):
    part = generate(name, seed)
    shape = part.build()
    tree = part.to_tree()
    facts = record_facts(tree, shape, level=get_template(name).level, template=name)
    return part, shape, tree, facts


@cache
def _program_record(path: Path):
    """(part, tree, facts) of a dialect program; ``ext_ops`` is recorded only (a stand-in box for its solid)."""
    import cadquery as cq

    part = load_program(path.read_text())
    shape = cq.Solid.makeBox(80, 60, 20) if path == EXT_OPS else part.build()
    tree = part.to_tree()
    return part, tree, record_facts(tree, shape, level=3, template=path.stem)


def _texts(desc: dict, rows: list[dict]) -> list[str]:
    out = [desc[k] for k in TEXT_KEYS] + list(desc["construction_steps"])
    for row in rows:
        out += [row["caption"], row["description"], *row["prompts"]]
    return out


def _unfaithful(facts: dict, texts: list[str]) -> list[tuple[float, str]]:
    allowed = allowed_numbers(facts)
    return [(n, t[:100]) for t in texts for n in text_numbers(t) if n not in allowed]


def _checked(desc: dict, rows: list[dict], facts: dict) -> list[str]:
    """Mismatches the faithfulness checker finds in the record's own short texts and paraphrases."""
    index = RecordIndex(facts)
    texts = [desc[k] for k in ("caption", "short_caption", "summary")] + desc["construction_steps"]
    return [str(m) for t in texts for m in check_text(t, index)] + [str(m) for r in rows for m in check_answer(r, index)]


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


def test_names_and_parameter_values_from_the_tree():
    node = {"id": "hole_001", "name": "corner_holes", "semantic_type": "mounting_hole"}
    assert display_name(node) == "corner holes"
    assert display_name({**node, "name": "hole_001"}) == "mounting hole"  # the default name: its semantic words
    assert display_name({**node, "name": "hole_2"}) == "hole_2"  # a digit stays glued (not a number of the text)
    for unreadable in ("M6 tap", "hole 2", "template_hole", "level_step"):
        assert display_name({**node, "name": unreadable}) == "mounting hole", unreadable
    params = [{"name": "hole_inset", "value": 9.0, "expression": "plate_length * 0.15"},
              {"name": "plate_length", "value": 60.0, "expression": None},
              {"name": "rest", "value": 3.0, "expression": "missing + 1"}]  # an undeclared name keeps its value
    assert parameter_values(params) == {"hole_inset": pytest.approx(9.0), "plate_length": 60.0, "rest": 3.0}


def test_every_token_has_a_phrase_and_a_step():
    assert set(OP_PHRASES) == set(OPERATIONS)
    assert {spec.ir_fixed["profile_type"] for spec in BY_TOKEN["OP_SKETCH"]} <= set(SKETCH_PHRASES)
    assert set(SKETCH_PHRASES) == {m[len("sketch_"):] for m, s in BY_METHOD.items()
                                   if s.returns == "sketch" and m.startswith("sketch_") and m != "sketch_on_face"}
    keys = {phrase_key(token, spec.method) for spec in BY_METHOD.values() for token in spec.tokens}
    assert keys == set(STEP_TEMPLATES)
    nouns = [phrase(key, "") for key in STEP_TEMPLATES]
    assert all(n.strip() and not n.startswith("OP_") for n in nouns) and len(set(nouns)) == len(nouns)
    assert not any(GENERATOR_WORDS.search(t) for t in list(STEP_TEMPLATES.values()) + nouns)


def test_the_programs_cover_every_method():
    called = set(parse_program(EXT_OPS.read_text()).ops)
    for path in CORPUS:
        called |= set(parse_program(path.read_text()).ops)
    assert called == set(BY_METHOD)


@pytest.mark.parametrize("path", [*CORPUS, EXT_OPS], ids=lambda p: p.stem)
def test_every_operation_renders_faithfully(path):
    """Each operation of the vocabulary, in a dialect program, renders without a gap, a foreign number or a false
    feature word."""
    _, tree, facts = _program_record(path)
    desc = deterministic_descriptions(facts, tree)
    rows = [template_paraphrases(facts, tree, seed) for seed in (0, 1)]
    assert len(desc["construction_steps"]) == len(tree["features"])
    texts = _texts(desc, rows)
    assert not any("{" in t or "}" in t or "None" in t for t in texts)
    assert not _unfaithful(facts, texts)
    assert not _checked(desc, rows, facts)
    assert not any(GENERATOR_WORDS.search(t) for t in texts)
    assert not re.search(r"\ba (?:8|11\b|18\b|[aeio])", " ".join(texts))  # "an 80 mm plate", "an outer chamfer"


def test_demo_plate_text():
    """The facts file's own example, word by word where it matters."""
    _, tree, facts = _program_record(CORPUS[[p.stem for p in CORPUS].index("demo_plate")])
    steps = deterministic_descriptions(facts, tree)["construction_steps"]
    assert steps == ["1. Create a 60 x 40 mm plate, 5 mm thick.",
                     "2. Drill 2 holes of radius 2.5 mm through all in the top face of the base.",
                     "3. Chamfer the top outer edges of the body by 0.6 mm."]
    assert [f["name"] for f in facts["features"]] == ["base", "corner holes", "outer break"]
    assert facts["hole_count"] == 2 and facts["hole_diameters"] == [5.0] and facts["chamfer_count"] == 1
    inset = next(p for p in facts["parameters"] if p["name"] == "hole_inset")
    assert inset == {"name": "hole_inset", "value": 9.0, "semantic_type": "hole_spacing", "unit": "mm", "derived": True,
                     "expression": "plate_length * 0.15"}
    assert construction_step(facts["features"][2], facts) == \
        f"3. {construction_step(facts['features'][2], facts, numbered=False).capitalize()}."


# facts ---------------------------------------------------------------------------------------
def _expected_holes(tree: dict) -> int:
    """Hole count straight from the tree's arguments (independent of the module's own reading)."""
    total = 0
    for node in tree["features"]:
        args = node["args"]
        if node["op"] in ("OP_HOLE", "OP_COUNTERBORE", "OP_COUNTERSINK", "OP_THREADED_HOLE"):
            total += 1
        elif node["op"] == "OP_HOLE_PATTERN":
            total += len(args["positions"])
        elif node["op"] == "OP_BOLT_CIRCLE":
            total += args["count"]
        elif node["op"] == "OP_HOLE_GRID":
            total += args["rows"] * args["columns"]
        elif node["op"] in HOLE_OPS:  # a composite plate
            total += len(args.get("hole_positions", args.get("positions", [])))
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
    assert (facts["sample_id"], facts["category"], facts["family"], facts["complexity"], facts["units"]) == (
        part.sample_id, part.category, name, get_template(name).level, "mm")
    assert "template" not in facts and "level" not in facts
    assert facts["feature_count"] == len(part.nodes) == len(facts["features"])
    assert facts["op_counts"] == dict(Counter(n.op for n in part.nodes))
    assert facts["hole_count"] == _expected_holes(tree)
    assert facts["fillet_count"] == sum(n.op == "OP_FILLET" for n in part.nodes)
    assert facts["chamfer_count"] == sum(n.op in ("OP_CHAMFER", "OP_SENSOR_MOUNT_PLATE") for n in part.nodes)
    assert facts["pattern_count"] == sum("PATTERN" in n.op or n.op in ("OP_HOLE_GRID", "OP_BOLT_CIRCLE", "OP_MIRROR")
                                         for n in part.nodes)
    for node, feature in zip(part.nodes, facts["features"]):
        assert (feature["id"], feature["op"], feature["method"], feature["label"], feature["semantic_type"]) == (
            node.id, node.op, node.method, node.label, node.semantic_type)
        for dim in feature["dims"]:
            data = node.args.get(dim["arg"])
            if isinstance(data, dict) and "param" in data:
                assert dim["value"] == pytest.approx(part.params.value(data["param"]))
                assert dim["semantic_type"] == part.params.get(data["param"]).semantic_type
            elif isinstance(data, dict) and "neg" in data:
                assert dim["value"] == pytest.approx(-part.params.value(data["neg"])) and dim["negated"]
    for p in facts["parameters"]:
        q = part.params.get(p["name"])
        assert (p["semantic_type"], p["expression"], p["derived"]) == (q.semantic_type, q.expression, q.is_derived)
        assert p["value"] == pytest.approx(part.params.value(q.name), abs=1e-6)


def test_hole_features_are_counted():
    for name, seed in [("drilled_plate", s) for s in range(4)] + [("circular_flange", s) for s in range(3)]:
        part, _, tree, facts = _record(name, seed)
        holes = [n for n in part.nodes if n.op in HOLE_OPS]
        assert holes and facts["hole_feature_count"] == len(holes)
        assert facts["hole_count"] == _expected_holes(tree) > 0
        caption = deterministic_descriptions(facts, tree)["caption"]
        sizes = [v for f in facts["features"] if f["op"] in HOLE_OPS for d in f["dims"]
                 if d["arg"] in ("diameter", "radius", "major_diameter") for v in [d["value"]]]
        assert "hole" in caption and any(f"{fmt_mm(v)} mm" in caption for v in sizes), caption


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
    assert not _checked(desc, rows, facts)
    # text hygiene (issue 14): no word of the generator, neither in the texts nor in the facts they carry
    assert not GENERATOR_WORDS.search(json.dumps(desc)), GENERATOR_WORDS.search(json.dumps(desc))
    assert not any(GENERATOR_WORDS.search(json.dumps({k: v for k, v in r.items() if k != "source"})) for r in rows)
    caption = desc["caption"] + " " + " ".join(r["caption"] for r in rows)
    for pattern, ops in ((r"\bholes?\b", HOLE_OPS), (r"\bfillets\b|rounded corners", ("OP_FILLET",)),
                         (r"\bchamfers\b", ("OP_CHAMFER",)), (r"\bboss(es)?\b", ("OP_BOSS",)),
                         (r"\bshell wall\b", ("OP_SHELL",))):
        if re.search(pattern, caption):  # never a feature the record lacks (by operation or by its words)
            said = " ".join(f"{f['semantic_type'].replace('_', ' ')} {f['name']}" for f in facts["features"])
            assert any(op in facts["op_counts"] for op in ops) or re.search(pattern, said), (pattern, caption)
    again = generate(name, seed)
    tree2 = again.to_tree()
    facts2 = record_facts(tree2, again.build(), level=facts["complexity"], template=name)
    text = json.dumps(desc, indent=2, ensure_ascii=False)
    assert json.dumps(deterministic_descriptions(facts2, tree2), indent=2, ensure_ascii=False) == text
    assert json.dumps(template_paraphrases(facts2, tree2, 3)) == json.dumps(rows[3])


def test_descriptions_refuse_foreign_facts():
    _, tree, _ = _program_record(CORPUS[0])
    _, _, other = _program_record(CORPUS[1])
    with pytest.raises(ValueError):
        deterministic_descriptions(other, tree)
    with pytest.raises(ValueError):
        template_paraphrases(other, tree, 0)


def test_paraphrases():
    seen = set()
    records = [_record(name, seed)[2:] for name, seed in SAMPLES[::4]] + [_program_record(p)[1:] for p in CORPUS[::3]]
    for tree, facts in records:
        for s in range(4):
            row = template_paraphrases(facts, tree, s)
            assert list(row) == ["caption", "description", "prompts", "source", "prompt_template_version"]
            assert row["source"] == "template" and row["prompt_template_version"] is None
            assert len(row["prompts"]) == 3 and len(set(row["prompts"])) == 3 and all(p.strip() for p in row["prompts"])
            assert row["caption"].strip() and row["description"].strip()
            assert row == template_paraphrases(facts, tree, s)
            seen.add(json.dumps(row))
        assert len({json.dumps(template_paraphrases(facts, tree, s)) for s in range(10)}) > 1
    assert len(seen) > len(records)


def test_write_text_files(tmp_path):
    _, tree, facts = _program_record(CORPUS[0])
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


def test_a_joined_tool_is_named_and_placements_are_construction():
    """pin_wheel: a cylinder, a pin moved and patterned, joined: the pattern is the added feature."""
    _, tree, facts = _program_record(CORPUS[[p.stem for p in CORPUS].index("pin_wheel")])
    desc = deterministic_descriptions(facts, tree)
    assert desc["caption"].startswith("A ") and "built on a cylinder" in desc["caption"]
    assert "added" in desc["caption"] and "translation" not in desc["caption"]
    assert desc["short_caption"].endswith("with circular pattern")
    assert desc["construction_steps"][-1].startswith("5. Join the ")
