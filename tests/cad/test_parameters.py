"""Declared parameters: independent and derived ones, bounds, edits, and the errors that name the problem."""

from __future__ import annotations

import pytest

from cadforge.cad.expressions import Name
from cadforge.cad.parameters import Parameters
from cadforge.errors import ParameterError


def _params() -> Parameters:
    params = Parameters()
    params.add("width", 40.0, min=20.0, max=80.0, semantic_type="width")
    params.add("wall", 2.0, min=1.0, max=5.0, semantic_type="wall")
    params.add("inner", params["width"] - 2 * params["wall"], min=12.0, semantic_type="width")
    return params


def test_add_and_read() -> None:
    params = _params()
    assert [p.name for p in params] == ["width", "wall", "inner"] and len(params) == 3
    assert params["width"] == Name("width") and "wall" in params and "depth" not in params
    assert params.value("inner") == 36.0 and params.get("inner").value == 36.0
    assert params.get("inner").is_derived and not params.get("width").is_derived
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
    with pytest.raises(ParameterError, match=r"parameter 'inner' is derived \(width-2\*wall\); edit its inputs"):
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
    ("depth", 1.0, {"min": 0, "max": 2, "semantic_type": "colour"}, r"unknown semantic_type 'colour'"),
    ("depth", 1.0, {"min": 3, "max": 2}, r"parameter 'depth': min 3 is greater than max 2"),
    ("depth", 1.0, {"min": 0, "max": float("nan")}, r"parameter 'depth': max must be a finite number"),
    ("depth", 1.0, {"min": 0}, r"an independent parameter needs both min and max"),
    ("depth", 3.0, {"min": 0, "max": 2}, r"parameter 'depth' = 3.0 is above its max 2"),
    ("depth", "3", {"min": 0, "max": 5}, r"value must be a finite number or an expression, got '3'"),
    ("depth", Name("height") * 2, {}, r"parameter 'depth': expression refers to undeclared parameter 'height'"),
    ("depth", Name("width") / (Name("wall") - Name("wall")), {}, r"parameter 'depth': division by zero in"),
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
