"""Each formatting rule of the training IR writer (``cadforge.cad.render``), on small parts made in the dialect."""

from __future__ import annotations

import pytest

from cadforge.cad.ir_grammar import check_ir
from cadforge.cad.parameters import Parameters
from cadforge.cad.part import Part
from cadforge.cad.training_ir import ir_to_tree
from cadforge.errors import FormatError


def _plate(**params_extra) -> tuple[Part, Parameters]:
    params = Parameters()
    params.add("width", 60.0, min=30.0, max=120.0, semantic_type="overall_width")
    params.add("height", 40.0, min=20.0, max=80.0, semantic_type="overall_height")
    params.add("thickness", 5.0, min=2.0, max=12.0, semantic_type="thickness")
    params.add("inset", 9.0, min=5.0, max=20.0, expression="width * 0.15", semantic_type="hole_spacing")
    part = Part("sample_0000007", category="demo", parameters=params, seed=7, sample_id="sample_0000007", units="mm")
    return part, params


def _lines(part: Part) -> list[str]:
    ir = part.to_ir()
    assert check_ir(ir) == [], check_ir(ir)
    return ir.splitlines()


def test_header_params_alphabetical_with_bounds_and_expr_without_spaces():
    part, params = _plate()
    part.plate(name="base", width=params["width"], height=params["height"], thickness=params["thickness"])
    lines = _lines(part)
    assert lines[0] == "PART sample_0000007 CAT demo UNITS mm SEED 7"
    assert lines[1:5] == ["PARAM height 40 MIN 20 MAX 80 SEM overall_height",
                          "PARAM inset 9 MIN 5 MAX 20 EXPR width*0.15 SEM hole_spacing",
                          "PARAM thickness 5 MIN 2 MAX 12 SEM thickness",
                          "PARAM width 60 MIN 30 MAX 120 SEM overall_width"]
    assert lines[-1] == "END" and part.to_ir().endswith("END\n")


def test_ids_count_per_base_and_roles_follow_the_first_solid_rule():
    part, params = _plate()
    a = part.box(name="a", length=params["width"], width=params["height"], height=params["thickness"])
    b = part.box(name="b", length=params["height"], width=params["height"], height=params["thickness"])
    part.boolean_join(name="j", target=a, tool=b)
    f = [ln.split(" ") for ln in _lines(part) if ln.startswith("F ")]
    assert [x[1] for x in f] == ["box_001", "box_002", "join_001"]
    assert [x[6] for x in f] == ["primary_body", "secondary_feature", "secondary_feature"]
    assert f[2][7:11] == ["DEP", "box_001,box_002", "TARGET", "box_001,box_002"]


def test_params_sorted_numbers_shortest_refs_lists_through_and_count():
    part, params = _plate()
    plate = part.plate(name="base", width=params["width"], height=params["height"], thickness=params["thickness"])
    part.hole_pattern(name="holes", target=plate.top_face(), radius=2.5, depth="through",
                      positions=[[params["inset"], 0.0], [-params["inset"], 3.0]], semantic_type="mounting_hole")
    line = _lines(part)[-2]
    assert line == ("F hole_001 OP_HOLE_PATTERN SEM mounting_hole ROLE functional_feature DEP plate_001 "
                    "TARGET plate_001.top_face PARAMS count=2 depth=THROUGH positions=[[@inset,0],[-@inset,3]] radius=2.5")


def test_a_literal_equal_to_a_parameter_in_positions_is_written_symbolically():
    part, params = _plate()
    plate = part.plate(name="base", width=params["width"], height=params["height"], thickness=params["thickness"])
    part.hole_pattern(name="holes", target=plate.top_face(), radius=2.5, depth=3.0, positions=[[-9.0, 0.0], [9.0, 0.0]])
    assert "positions=[[-@inset,0],[@inset,0]]" in _lines(part)[-2]
    assert "depth=3 " in _lines(part)[-2]


def test_strings_bare_booleans_as_digits_none_and_dicts():
    part, params = _plate()
    plate = part.plate(name="base", width=params["width"], height=params["height"], thickness=params["thickness"])
    part.mirror(name="m", target=plate, axis="X", plane=None)
    sketch = part.sketch_polygon(name="s", points=[[0.0, 0.0], [params["width"], 0.0], [0.0, params["height"]]], closed=True)
    face = part.sketch_on_face(name="fs", target=plate.top_face(), profile="rectangle", width=params["inset"], height=params["inset"])
    lines = _lines(part)
    assert lines[-4].endswith("DEP plate_001 PARAMS axis=X plane=None")
    assert lines[-3].endswith("PARAMS closed=1 points=[[0,0],[@width,0],[0,@height]] profile_type=polygon")
    assert "workplane={feature:plate_001,selector:top_face,source:plate_001.top_face}" in lines[-2]
    assert sketch.id == "sketch_001" and face.id == "face_sketch_001"


def test_arithmetic_in_a_call_is_hoisted_into_a_derived_parameter():
    part, params = _plate()
    plate = part.plate(name="base", width=params["width"], height=params["height"] / 2, thickness=params["thickness"])
    assert plate.id == "plate_001"
    derived = [p for p in part.params if p.expression == "height / 2"]
    assert len(derived) == 1 and (derived[0].min, derived[0].max) == (10.0, 40.0)
    assert f"height=@{derived[0].name}" in _lines(part)[-2]
    assert "/" not in part.to_program().split("part = Part")[1]


def test_a_real_ir_may_name_a_later_parameter_and_unknown_tokens_are_refused():
    ir = ("PART s_1 CAT c UNITS mm SEED 1\nPARAM a 10 MIN 5 MAX 20 EXPR b*2 SEM x\nPARAM b 5 MIN 2 MAX 10 SEM y\n"
          "F box_001 OP_BOX SEM block ROLE primary_body PARAMS height=@a length=@b width=@b\nEND\n")
    tree = ir_to_tree(ir)
    assert [p["name"] for p in tree["parameters"]] == ["a", "b"]
    with pytest.raises(FormatError, match="OP_NOPE"):
        ir_to_tree(ir.replace("OP_BOX", "OP_NOPE"))
