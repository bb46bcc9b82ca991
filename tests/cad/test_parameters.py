"""Declared parameters: independent and derived ones, bounds, edits, and the errors that name the problem."""

from __future__ import annotations

import pytest

from cadforge.cad.expressions import Name
from cadforge.cad.parameters import Parameters
from cadforge.errors import ParameterError


def _params() -> Parameters:
    params = Parameters()
    params.add("width", 40.0, min=20.0, max=80.0, semantic_type="overall_width")
    params.add("wall", 2.0, min=1.0, max=5.0, semantic_type="wall_thickness")
    params.add("inner", params["width"] - 2 * params["wall"], min=12.0, semantic_type="inner_width")
    return params


def test_add_and_read() -> None:
    params = _params()
    assert [p.name for p in params] == ["width", "wall", "inner"] and len(params) == 3
    assert params["width"] == Name("width") and "wall" in params and "depth" not in params
    assert params.value("inner") == 36.0 and params.get("inner").value == 36.0
    assert params.get("inner").is_derived and not params.get("width").is_derived
    assert params.get("inner").expression == "width - 2 * wall" and params.get("inner").max == 78.0  # 80 - 2 * 1
    assert [p.name for p in params.independent()] == ["width", "wall"]
    assert params.values() == {"width": 40.0, "wall": 2.0, "inner": 36.0}
    assert params.evaluate(params["width"] / 4) == 10.0 and params.evaluate(3) == 3


def test_set_moves_derived_values_and_checks_ranges() -> None:
    params = _params()
    params.set("width", 60)
    assert params.value("inner") == 56.0
    with pytest.raises(ParameterError, match=r"parameter 'width' = 90 is above its max 80.0"):
        params.set("width", 90)
    with pytest.raises(ParameterError, match=r"parameter 'wall' = 0.5 is below its min 1.0"):
        params.set("wall", 0.5)
    with pytest.raises(ParameterError, match=r"parameter 'inner' is derived \(width - 2 \* wall\); edit its inputs"):
        params.set("inner", 30)
    with pytest.raises(ParameterError, match=r"value must be a finite number, got True"):
        params.set("wall", True)


def test_a_set_that_breaks_a_derived_bound_is_undone() -> None:
    params = _params()
    params.set("width", 20)
    with pytest.raises(ParameterError, match=r"parameter 'inner' = 10.0 is below its min 12.0"):
        params.set("wall", 5)
    assert params.value("wall") == 2.0 and params.value("inner") == 16.0


def test_copy_is_independent() -> None:
    params = _params()
    other = params.copy()
    other.set("width", 50)
    assert params.value("width") == 40.0 and other.value("inner") == 46.0


@pytest.mark.parametrize(("name", "value", "kwargs", "message"), [
    ("2wide", 1.0, {"min": 0, "max": 2}, r"parameter name '2wide' is not a valid identifier"),
    ("class", 1.0, {"min": 0, "max": 2}, r"parameter name 'class' is not a valid identifier"),
    ("part", 1.0, {"min": 0, "max": 2}, r"parameter name 'part' is not a valid identifier"),
    ("width", 50.0, {"min": 0, "max": 90}, r"parameter 'width' is declared twice"),
    ("depth", 1.0, {"min": 0, "max": 2, "semantic_type": "Colour"}, r"semantic_type 'Colour' must be a lowercase snake word"),
    ("depth", 1.0, {"min": 0, "max": 2, "expression": "width *"}, r"parameter 'depth': malformed expression"),
    ("depth", 1.0, {"min": 3, "max": 2}, r"parameter 'depth': min 3 is greater than max 2"),
    ("depth", 1.0, {"min": 0, "max": float("nan")}, r"parameter 'depth': max must be a finite number"),
    ("depth", 1.0, {"min": 0}, r"an independent parameter needs both min and max"),
    ("depth", "3", {"min": 0, "max": 5}, r"value must be a finite number, got '3'"),
    ("depth", Name("height") * 2, {}, r"parameter 'depth': expression refers to undeclared parameter 'height'"),
    ("depth", Name("width") / (Name("wall") - Name("wall")), {}, r"parameter 'depth': division by zero in"),
    ("depth", Name("width") / (Name("wall") - 1), {}, r"parameter 'depth': the divisor of width/\(wall-1\) may be 0"),
    ("depth", Name("width") * 2, {"max": 50}, r"parameter 'depth' = 80.0 is above its max 50"),
])
def test_add_errors_name_the_problem(name: str, value: object, kwargs: dict[str, object], message: str) -> None:
    params = _params()
    with pytest.raises(ParameterError, match=message):
        params.add(name, value, **kwargs)  # type: ignore[arg-type]
    assert name not in params or name == "width"


def test_unknown_names() -> None:
    params = _params()
    with pytest.raises(ParameterError, match=r"unknown parameter 'depth'"):
        params["depth"]
    with pytest.raises(ParameterError, match=r"unknown parameter 'depth'"):
        params.value("depth")


def test_the_real_form_free_semantic_types_and_a_later_name() -> None:
    params = Parameters()
    params.add("flange_radius", 18.62, min=12.0, max=44.0, expression="outer_radius * 2.15", semantic_type="primitive_radius")
    params.add("outer_radius", 8.66, min=5.0, max=18.0, semantic_type="outer_radius")
    params.add("boss_height", 11.1, min=1.0, max=10.0, semantic_type="boss_height")  # as written, though above its max
    assert params.value("flange_radius") == 18.62  # the value as written, not 18.619
    assert params.evaluated("flange_radius") == pytest.approx(18.619)
    params.set("outer_radius", 10.0)
    assert params.value("flange_radius") == 21.5
    with pytest.raises(ParameterError, match=r"'boss_height' = 12 is above its max 10.0"):
        params.set("boss_height", 12)


def test_snapshot_restores_written_values() -> None:
    params = Parameters()
    params.add("a", 18.62, min=12.0, max=44.0, expression="b * 2.15", semantic_type="x")
    params.add("b", 8.66, min=5.0, max=18.0, semantic_type="y")
    saved = params.snapshot()
    params.set("b", 9.0)
    params.restore(saved)
    assert params.value("a") == 18.62 and params.value("b") == 8.66


def test_cycles_and_unknown_names_are_found_by_check() -> None:
    params = Parameters()
    params.add("a", 1.0, min=0, max=5, expression="b + 1", semantic_type="x")
    params.add("b", 1.0, min=0, max=5, expression="a + 1", semantic_type="x")
    with pytest.raises(ParameterError, match=r"depends on itself"):
        params.check()
    other = Parameters()
    other.add("a", 1.0, min=0, max=5, expression="nope * 2", semantic_type="x")
    with pytest.raises(ParameterError, match=r"undeclared parameter 'nope'"):
        other.check()
