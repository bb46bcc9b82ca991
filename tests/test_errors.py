"""Clear errors: the exception type and a message naming the feature, parameter or field."""

from __future__ import annotations

import copy

import pytest

from cadforge.cad.feature_tree import tree_to_part
from cadforge.cad.parameters import Parameters
from cadforge.cad.part import Part
from cadforge.cad.training_ir import ir_to_tree
from cadforge.errors import (
    ArgumentTypeError,
    BuildError,
    DependencyError,
    FormatError,
    OperationError,
    ParameterError,
    SelectorError,
)
from cadforge.templates import generate


def _plate():
    params = Parameters()
    params.add("size", 40.0, min=20.0, max=80.0, semantic_type="length")
    params.add("t", 5.0, min=2.0, max=10.0, semantic_type="thickness")
    params.add("d", 4.0, min=2.0, max=8.0, semantic_type="diameter")
    part = Part("err", parameters=params)
    base = part.plate(name="base", width=params["size"], height=params["size"], thickness=params["t"])
    return part, params, base


def test_parameter_out_of_range_names_it():
    params = Parameters()
    params.add("width", 50.0, min=10.0, max=100.0, semantic_type="width")
    with pytest.raises(ParameterError, match="'width' = 120.0 is above its max 100"):
        params.set("width", 120.0)
    with pytest.raises(ParameterError, match="'width' = 5.0 is below its min 10"):
        params.set("width", 5.0)
    with pytest.raises(ParameterError, match="'width' is declared twice"):
        params.add("width", 50.0, min=10.0, max=100.0, semantic_type="width")
    with pytest.raises(ParameterError, match="unknown parameter 'height'"):
        params["height"]
    with pytest.raises(ParameterError, match="needs both min and max"):
        params.add("free", 1.0, semantic_type="length")


def test_derived_parameter_range_is_checked():
    params = Parameters()
    params.add("a", 10.0, min=5.0, max=20.0, semantic_type="length")
    params.add("half", params["a"] / 2, min=3.0, semantic_type="offset")
    with pytest.raises(ParameterError, match="'half' = 2.6 is below its min 3"):
        params.set("a", 5.2)


def test_unknown_operation():
    part, _, _ = _plate()
    with pytest.raises(AttributeError, match="drill_everything"):
        part.drill_everything(diameter=3)
    tree = part.to_tree()
    tree["features"][0]["method"] = "teleport"
    with pytest.raises(OperationError, match=r"features\[0\] \(plate_001\): unknown operation method 'teleport'"):
        tree_to_part(tree)


def test_wrong_argument_type_names_feature_and_argument():
    part, params, base = _plate()
    with pytest.raises(ArgumentTypeError, match=r"part.hole\(name='h'\) argument 'target': expected a face selection"):
        part.hole(name="h", target=base, diameter=params["d"])
    with pytest.raises(ArgumentTypeError, match=r"argument 'count': expected an int count"):
        part.bolt_circle(name="b", target=base.top_face(), diameter=params["d"], count=2.5, radius=params["size"] / 4)
    with pytest.raises(OperationError, match=r"part.hole\(name='h'\): unexpected keyword argument 'radius'"):
        part.hole(name="h", target=base.top_face(), diameter=params["d"], radius=params["d"])
    with pytest.raises(OperationError, match=r"missing required argument 'diameter'"):
        part.hole(name="h", target=base.top_face())
    sketch = part.sketch_circle(name="c", radius=params["d"])
    with pytest.raises(ArgumentTypeError, match=r"expected a solid feature, sketch_001 is a sketch"):
        part.boolean_join(name="j", target=sketch, tool=base)


def test_missing_dependency_in_tree():
    part, params, base = _plate()
    part.hole(name="h", target=base.top_face(), diameter=params["d"])
    tree = part.to_tree()
    bad = copy.deepcopy(tree)
    bad["features"][1]["args"]["target"] = {"ref": "ghost", "select": "top_face"}
    with pytest.raises(DependencyError, match=r"features\[1\] \(hole_001\) argument 'target' refers to 'ghost'"):
        tree_to_part(bad)
    bad = copy.deepcopy(tree)
    bad["features"][1]["deps"] = []
    with pytest.raises(DependencyError, match=r"hole_001.*deps \[\] do not match"):
        tree_to_part(bad)


def test_unresolved_selector_names_feature_and_selector():
    part, params, base = _plate()
    part.fillet(name="f", target=base.circular_edges(), radius=params["d"] / 4)
    with pytest.raises(SelectorError, match=r"fillet_001 \(OP_FILLET, name='f'\).*circular_edges"):
        part.build()
    assert part.validate() is False
    assert part.last_validation["reason"] == "build_error"


def test_bad_selector_string():
    _, _, base = _plate()
    with pytest.raises(ArgumentTypeError, match="not a single CadQuery selector term"):
        base.faces(">Z and <X")


def test_kernel_failure_is_a_build_error_naming_the_feature():
    part, params, base = _plate()
    part.fillet(name="f", target=base.vertical_edges(), radius=params["size"])
    with pytest.raises(BuildError, match=r"fillet_001 \(OP_FILLET, name='f'\)"):
        part.build()


def test_schema_violation_names_the_field():
    tree = generate("drilled_plate", 0).to_tree()
    tree["features"][0]["extra"] = 1
    with pytest.raises(FormatError, match=r"field \$\.features\[0\]"):
        tree_to_part(tree)
    tree = generate("drilled_plate", 0).to_tree()
    tree["parameters"][0]["value"] = "wide"
    with pytest.raises(FormatError, match=r"field \$\.parameters\[0\]\.value"):
        tree_to_part(tree)


def test_malformed_ir_names_the_line():
    ir = generate("drilled_plate", 0).to_ir()
    lines = ir.splitlines()
    with pytest.raises(FormatError, match="line 1: the first line must be"):
        ir_to_tree("PART x\n" + "\n".join(lines[1:]))
    broken = list(lines)
    broken[-2] = broken[-2].replace("ROLE", "ROLEX")
    with pytest.raises(FormatError, match=f"line {len(lines) - 1}:"):
        ir_to_tree("\n".join(broken))
    with pytest.raises(FormatError, match="missing END"):
        ir_to_tree("\n".join(lines[:-1]))


def test_failed_set_leaves_parameters_unchanged():
    params = Parameters()
    params.add("a", 10.0, min=5.0, max=20.0, semantic_type="length")
    params.add("half", params["a"] / 2, min=3.0, semantic_type="offset")
    try:
        params.set("a", 5.2)
    except ParameterError:
        pass
    assert params.value("a") == 10.0 and params.value("half") == 5.0
