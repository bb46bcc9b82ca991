"""Parameter expressions: building with operators, canonical text and Python forms, parsing, evaluating."""

from __future__ import annotations

import pytest

from cadforge.cad.expressions import BinOp, Const, Name, Neg, as_expr, format_number, parse_expression
from cadforge.errors import FormatError

WIDTH, WALL, HEIGHT = Name("width"), Name("wall"), Name("height")
VALUES = {"width": 40.0, "wall": 2.5, "height": 12.0}


def test_operators_build_a_tree_with_numbers_on_either_side() -> None:
    assert WIDTH / 2 - WALL == BinOp("-", BinOp("/", WIDTH, Const(2)), WALL)
    assert 2 * WIDTH == BinOp("*", Const(2), WIDTH)
    assert 10 - WALL == BinOp("-", Const(10), WALL)
    assert -WIDTH == Neg(WIDTH)
    assert as_expr(3) == Const(3) and as_expr(WIDTH) is WIDTH and as_expr("3") is None and as_expr(True) is None
    with pytest.raises(TypeError):
        WIDTH + "3"  # type: ignore[operator]


@pytest.mark.parametrize(("expr", "text", "python"), [
    (WIDTH / 2 - WALL, "width/2-wall", "params['width'] / 2 - params['wall']"),
    ((WIDTH - WALL) * 2, "(width-wall)*2", "(params['width'] - params['wall']) * 2"),
    (WIDTH - (WALL - HEIGHT), "width-(wall-height)", "params['width'] - (params['wall'] - params['height'])"),
    (WIDTH / (WALL * 2), "width/(wall*2)", "params['width'] / (params['wall'] * 2)"),
    (-(WIDTH + WALL), "-(width+wall)", "-(params['width'] + params['wall'])"),
    (WIDTH * 0.25, "width*0.25", "params['width'] * 0.25"),
])
def test_canonical_forms_and_parse_round_trip(expr: object, text: str, python: str) -> None:
    assert isinstance(expr, BinOp | Neg)
    assert expr.to_text() == text
    assert expr.to_python() == python
    parsed = parse_expression(text)
    assert parsed == expr and parsed.to_text() == text


def test_evaluate_and_names() -> None:
    expr = (WIDTH - 2 * WALL) / HEIGHT + WIDTH
    assert expr.evaluate(VALUES.__getitem__) == pytest.approx((40 - 5) / 12 + 40)
    assert expr.names() == ["width", "wall", "height"]
    assert parse_expression("-3").evaluate(VALUES.__getitem__) == -3.0


def test_division_by_zero_names_the_expression() -> None:
    with pytest.raises(ZeroDivisionError, match=r"division by zero in width/\(wall-wall\)"):
        (WIDTH / (WALL - WALL)).evaluate(VALUES.__getitem__)


def test_format_number() -> None:
    assert [format_number(v) for v in (3, 2.5, -0.0, 1e-7, 0.1 + 0.2)] == ["3", "2.5", "0.0", "1e-07", "0.30000000000000004"]
    with pytest.raises(TypeError, match="booleans"):
        format_number(True)
    with pytest.raises(ValueError, match="non-finite"):
        format_number(float("inf"))


@pytest.mark.parametrize(("text", "message"), [
    ("width/", r"malformed expression 'width/'"),
    ("width**2", r"expression 'width\*\*2': unsupported element"),
    ("f(width)", r"expression 'f\(width\)': unsupported element"),
    ("'a'", r"unsupported element"),
    ("True", r"unsupported element"),
])
def test_parse_errors_name_the_problem(text: str, message: str) -> None:
    with pytest.raises(FormatError, match=message):
        parse_expression(text)


def test_parse_checks_names_against_the_known_ones() -> None:
    assert parse_expression("width/2", known={"width": None}) == WIDTH / 2
    with pytest.raises(FormatError, match=r"expression 'width-depth' names unknown parameter 'depth'"):
        parse_expression("width-depth", known={"width": None})
