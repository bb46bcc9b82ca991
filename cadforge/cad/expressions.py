"""Symbolic parameter expressions.

``params['width'] / 2 - params['wall']`` evaluates to an :class:`Expr` tree rather than a float,
so the feature tree records *how* a dimension depends on the declared parameters. Expressions
have one canonical text form (``width/2-wall``, used in the feature tree and the training IR)
and one canonical Python form (``params['width'] / 2 - params['wall']``, used in programs).
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Union

from cadforge.errors import FormatError

Number = Union[int, float]

_PRECEDENCE = {"+": 1, "-": 1, "*": 2, "/": 2}
_AST_OPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}


def format_number(value: Number) -> str:
    """Canonical text of a number literal: ints as ints, floats by shortest round-trip repr."""
    if isinstance(value, bool):
        raise TypeError("booleans are not numbers here")
    if isinstance(value, int):
        return str(value)
    if not math.isfinite(value):
        raise ValueError(f"non-finite number {value!r}")
    text = repr(float(value))
    return "0.0" if text == "-0.0" else text


class Expr:
    """Base class of expression nodes; supports + - * / and unary minus with numbers."""

    precedence = 4

    def evaluate(self, lookup: Callable[[str], float]) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def names(self) -> list[str]:  # pragma: no cover - abstract
        raise NotImplementedError

    def render(self, name_format: Callable[[str], str], spaced: bool) -> str:  # pragma: no cover
        raise NotImplementedError

    def to_text(self) -> str:
        """Canonical compact form, e.g. ``width/2-wall``."""
        return self.render(lambda n: n, spaced=False)

    def to_source(self) -> str:
        """The form a real program's ``expression=`` string takes, e.g. ``width / 2 - wall``."""
        return self.render(lambda n: n, spaced=True)

    def to_python(self) -> str:
        """Canonical program form, e.g. ``params['width'] / 2 - params['wall']``."""
        return self.render(lambda n: f"params[{n!r}]", spaced=True)

    # arithmetic -----------------------------------------------------------------------------
    def _bin(self, op: str, other: object, reflected: bool = False) -> Expr:
        other_expr = as_expr(other)
        if other_expr is None:
            return NotImplemented  # type: ignore[no-any-return]  # Python then tries the other operand
        return BinOp(op, other_expr, self) if reflected else BinOp(op, self, other_expr)

    def __add__(self, other: Expr | Number) -> Expr:
        return self._bin("+", other)

    def __radd__(self, other: Expr | Number) -> Expr:
        return self._bin("+", other, True)

    def __sub__(self, other: Expr | Number) -> Expr:
        return self._bin("-", other)

    def __rsub__(self, other: Expr | Number) -> Expr:
        return self._bin("-", other, True)

    def __mul__(self, other: Expr | Number) -> Expr:
        return self._bin("*", other)

    def __rmul__(self, other: Expr | Number) -> Expr:
        return self._bin("*", other, True)

    def __truediv__(self, other: Expr | Number) -> Expr:
        return self._bin("/", other)

    def __rtruediv__(self, other: Expr | Number) -> Expr:
        return self._bin("/", other, True)

    def __neg__(self) -> Expr:
        return Neg(self)

    def __repr__(self) -> str:
        return f"Expr({self.to_text()})"


@dataclass(frozen=True, eq=True, repr=False)
class Const(Expr):
    """A numeric constant inside an expression (``2`` in ``width/2``)."""

    value: Number

    def evaluate(self, lookup: Callable[[str], float]) -> float:
        return float(self.value)

    def names(self) -> list[str]:
        return []

    def render(self, name_format: Callable[[str], str], spaced: bool) -> str:
        return format_number(self.value)

    @property
    def precedence(self) -> int:  # type: ignore[override]
        return 3 if self.value < 0 else 4


@dataclass(frozen=True, eq=True, repr=False)
class Name(Expr):
    """A reference to a declared parameter."""

    name: str

    def evaluate(self, lookup: Callable[[str], float]) -> float:
        return float(lookup(self.name))

    def names(self) -> list[str]:
        return [self.name]

    def render(self, name_format: Callable[[str], str], spaced: bool) -> str:
        return name_format(self.name)


@dataclass(frozen=True, eq=True, repr=False)
class Neg(Expr):
    """Unary minus."""

    operand: Expr
    precedence = 3

    def evaluate(self, lookup: Callable[[str], float]) -> float:
        return -self.operand.evaluate(lookup)

    def names(self) -> list[str]:
        return self.operand.names()

    def render(self, name_format: Callable[[str], str], spaced: bool) -> str:
        inner = self.operand.render(name_format, spaced)
        if self.operand.precedence < 4:
            inner = f"({inner})"
        return f"-{inner}"


@dataclass(frozen=True, eq=True, repr=False)
class BinOp(Expr):
    """A binary arithmetic operation."""

    op: str
    left: Expr
    right: Expr

    @property
    def precedence(self) -> int:  # type: ignore[override]
        return _PRECEDENCE[self.op]

    def evaluate(self, lookup: Callable[[str], float]) -> float:
        a, b = self.left.evaluate(lookup), self.right.evaluate(lookup)
        if self.op == "+":
            return a + b
        if self.op == "-":
            return a - b
        if self.op == "*":
            return a * b
        if b == 0:
            raise ZeroDivisionError(f"division by zero in {self.to_text()}")
        return a / b

    def names(self) -> list[str]:
        out = self.left.names()
        out += [n for n in self.right.names() if n not in out]
        return out

    def render(self, name_format: Callable[[str], str], spaced: bool) -> str:
        left = self.left.render(name_format, spaced)
        right = self.right.render(name_format, spaced)
        if self.left.precedence < self.precedence:
            left = f"({left})"
        if self.right.precedence <= self.precedence:
            right = f"({right})"
        sep = " " if spaced else ""
        return f"{left}{sep}{self.op}{sep}{right}"


@dataclass(frozen=True, eq=True, repr=False)
class Call(Expr):
    """``min(a, b, ...)`` or ``max(a, b, ...)`` (the functions real derived parameters use)."""

    fn: str
    args: tuple[Expr, ...]
    precedence = 4

    def evaluate(self, lookup: Callable[[str], float]) -> float:
        values = [a.evaluate(lookup) for a in self.args]
        return min(values) if self.fn == "min" else max(values)

    def names(self) -> list[str]:
        out: list[str] = []
        for a in self.args:
            out += [n for n in a.names() if n not in out]
        return out

    def render(self, name_format: Callable[[str], str], spaced: bool) -> str:
        sep = ", " if spaced else ","
        return f"{self.fn}({sep.join(a.render(name_format, spaced) for a in self.args)})"


def expr_min(*args: Expr | Number) -> Expr:
    """``min(...)`` of expressions and numbers, as an expression."""
    return Call("min", tuple(_lift(a) for a in args))


def expr_max(*args: Expr | Number) -> Expr:
    """``max(...)`` of expressions and numbers, as an expression."""
    return Call("max", tuple(_lift(a) for a in args))


def _lift(value: Expr | Number) -> Expr:
    lifted = as_expr(value)
    if lifted is None:
        raise TypeError(f"not an expression or number: {value!r}")
    return lifted


def interval(expr: Expr, bounds: Callable[[str], tuple[float, float]]) -> tuple[float, float]:
    """The range of ``expr`` when every name ranges over ``bounds(name)`` (interval arithmetic).

    Conservative (names are treated as independent). A division whose divisor range holds 0
    raises ZeroDivisionError.
    """
    if isinstance(expr, Const):
        return float(expr.value), float(expr.value)
    if isinstance(expr, Name):
        lo, hi = bounds(expr.name)
        return float(lo), float(hi)
    if isinstance(expr, Neg):
        lo, hi = interval(expr.operand, bounds)
        return -hi, -lo
    if isinstance(expr, Call):
        ranges = [interval(a, bounds) for a in expr.args]
        pick = min if expr.fn == "min" else max
        return pick(r[0] for r in ranges), pick(r[1] for r in ranges)
    assert isinstance(expr, BinOp)
    (a, b), (c, d) = interval(expr.left, bounds), interval(expr.right, bounds)
    if expr.op == "+":
        return a + c, b + d
    if expr.op == "-":
        return a - d, b - c
    if expr.op == "/":
        if c <= 0 <= d:
            raise ZeroDivisionError(f"the divisor of {expr.to_text()} may be 0")
        c, d = 1 / d, 1 / c
    products = (a * c, a * d, b * c, b * d)
    return min(products), max(products)


def as_expr(value: object) -> Expr | None:
    """Wrap a number as :class:`Const`; return an Expr unchanged; None for anything else."""
    if isinstance(value, Expr):
        return value
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return Const(value)
    return None


def parse_expression(text: str, known: Mapping[str, object] | None = None) -> Expr:
    """Parse the canonical compact form (``width/2-wall``) back into an :class:`Expr`.

    Args:
        text: the expression text.
        known: when given, every name must be a key of it.

    Raises:
        FormatError: the text is not an arithmetic expression of names and numbers, or names an
            unknown parameter.
    """
    try:
        tree = ast.parse(text, mode="eval").body
    except SyntaxError as exc:
        raise FormatError(f"malformed expression {text!r}: {exc.msg}") from None

    def convert(node: ast.AST) -> Expr:
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
            return Const(node.value)
        if isinstance(node, ast.Name):
            if known is not None and node.id not in known:
                raise FormatError(f"expression {text!r} names unknown parameter {node.id!r}")
            return Name(node.id)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            if isinstance(node.operand, ast.Constant) and isinstance(node.operand.value, (int, float)):
                return Const(-node.operand.value)
            return Neg(convert(node.operand))
        if isinstance(node, ast.BinOp) and type(node.op) in _AST_OPS:
            return BinOp(_AST_OPS[type(node.op)], convert(node.left), convert(node.right))
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("min", "max")
                and len(node.args) >= 2 and not node.keywords):
            return Call(node.func.id, tuple(convert(a) for a in node.args))
        raise FormatError(f"expression {text!r}: unsupported element {ast.dump(node)[:40]}")

    return convert(tree)
