"""Declared design parameters of a part.

Every dimension a program passes to the kernel comes from here: either an independent
parameter with a value and a [min, max] range, or a derived one defined by an expression of
earlier parameters (recorded as ``EXPR`` in the training IR).
"""

from __future__ import annotations

import keyword
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass, replace

from cadforge.cad.expressions import Expr, Name, Number, format_number, interval, parse_expression
from cadforge.errors import FormatError, ParameterError

SEMANTIC_RE = re.compile(r"^[a-z][a-z0-9_]*$")
"""A semantic type is a free lowercase snake word of the family (``overall_height``, ``hole_radius``...)."""

RESERVED_NAMES = frozenset({"part", "params", "Part", "Parameters"})
_DECIMALS = 6
"""Derived values and computed bounds of the generator are rounded to this many decimals."""


@dataclass(frozen=True)
class Parameter:
    """One declared parameter.

    Attributes:
        name: identifier used as ``params['name']``.
        value: the current value as written (for a derived parameter: its declared value, then the
            value of its expression after an edit of its inputs).
        min: lower bound (inclusive).
        max: upper bound (inclusive).
        semantic_type: what the number means (a free snake word).
        expression: the defining expression's source text (``'plate_length * 0.15'``) or None.
        expr: that expression parsed, or None.
    """

    name: str
    value: Number
    min: Number | None
    max: Number | None
    semantic_type: str
    expression: str | None = None
    expr: Expr | None = None

    @property
    def is_derived(self) -> bool:
        return self.expr is not None


def _check_range(name: str, value: float, lo: Number | None, hi: Number | None) -> None:
    if lo is not None and value < lo - 1e-9 * max(1.0, abs(lo)):
        raise ParameterError(f"parameter {name!r} = {format_number(value)} is below its min {format_number(lo)}")
    if hi is not None and value > hi + 1e-9 * max(1.0, abs(hi)):
        raise ParameterError(f"parameter {name!r} = {format_number(value)} is above its max {format_number(hi)}")


def _number(name: str, what: str, value: object) -> Number:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(f"parameter {name!r}: {what} must be a finite number, got {value!r}")
    return value


class Parameters:
    """An ordered set of declared parameters (the real dialect's ``Parameters``).

    Example (a real program's lines):
        >>> params = Parameters()
        >>> params.add('outer_radius', 8.66, min=5.0, max=18.0, expression='inner_radius + 4.78', semantic_type='outer_radius')
        >>> params.add('inner_radius', 3.88, min=2.0, max=12.0, semantic_type='inner_radius')
        >>> params.value('outer_radius')
        8.66

    A derived parameter may name parameters declared after it (real programs declare
    alphabetically); names and cycles are checked when it is evaluated and by :meth:`check`.
    """

    def __init__(self) -> None:
        self._params: dict[str, Parameter] = {}

    # declaration ------------------------------------------------------------------------------
    def add(self, name: str, value: Expr | Number, min: Number | None = None, max: Number | None = None,
            expression: str | None = None, semantic_type: str = "generic") -> None:
        """Declare a parameter: ``params.add(name, value, min=, max=, [expression=,] semantic_type=)``.

        Args:
            name: a Python identifier, unique in this part.
            value: the current value; or (generator form) an :class:`Expr` of declared parameters,
                which makes a derived parameter whose expression, value and (when not given) bounds
                are computed.
            min: inclusive lower bound (required for an independent parameter).
            max: inclusive upper bound (required for an independent parameter).
            expression: the source text of a derived parameter's expression (names, numbers,
                ``+ - * /``, ``min()``/``max()``); ``value`` is then its current value.
            semantic_type: what the number means: a free snake word such as ``'hole_radius'``.

        Raises:
            ParameterError: bad name, duplicate, missing or inverted bounds, value out of range,
                a malformed semantic type or expression.
        """
        if not isinstance(name, str) or not name.isidentifier() or keyword.iskeyword(name) or name in RESERVED_NAMES:
            raise ParameterError(f"parameter name {name!r} is not a valid identifier")
        if name in self._params:
            raise ParameterError(f"parameter {name!r} is declared twice")
        if not isinstance(semantic_type, str) or not SEMANTIC_RE.match(semantic_type):
            raise ParameterError(f"parameter {name!r}: semantic_type {semantic_type!r} must be a lowercase snake word "
                                 "such as 'hole_radius'")
        lo = None if min is None else _number(name, "min", min)
        hi = None if max is None else _number(name, "max", max)
        if lo is not None and hi is not None and lo > hi:
            raise ParameterError(f"parameter {name!r}: min {lo} is greater than max {hi}")
        if isinstance(value, Expr):
            if expression is not None:
                raise ParameterError(f"parameter {name!r}: give the expression either as the value or as expression=")
            self._add_generated(name, value, lo, hi, semantic_type)
            return
        number = _number(name, "value", value)
        if expression is not None:
            if not isinstance(expression, str):
                raise ParameterError(f"parameter {name!r}: expression must be a string, got {expression!r}")
            try:
                parsed = parse_expression(expression)
            except FormatError as exc:
                raise ParameterError(f"parameter {name!r}: {exc}") from None
            self._params[name] = Parameter(name, number, lo, hi, semantic_type, expression, parsed)
            return
        if lo is None or hi is None:
            raise ParameterError(f"parameter {name!r}: an independent parameter needs both min and max")
        # a declared value outside its range is recorded as written (real programs have a few); edits are checked
        self._params[name] = Parameter(name, number, lo, hi, semantic_type)

    def _add_generated(self, name: str, expr: Expr, lo: Number | None, hi: Number | None, semantic_type: str) -> None:
        for ref in expr.names():
            if ref not in self._params:
                raise ParameterError(f"parameter {name!r}: expression refers to undeclared parameter {ref!r}")
        try:
            value = expr.evaluate(self.value)
            if lo is None or hi is None:
                low, high = interval(expr, self.bounds)
                lo = math.floor(low * 10**_DECIMALS) / 10**_DECIMALS if lo is None else lo
                hi = math.ceil(high * 10**_DECIMALS) / 10**_DECIMALS if hi is None else hi
        except ZeroDivisionError as exc:
            raise ParameterError(f"parameter {name!r}: {exc}") from None
        rounded = round(value, _DECIMALS)
        _check_range(name, rounded, lo, hi)
        self._params[name] = Parameter(name, rounded, lo, hi, semantic_type, expr.to_source(), expr)

    def bounds(self, name: str) -> tuple[float, float]:
        """``(min, max)`` of a parameter (a derived one without bounds: computed from its inputs')."""
        param = self.get(name)
        if param.min is not None and param.max is not None:
            return float(param.min), float(param.max)
        assert param.expr is not None
        low, high = interval(param.expr, self.bounds)
        return (float(param.min) if param.min is not None else low), (float(param.max) if param.max is not None else high)

    # access -----------------------------------------------------------------------------------
    def __getitem__(self, name: str) -> Name:
        """A symbolic reference to a declared parameter, for use in operation arguments."""
        if name not in self._params:
            raise ParameterError(f"unknown parameter {name!r}")
        return Name(name)

    def __contains__(self, name: object) -> bool:
        return name in self._params

    def __iter__(self) -> Iterator[Parameter]:
        return iter(self._params.values())

    def __len__(self) -> int:
        return len(self._params)

    def get(self, name: str) -> Parameter:
        """The :class:`Parameter` record of ``name``."""
        if name not in self._params:
            raise ParameterError(f"unknown parameter {name!r}")
        return self._params[name]

    def value(self, name: str) -> float:
        """Current numeric value of a parameter (the value as written; see :meth:`evaluated`)."""
        return float(self.get(name).value)

    def evaluated(self, name: str, _stack: tuple[str, ...] = ()) -> float:
        """A derived parameter's expression evaluated on the current values (an independent one: its value).

        Raises:
            ParameterError: an expression names an undeclared parameter, depends on itself or divides by 0.
        """
        param = self.get(name)
        if param.expr is None:
            return float(param.value)
        if name in _stack:
            raise ParameterError(f"parameter {name!r}: its expression depends on itself ({' -> '.join(_stack + (name,))})")
        for ref in param.expr.names():
            if ref not in self._params:
                raise ParameterError(f"parameter {name!r}: expression refers to undeclared parameter {ref!r}")
        try:
            return param.expr.evaluate(lambda n: self.evaluated(n, _stack + (name,)))
        except ZeroDivisionError as exc:
            raise ParameterError(f"parameter {name!r}: {exc}") from None

    def check(self) -> None:
        """Check every expression: declared names, no cycle, no division by zero (ParameterError)."""
        for param in self:
            self.evaluated(param.name)

    def evaluate(self, expr: Expr | Number) -> float:
        """Numeric value of an expression (or number) under the current values."""
        if isinstance(expr, Expr):
            return expr.evaluate(self.value)
        return expr

    def values(self) -> dict[str, float]:
        """All current values by name, derived ones included."""
        return {p.name: self.value(p.name) for p in self}

    def independent(self) -> list[Parameter]:
        """Parameters that are not derived (the ones a user or an edit probe moves)."""
        return [p for p in self if not p.is_derived]

    # editing ----------------------------------------------------------------------------------
    def set(self, name: str, value: Number) -> None:
        """Change an independent parameter's value, checking its range."""
        param = self.get(name)
        if param.expr is not None:
            raise ParameterError(f"parameter {name!r} is derived ({param.expression}); edit its inputs instead")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ParameterError(f"parameter {name!r}: value must be a finite number, got {value!r}")
        _check_range(name, value, param.min, param.max)
        before = self.snapshot()
        self._params[name] = replace(param, value=value)
        try:
            self._refresh_derived()
        except ParameterError:
            self.restore(before)  # leave the set unchanged when a derived bound is violated
            raise

    def _refresh_derived(self) -> None:
        for param in list(self._params.values()):
            if param.is_derived:
                assert param.expr is not None
                if any(n not in self._params for n in param.expr.names()):
                    continue  # a real program's expression may name an undeclared parameter: its value stays as written
                value = round(self.evaluated(param.name), _DECIMALS)
                _check_range(param.name, value, param.min, param.max)
                self._params[param.name] = replace(param, value=value)

    def snapshot(self) -> dict[str, Parameter]:
        """Every parameter record as it is now (:meth:`restore` puts them back exactly, written values included)."""
        return dict(self._params)

    def restore(self, snapshot: dict[str, Parameter]) -> None:
        """Put back the records of a :meth:`snapshot`."""
        self._params = dict(snapshot)

    def copy(self) -> Parameters:
        """An independent copy (edits to it do not touch this one)."""
        other = Parameters()
        other._params = dict(self._params)
        return other
