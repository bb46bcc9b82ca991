"""The strict checker of the real FllumaOne-100K training-IR grammar, and the real-dialect corpus.

* every IR of ``tests/data/dialect/`` (and the facts file's invented example) passes the checker;
* every program there follows the dialect's conventions and agrees with its IR line for line;
* the corpus covers every method of the facts file's table;
* for each rule of :data:`cadforge.cad.ir_grammar.RULES`, a minimal mutation of a valid IR that breaks
  exactly that rule is rejected with exactly that rule id.

The facts file (``../shared/reference/fllumaone-dialect.md``) may be absent (CI): the tests that read
it skip; the corpus itself is committed.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from cadforge.cad.ir_grammar import OPS, RULES, assert_ir, check_ir, format_number
from cadforge.errors import FormatError

ROOT = Path(__file__).resolve().parents[2]
CORPUS = ROOT / "tests" / "data" / "dialect"
FACTS = ROOT.parent / "shared" / "reference" / "fllumaone-dialect.md"
PROGRAMS = sorted(p.stem for p in CORPUS.glob("*.py"))

# the facts file's table: method -> op token (extrude_on_face: by its operation)
METHODS = {
    "hole_pattern": "OP_HOLE_PATTERN", "translate": "OP_TRANSLATE", "boolean_join": "OP_BOOLEAN_JOIN",
    "sketch_polygon": "OP_SKETCH", "extrude": "OP_EXTRUDE", "rectangular_pocket": "OP_RECTANGULAR_POCKET",
    "plate": "OP_PLATE", "box": "OP_BOX", "cylinder": "OP_CYLINDER", "chamfer": "OP_CHAMFER",
    "sketch_rectangle": "OP_SKETCH", "fillet": "OP_FILLET", "mirror": "OP_MIRROR", "sweep_tube": "OP_SWEEP_TUBE",
    "sketch_circle": "OP_SKETCH", "loft": "OP_LOFT", "sketch_on_face": "OP_SKETCH_ON_FACE",
    "extrude_on_face": "OP_FACE_EXTRUDE_ADD / OP_FACE_EXTRUDE_CUT", "profile_cut_on_face": "OP_PROFILE_CUT",
    "loft_adapter": "OP_LOFT_ADAPTER", "circular_pattern": "OP_CIRCULAR_PATTERN", "revolve": "OP_REVOLVE",
    "linear_pattern": "OP_LINEAR_PATTERN", "boolean_cut": "OP_BOOLEAN_CUT", "boolean_intersect": "OP_BOOLEAN_INTERSECT",
    "shell": "OP_SHELL", "ellipsoid": "OP_ELLIPSOID", "threaded_hole_on_face": "OP_THREADED_HOLE",
    "revolved_bushing": "OP_REVOLVED_BUSHING", "capsule": "OP_CAPSULE", "torus": "OP_TORUS", "wedge": "OP_WEDGE",
    "sphere": "OP_SPHERE", "clipped_offset_stock": "OP_CLIPPED_OFFSET_STOCK",
    "standoff_array_plate": "OP_STANDOFF_ARRAY_PLATE", "sensor_mount_plate": "OP_SENSOR_MOUNT_PLATE",
    "bossed_plate": "OP_BOSSED_PLATE", "shelled_cover_plate": "OP_SHELLED_COVER_PLATE",
    "ribbed_support_plate": "OP_RIBBED_SUPPORT_PLATE", "mirrored_lug_plate": "OP_MIRRORED_LUG_PLATE",
}


def _ir(name: str) -> str:
    return (CORPUS / f"{name}.ir").read_text()


def _facts() -> str:
    if not FACTS.is_file():
        pytest.skip("the facts file (../shared/reference/fllumaone-dialect.md) is not here")
    return FACTS.read_text()


def _rules(text: str) -> set[str]:
    return {problem.rule for problem in check_ir(text)}


# the corpus and the facts file's example pass --------------------------------------------------
@pytest.mark.parametrize("name", PROGRAMS)
def test_corpus_ir_passes(name: str) -> None:
    assert check_ir(_ir(name)) == []
    assert_ir(_ir(name))


def test_corpus_has_pairs_and_readme() -> None:
    assert len(PROGRAMS) >= 8
    assert sorted(p.stem for p in CORPUS.glob("*.ir")) == PROGRAMS
    readme = (CORPUS / "README.md").read_text()
    assert all(f"{name}.py" in readme for name in PROGRAMS)


def test_facts_example_passes_and_is_in_the_corpus() -> None:
    facts = _facts()
    program = re.findall(r"```python\n(.*?)```", facts, re.S)[0]
    ir = [block for block in re.findall(r"```\n(PART .*?END\n)```", facts, re.S) if "<" not in block][0]
    assert check_ir(ir) == []
    assert (CORPUS / "demo_plate.py").read_text() == program
    assert _ir("demo_plate") == ir


def _table_rows(facts: str) -> dict[str, str]:
    rows = re.findall(r"^\| (\w+) \| [\d ]+\| .*? \| (OP_[^|]*?) \| ", facts, re.M)
    return {method: token for method, token in rows}


def test_method_list_is_the_facts_table() -> None:
    rows = _table_rows(_facts())
    assert sorted(rows) == sorted(METHODS)
    for method, token in rows.items():
        if token.startswith("OP_<"):  # "OP_<METHOD in capitals>"
            token = f"OP_{method.upper()}"
        assert METHODS[method] in token, method


def test_every_table_token_is_in_ops() -> None:
    tokens = {t for token in METHODS.values() for t in token.split(" / ")}
    assert tokens == set(OPS)


# programs: conventions and agreement with their IR ---------------------------------------------
def _call_name(node: ast.expr) -> str:
    assert isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute), ast.dump(node)
    assert isinstance(node.func.value, ast.Name)
    return f"{node.func.value.id}.{node.func.attr}"


def _literal(node: ast.expr) -> object:
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        value = _literal(node.operand)
        return f"-{value}" if isinstance(value, str) else -value  # type: ignore[operator]
    if isinstance(node, ast.Subscript):
        assert isinstance(node.value, ast.Name) and node.value.id == "params", "only params[...] is subscripted"
        assert isinstance(node.slice, ast.Constant)
        return f"@{node.slice.value}"
    if isinstance(node, (ast.List, ast.Tuple)):
        return [_literal(item) for item in node.elts]
    if isinstance(node, ast.Call):  # a selector: x.top_face()
        assert not node.args and not node.keywords
        return _call_name(node)
    if isinstance(node, ast.Name):
        return node.id
    assert isinstance(node, ast.Constant), f"no arithmetic inside calls: {ast.dump(node)}"
    return node.value


def _ir_value(value: object) -> str:
    if isinstance(value, list):
        return "[" + ",".join(_ir_value(v) for v in value) + "]"
    if isinstance(value, bool) or isinstance(value, (int, float)):
        return format_number(value)
    if value is None:
        return "None"
    text = str(value)
    return "THROUGH" if text == "through" else text


def _program(name: str) -> tuple[list[ast.Call], ast.Call, list[tuple[str, str, ast.Call]]]:
    tree = ast.parse((CORPUS / f"{name}.py").read_text())
    body = tree.body
    assert not [n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))], "no import line"
    assert ast.unparse(body[0]) == "params = Parameters()"
    assert ast.unparse(body[-1]) == "__all__ = ['part']"
    adds = [n.value for n in body[1:-1] if isinstance(n, ast.Expr)]
    assigns = [n for n in body[1:-1] if isinstance(n, ast.Assign)]
    assert len(adds) + len(assigns) == len(body) - 2
    assert ast.unparse(assigns[0].targets[0]) == "part"
    part = assigns[0].value
    calls = []
    for node in assigns[1:]:
        assert isinstance(node.value, ast.Call) and isinstance(node.targets[0], ast.Name)
        calls.append((node.targets[0].id, _call_name(node.value), node.value))
    return [add for add in adds if isinstance(add, ast.Call)], part, calls  # type: ignore[return-value]


@pytest.mark.parametrize("name", PROGRAMS)
def test_program_conventions(name: str) -> None:
    adds, part, calls = _program(name)
    names = [add.args[0].value for add in adds]  # type: ignore[attr-defined]
    assert names == sorted(names) and len(set(names)) == len(names), "alphabetical, once each"
    for add in adds:
        assert _call_name(add) == "params.add" and len(add.args) == 2
        keys = [k.arg for k in add.keywords]
        assert keys in (["min", "max", "semantic_type"], ["min", "max", "expression", "semantic_type"]), keys
    assert isinstance(part, ast.Call) and ast.unparse(part.func) == "Part" and len(part.args) == 1
    assert [k.arg for k in part.keywords] == ["category", "parameters", "seed", "sample_id", "units"]
    assert _literal(part.keywords[4].value) == "mm" and _literal(part.keywords[3].value) == _literal(part.args[0])
    for _, method, call in calls:
        assert method.startswith("part.") and method[5:] in METHODS
        keys = [k.arg for k in call.keywords]
        assert not call.args and keys[0] == "name" and keys[-1] == "semantic_type", method
        for keyword in call.keywords:
            _literal(keyword.value)  # no arithmetic inside calls


@pytest.mark.parametrize("name", PROGRAMS)
def test_program_agrees_with_its_ir(name: str) -> None:
    adds, part, calls = _program(name)
    lines = _ir(name).splitlines()
    kw = {k.arg: _literal(k.value) for k in part.keywords}
    assert lines[0] == f"PART {_literal(part.args[0])} CAT {kw['category']} UNITS mm SEED {kw['seed']}"
    params = [line for line in lines if line.startswith("PARAM ")]
    assert len(params) == len(adds)
    for add, line in zip(adds, params):
        k = {key.arg: _literal(key.value) for key in add.keywords}
        expr = f" EXPR {str(k['expression']).replace(' ', '')}" if "expression" in k else ""
        value = _ir_value(_literal(add.args[1]))
        assert line == f"PARAM {_literal(add.args[0])} {value} MIN {_ir_value(k['min'])} MAX {_ir_value(k['max'])}{expr} " \
                       f"SEM {k['semantic_type']}"
    features = [line.split() for line in lines if line.startswith("F ")]
    assert len(features) == len(calls)
    for (_, method, call), tokens in zip(calls, features):
        k = {key.arg: _literal(key.value) for key in call.keywords}
        token = METHODS[method[5:]]
        if method == "part.extrude_on_face":
            token = "OP_FACE_EXTRUDE_ADD" if k["operation"] == "join" else "OP_FACE_EXTRUDE_CUT"
        assert (tokens[2], tokens[4]) == (token, k["semantic_type"])
        entries = dict(e.split("=", 1) for e in tokens[tokens.index("PARAMS") + 1:]) if "PARAMS" in tokens else {}
        for key, value in k.items():
            if key in entries:
                assert entries[key] == _ir_value(value), (name, method, key)


def test_corpus_covers_every_method() -> None:
    used = {method[5:] for name in PROGRAMS for _, method, _ in _program(name)[2]}
    assert set(METHODS) - used == set()
    selectors = "".join(_ir(name) for name in PROGRAMS)
    assert all(f".{s}" in selectors for s in ("top_face", "top_outer_edges", "pocket_edges"))


# mutations: each breaks exactly one rule -------------------------------------------------------
DEMO = "demo_plate"
_DEMO_F_LINES = "".join(line for line in _ir(DEMO).splitlines(keepends=True) if line.startswith("F "))
MUTATIONS = [  # (rule, corpus file, text to replace, replacement): every occurrence is replaced
    ("blank-line", DEMO, "SEM chamfer_distance\n", "SEM chamfer_distance\n\n"),
    ("trailing-space", DEMO, "SEM chamfer_distance\n", "SEM chamfer_distance \n"),
    ("trailing-space", DEMO, "SEM chamfer_distance\n", "SEM chamfer_distance\r\n"),
    ("spacing", DEMO, "PARAM edge_break 0.6", "PARAM edge_break  0.6"),
    ("spacing", DEMO, "PARAM edge_break", "PARAM\tedge_break"),
    ("line-kind", DEMO, "END\n", "NOTE demo\nEND\n"),
    ("line-order", DEMO, "END\n", "PARAM zeta 1 MIN 0 MAX 2 SEM extra\nEND\n"),
    ("line-order", DEMO, "END\n", "PART sample_0000042 CAT demo_plate UNITS mm SEED 42\nEND\n"),
    ("line-order", DEMO, _DEMO_F_LINES, ""),
    ("end", DEMO, "END\n", ""),
    ("end", DEMO, "END\n", "END"),
    ("end", DEMO, "END\n", "END\n\n"),
    ("end", DEMO, "END\n", "END\nEND\n"),
    ("end", DEMO, "END\n", "END here\n"),
    ("header", DEMO, "UNITS mm", "UNITS inch"),
    ("header", DEMO, "SEED 42", "SEED 042"),
    ("header", DEMO, "SEED 42", "SEED -42"),
    ("header", DEMO, "PART sample_0000042 CAT demo_plate UNITS mm SEED 42\n", ""),
    ("header", DEMO, "CAT demo_plate", "CAT Demo-Plate"),
    ("param-syntax", DEMO, "2.5 MIN 1 MAX 5", "2.5 MAX 5 MIN 1"),
    ("param-syntax", DEMO, "SEM overall_width\n", "SEM overall_width\nPARAM zeta-x 1 MIN 0 MAX 2 SEM extra\n"),
    ("param-syntax", DEMO, " SEM hole_radius", ""),
    ("param-bounds", DEMO, "MIN 1 MAX 5", "MIN 1"),
    ("param-bounds", DEMO, "2.5 MIN 1 MAX 5", "2.5 MAX 5"),
    ("param-order", DEMO, "PARAM bore_radius 2.5 MIN 1 MAX 5 SEM hole_radius\nPARAM edge_break 0.6 MIN 0.2 MAX 1.5 SEM chamfer_distance",
     "PARAM edge_break 0.6 MIN 0.2 MAX 1.5 SEM chamfer_distance\nPARAM bore_radius 2.5 MIN 1 MAX 5 SEM hole_radius"),
    ("param-duplicate", DEMO, "PARAM edge_break 0.6 MIN 0.2 MAX 1.5 SEM chamfer_distance\n",
     "PARAM edge_break 0.6 MIN 0.2 MAX 1.5 SEM chamfer_distance\nPARAM edge_break 0.6 MIN 0.2 MAX 1.5 SEM chamfer_distance\n"),
    ("param-range", DEMO, "edge_break 0.6 MIN", "edge_break 1.6 MIN"),
    ("number", DEMO, "MAX 5 SEM", "MAX 5.0 SEM"),
    ("number", DEMO, "bore_radius 2.5", "bore_radius 2.50"),
    ("number", DEMO, "bore_radius 2.5", "bore_radius +2.5"),
    ("number", DEMO, "bore_radius 2.5", "bore_radius 2.5000000000000001"),
    ("number", DEMO, "edge_break 0.6", "edge_break .6"),
    ("number", DEMO, "MAX 120", "MAX 1.2e2"),
    ("number", DEMO, "MIN 5 MAX 20", "MIN 05 MAX 20"),
    ("number", DEMO, "count=2", "count=2.0"),
    ("number", DEMO, "[@hole_inset,0]", "[@hole_inset,-0]"),
    ("sem", DEMO, "SEM hole_radius", "SEM HoleRadius"),
    ("sem", DEMO, "SEM base_plate", "SEM base-plate"),
    ("expr-syntax", DEMO, "plate_length*0.15", "plate_length**0.15"),
    ("expr-syntax", DEMO, "plate_length*0.15", "abs(plate_length)*0.15"),
    ("expr-syntax", DEMO, "plate_length*0.15", "min(plate_length)*0.15"),
    ("expr-syntax", DEMO, "plate_length*0.15", "plate_length*0.15+"),
    ("expr-syntax", DEMO, "plate_length*0.15", "plate_length*0.15;x"),
    ("expr-name", DEMO, "plate_length*0.15", "plate_len*0.15"),
    ("expr-cycle", DEMO, "plate_length*0.15", "hole_inset*1"),
    ("expr-value", DEMO, "hole_inset 9 MIN", "hole_inset 10 MIN"),
    ("f-syntax", DEMO, "PARAMS distance=@edge_break", "PARAMS"),
    ("f-syntax", DEMO, "F chamfer_001 OP_CHAMFER SEM outer_chamfer ROLE", "F chamfer_001 OP_CHAMFER ROLE"),
    ("f-keyword-order", DEMO, "DEP hole_001 TARGET hole_001.top_outer_edges",
     "TARGET hole_001.top_outer_edges DEP hole_001"),
    ("f-keyword-order", DEMO, "DEP hole_001 TARGET", "DEP hole_001 DEP hole_001 TARGET"),
    ("f-keyword-order", DEMO, "DEP hole_001 TARGET hole_001.top_outer_edges PARAMS distance=@edge_break",
     "DEP hole_001 PARAMS distance=@edge_break TARGET hole_001.top_outer_edges"),
    ("op-token", DEMO, "OP_CHAMFER", "op_chamfer"),
    ("op-token", DEMO, "OP_CHAMFER", "OP_Chamfer"),
    ("id-format", DEMO, "hole_001", "hole_1"),
    ("id-format", DEMO, "hole_001", "hole_0001"),
    ("id-counter", DEMO, "hole_001", "hole_002"),
    ("id-counter", DEMO, "chamfer_001", "chamfer_000"),
    ("id-counter", "pocketed_block", "F cylinder_001 OP_CYLINDER SEM boss ROLE secondary_feature PARAMS height=@boss_height "
     "radius=@boss_radius", "F cylinder_002 OP_CYLINDER SEM boss ROLE secondary_feature PARAMS height=@boss_height "
     "radius=@boss_radius\nF cylinder_001 OP_CYLINDER SEM boss ROLE secondary_feature PARAMS height=@boss_height "
     "radius=@boss_radius"),
    ("id-base", DEMO, "hole_001", "holes_001"),
    ("id-base", DEMO, "hole_001", "hole_pattern_001"),
    ("role", DEMO, "ROLE finishing_feature", "ROLE finishing"),
    ("role", DEMO, "ROLE primary_body", "ROLE base_feature"),
    ("op-role", DEMO, "ROLE finishing_feature", "ROLE secondary_feature"),
    ("op-role", "pin_wheel", "SEM radial_pin ROLE secondary_feature", "SEM radial_pin ROLE primary_body"),
    ("op-role", "pin_wheel", "SEM hub_body ROLE primary_body", "SEM hub_body ROLE secondary_feature"),
    ("op-role", "face_boss", "SEM raised_boss ROLE functional_feature", "SEM raised_boss ROLE functional_cut"),
    ("list-spacing", DEMO, "[[@hole_inset,0],", "[[@hole_inset, 0],"),
    ("list-spacing", "pocketed_block", "DEP fillet_001,translate_001", "DEP fillet_001, translate_001"),
    ("list-spacing", "pocketed_block", "TARGET fillet_001,translate_001", "TARGET fillet_001, translate_001"),
    ("list-spacing", "face_boss", "{feature:plate_001,selector", "{feature:plate_001, selector"),
    ("dep", DEMO, "DEP plate_001 TARGET", "DEP plate_001,plate_001 TARGET"),
    ("dep", DEMO, "DEP plate_001 TARGET", "DEP plate_001, TARGET"),
    ("dep", DEMO, "DEP plate_001 TARGET", "DEP plate_001,Plate TARGET"),
    ("dep-ref", DEMO, "DEP plate_001 TARGET", "DEP plate_001,chamfer_001 TARGET"),
    ("dep-ref", DEMO, "DEP plate_001 TARGET", "DEP plate_001,box_001 TARGET"),
    ("target", DEMO, "hole_001.top_outer_edges", "hole_001.side_face"),
    ("target", DEMO, "hole_001.top_outer_edges", "hole_001."),
    ("target", "pocketed_block", "TARGET fillet_001,translate_001", "TARGET fillet_001,translate_001,fillet_001"),
    ("target-ref", DEMO, "TARGET plate_001.top_face", "TARGET chamfer_001.top_face"),
    ("target-dep", "pocketed_block", "TARGET fillet_001,translate_001", "TARGET fillet_001,cylinder_001"),
    ("target-kind", DEMO, "TARGET plate_001.top_face", "TARGET plate_001"),
    ("target-kind", DEMO, "TARGET hole_001.top_outer_edges", "TARGET hole_001"),
    ("target-kind", "pocketed_block", "TARGET fillet_001,translate_001", "TARGET fillet_001"),
    ("target-kind", "grooved_hex", "DEP sketch_001 TARGET sketch_001 PARAMS height", "DEP sketch_001 TARGET sketch_001.top_face "
     "PARAMS height"),
    ("target-kind", "face_boss", "TARGET face_sketch_001,plate_001.top_face", "TARGET plate_001.top_face,face_sketch_001"),
    ("op-keywords", "pin_wheel", "ROLE secondary_feature PARAMS height=@hub_height",
     "ROLE secondary_feature DEP cylinder_001 PARAMS height=@hub_height"),
    ("op-keywords", "pin_wheel", "DEP box_001 PARAMS", "PARAMS"),
    ("op-keywords", "pin_wheel", "DEP translate_001 PARAMS count", "DEP translate_001 TARGET translate_001 PARAMS count"),
    ("op-keywords", DEMO, " PARAMS distance=@edge_break", ""),
    ("params-syntax", DEMO, "PARAMS distance=@edge_break", "PARAMS distance"),
    ("params-syntax", DEMO, "PARAMS distance=@edge_break", "PARAMS Distance=@edge_break"),
    ("params-syntax", DEMO, "PARAMS distance=@edge_break", "PARAMS distance="),
    ("params-order", DEMO, "count=2 depth=THROUGH", "depth=THROUGH count=2"),
    ("params-duplicate", DEMO, "PARAMS distance=@edge_break", "PARAMS distance=@edge_break distance=@edge_break"),
    ("op-params", DEMO, "count=2 ", ""),
    ("op-params", DEMO, "PARAMS distance=@edge_break", "PARAMS distance=@edge_break name=outer_break"),
    ("op-params", "face_boss", "PARAMS height=@boss_height operation=join", "PARAMS height=@boss_height operation=cut"),
    ("op-params", "lofted_transition", "profile_type=circle", "profile_type=ellipse"),
    ("op-params", "lofted_transition", "radius=@base_radius segments=@circle_segments", "radius=@base_radius"),
    ("hole-count", DEMO, "count=2", "count=3"),
    ("hole-count", "sensor_stack", "hole_count=4", "hole_count=2"),
    ("value", DEMO, "radius=@bore_radius", "radius=@bore_radius*2"),
    ("value", DEMO, "distance=@edge_break", "distance=+@edge_break"),
    ("value", DEMO, "[-@hole_inset,0]]", "[-@hole_inset,0]]]"),
    ("value", DEMO, "[-@hole_inset,0]]", "[-@hole_inset,0,]]"),
    ("value", DEMO, "distance=@edge_break", "distance=$x"),
    ("value", "face_boss", "{feature:plate_001,", "{feature,"),
    ("param-ref", DEMO, "radius=@bore_radius", "radius=@bore_radiu"),
    ("param-ref", DEMO, "[-@hole_inset,0]", "[-@hole_insets,0]"),
    ("through", DEMO, "depth=THROUGH", "depth='through'"),
    ("through", DEMO, "depth=THROUGH", "depth=through"),
    ("through", DEMO, "depth=THROUGH", "depth=Through"),
    ("bare-string", "lug_rail", "axis=X", "axis='X'"),
    ("bare-string", "lug_rail", "axis=X", 'axis="X"'),
    ("value-bool", "grooved_hex", "closed=1", "closed=True"),
    ("value-bool", "grooved_hex", "closed=1", "closed=false"),
    ("dict-order", "face_boss", "{feature:plate_001,selector:top_face,", "{selector:top_face,feature:plate_001,"),
    ("dict-order", "face_boss", "{feature:plate_001,selector:top_face,", "{feature:plate_001,feature:top_face,"),
]


@pytest.mark.parametrize(("rule", "name", "old", "new"), MUTATIONS, ids=[f"{m[0]}-{i}" for i, m in enumerate(MUTATIONS)])
def test_mutation_breaks_exactly_its_rule(rule: str, name: str, old: str, new: str) -> None:
    text = _ir(name)
    assert old in text, f"the mutation's text is not in {name}.ir"
    mutated = text.replace(old, new)
    assert _rules(mutated) == {rule}, check_ir(mutated)
    with pytest.raises(FormatError, match=re.escape(f"[{rule}]")):
        assert_ir(mutated)


def test_every_rule_has_a_mutation() -> None:
    assert {m[0] for m in MUTATIONS} == set(RULES)


# readings the rules allow ----------------------------------------------------------------------
@pytest.mark.parametrize(("name", "old", "new"), [
    (DEMO, "EXPR plate_length*0.15", "EXPR min(plate_length*0.15,max(plate_width,-1)/2)"),  # names later params
    (DEMO, "END\n", "F slot_001 OP_SLOT SEM slot ROLE functional_cut DEP chamfer_001 TARGET chamfer_001.top_face "
                    "PARAMS length=5\nEND\n"),  # an op outside the table: base = token in lower case
    (DEMO, "depth=THROUGH", "depth=@plate_thickness"),
    (DEMO, "distance=@edge_break", "distance=0.6"),  # literals are allowed
    ("lug_rail", "axis=X plane=None", "axis=X extra={a:[1,-2.5],b:{c:@lug_y}} plane=None"),  # other keys, nested dicts
    ("rounded_cube", "faces_to_remove=[0]", "faces_to_remove=[]"),
])
def test_valid_variants(name: str, old: str, new: str) -> None:
    text = _ir(name)
    assert old in text
    assert check_ir(text.replace(old, new)) == []


def test_problems_carry_line_numbers_in_order() -> None:
    text = _ir(DEMO).replace("MAX 5 SEM", "MAX 5.0 SEM").replace("ROLE finishing_feature", "ROLE finishing")
    problems = check_ir(text)
    assert [(p.line, p.rule) for p in problems] == [(2, "number"), (10, "role")]
    with pytest.raises(FormatError) as info:
        assert_ir(text)
    assert info.value.line == 2


def test_blank_text_is_rejected() -> None:
    assert "end" in _rules("") and check_ir("") != []


# number formatting -----------------------------------------------------------------------------
@pytest.mark.parametrize(("value", "text"), [
    (3.0, "3"), (3, "3"), (0.55, "0.55"), (-0.57, "-0.57"), (5.55, "5.55"), (0.0, "0"), (-0.0, "0"), (True, "1"),
    (False, "0"), (1e-05, "0.00001"), (1e16, "10000000000000000"), (0.1 + 0.2, "0.30000000000000004"), (-22.5, "-22.5"),
])
def test_format_number(value: float, text: str) -> None:
    assert format_number(value) == text
    assert _rules(_ir(DEMO).replace("distance=@edge_break", f"distance={text}")) == set()
