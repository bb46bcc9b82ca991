"""Declared design parameters of a part.

Every dimension a program passes to the kernel comes from here: either an independent
parameter with a value and a [min, max] range, or a derived one defined by an expression of
earlier parameters (recorded as ``EXPR`` in the training IR).
"""

from __future__ import annotations

import keyword
import math
from collections.abc import Iterator
from dataclasses import dataclass, replace

from cadforge.cad.expressions import Expr, Name, Number, format_number
from cadforge.errors import ParameterError

SEMANTIC_TYPES = (
    "length", "width", "height", "thickness", "depth", "diameter", "radius", "offset",
    "spacing", "angle", "clearance", "wall", "position", "ratio", "count", "generic",
)
"""Semantic types a parameter may declare (what the number means to a designer)."""

RESERVED_NAMES = frozenset({"part", "params", "Part", "Parameters"})


@dataclass(frozen=True)
class Parameter:
    """One declared parameter.

    Attributes:
        name: identifier used as ``params['name']``.
        value: the current value (for a derived parameter, the value of ``expr``).
        min: lower bound (inclusive) or None.
        max: upper bound (inclusive) or None.
        semantic_type: one of :data:`SEMANTIC_TYPES`.
        expr: the defining expression of a derived parameter, else None.
    """

    name: str
    value: Number
    min: Number | None
    max: Number | None
    semantic_type: str
    expr: Expr | None = None

    @property
    def is_derived(self) -> bool:
        return self.expr is not None


def _check_range(name: str, value: float, lo: Number | None, hi: Number | None) -> None:
    if lo is not None and value < lo - 1e-12 * max(1.0, abs(lo)):
        raise ParameterError(f"parameter {name!r} = {format_number(value)} is below its min {format_number(lo)}")
    if hi is not None and value > hi + 1e-12 * max(1.0, abs(hi)):
        raise ParameterError(f"parameter {name!r} = {format_number(value)} is above its max {format_number(hi)}")


class Parameters:
    """An ordered set of declared parameters.

    Example:
        >>> params = Parameters()
        >>> params.add('width', 40.0, min=20.0, max=80.0, semantic_type='width')
        >>> params.add('half_width', params['width'] / 2, semantic_type='offset')
        >>> params.value('half_width')
        20.0
    """

    def __init__(self) -> None:
        self._params: dict[str, Parameter] = {}

    # declaration ------------------------------------------------------------------------------
    def add(self, name: str, value: Expr | Number, min: Number | None = None, max: Number | None = None,
            semantic_type: str = "generic") -> None:
        """Declare a parameter.

        Args:
            name: a Python identifier, unique in this part.
            value: a number (independent parameter; ``min`` and ``max`` required) or an expression
                of earlier parameters (derived parameter; bounds optional, checked when given).
            min: inclusive lower bound.
            max: inclusive upper bound.
            semantic_type: what the number means, one of :data:`SEMANTIC_TYPES`.

        Raises:
            ParameterError: bad name, duplicate, missing or inverted bounds, value out of range,
                unknown semantic type, or an expression naming an undeclared parameter.
        """
        if not isinstance(name, str) or not name.isidentifier() or keyword.iskeyword(name) or name in RESERVED_NAMES:
            raise ParameterError(f"parameter name {name!r} is not a valid identifier")
        if name in self._params:
            raise ParameterError(f"parameter {name!r} is declared twice")
        if semantic_type not in SEMANTIC_TYPES:
            raise ParameterError(f"parameter {name!r}: unknown semantic_type {semantic_type!r}; "
                                 f"expected one of {', '.join(SEMANTIC_TYPES)}")
        for bound_name, bound in (("min", min), ("max", max)):
            if bound is not None and (isinstance(bound, bool) or not isinstance(bound, (int, float)) or not math.isfinite(bound)):
                raise ParameterError(f"parameter {name!r}: {bound_name} must be a finite number, got {bound!r}")
        if min is not None and max is not None and min > max:
            raise ParameterError(f"parameter {name!r}: min {min} is greater than max {max}")
        if isinstance(value, Expr):
            for ref in value.names():
                if ref not in self._params:
                    raise ParameterError(f"parameter {name!r}: expression refers to undeclared parameter {ref!r}")
            param = Parameter(name, 0.0, min, max, semantic_type, expr=value)
            self._params[name] = param
            try:
                evaluated = self.value(name)
            except Exception:
                del self._params[name]
                raise
            self._params[name] = replace(param, value=evaluated)
            return
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ParameterError(f"parameter {name!r}: value must be a finite number or an expression, got {value!r}")
        if min is None or max is None:
            raise ParameterError(f"parameter {name!r}: an independent parameter needs both min and max")
        _check_range(name, value, min, max)
        self._params[name] = Parameter(name, value, min, max, semantic_type)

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
        """Current numeric value of a parameter (derived ones are evaluated and range-checked)."""
        param = self.get(name)
        if param.expr is None:
            return param.value
        try:
            value = param.expr.evaluate(self.value)
        except ZeroDivisionError as exc:
            raise ParameterError(f"parameter {name!r}: {exc}") from None
        _check_range(name, value, param.min, param.max)
        return value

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
            raise ParameterError(f"parameter {name!r} is derived ({param.expr.to_text()}); edit its inputs instead")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ParameterError(f"parameter {name!r}: value must be a finite number, got {value!r}")
        _check_range(name, value, param.min, param.max)
        self._params[name] = replace(param, value=value)
        try:
            self._refresh_derived()
        except ParameterError:
            self._params[name] = param  # leave the set unchanged when a derived bound is violated
            self._refresh_derived()
            raise

    def _refresh_derived(self) -> None:
        for param in list(self._params.values()):
            if param.is_derived:
                self._params[param.name] = replace(param, value=self.value(param.name))

    def copy(self) -> Parameters:
        """An independent copy (edits to it do not touch this one)."""
        other = Parameters()
        other._params = dict(self._params)
        return other
