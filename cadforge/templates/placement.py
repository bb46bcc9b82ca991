"""Placement helpers shared by the template families: named offsets, mirrored points, polar points, rows.

In the dialect a modeling call carries no arithmetic: every derived coordinate is a declared
parameter with an expression and a readable name (``hole_offset_x = plate_length * 0.35``), and the
call references it (``[params['hole_offset_x'], -params['hole_offset_y']]``). These helpers declare
such parameters through the :class:`~cadforge.templates.Sampler` and hand back the references,
negated where a point lies on the negative side (a negated reference is allowed in a call).
A factor of 0 gives the literal 0 and a factor of +-1 the bare (possibly negated) reference, so no
parameter is declared for them.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Union

from cadforge.cad.expressions import Expr, Name

if TYPE_CHECKING:  # pragma: no cover - typing only (the Sampler module imports the families)
    from cadforge.templates import Sampler

Coord = Union[Expr, float, int]
"""A coordinate or dimension in a template call: a parameter reference (maybe negated) or a literal."""

Point2 = list[Coord]
"""A point ``[x, y]`` on a face or in a sketch, as the program writes it."""

CORNERS = [(1, 1), (-1, 1), (-1, -1), (1, -1)]
"""Quadrant signs of a rectangle's corners, counter-clockwise from +X+Y."""


def _tidy(k: float) -> float | int:
    """An integral factor as an int (``pitch * 2``, not ``pitch * 2.0``)."""
    return int(k) if float(k).is_integer() else k


def signed(value: Coord, sign: int) -> Coord:
    """``value`` for a positive sign, ``-value`` for a negative one (0 stays 0)."""
    if isinstance(value, (int, float)):
        return value * sign if value else 0
    return value if sign > 0 else -value


def corner_points(x: Coord, y: Coord, corners: list[tuple[int, int]] | None = None) -> list[Point2]:
    """The points ``[+-x, +-y]`` of a rectangle's corners (all four, or the quadrants given)."""
    return [[signed(x, sx), signed(y, sy)] for sx, sy in (corners or CORNERS)]


def scaled(s: Sampler, name: str, expr: Expr, k: float, semantic_type: str) -> Coord:
    """``expr * k`` as a declared parameter ``name`` (declared for ``|k|``, negated for ``k < 0``).

    A bare parameter reference scaled by +-1 is returned as is; any other expression is declared.
    """
    k = round(k, 6)
    if k == 0:
        return 0
    if abs(k) == 1 and isinstance(expr, Name):
        return signed(expr, 1 if k > 0 else -1)
    ref = s.derived(name, expr * _tidy(abs(k)), semantic_type)
    return signed(ref, 1 if k > 0 else -1)


def polar(s: Sampler, prefix: str, radius: Expr, angle_deg: float, semantic_type: str) -> Point2:
    """The point ``radius`` away from the origin at a fixed angle: ``[prefix_x, prefix_y]`` declared."""
    a = math.radians(angle_deg)
    return [scaled(s, f"{prefix}_x", radius, math.cos(a), semantic_type),
            scaled(s, f"{prefix}_y", radius, math.sin(a), semantic_type)]


def row_offsets(s: Sampler, prefix: str, pitch: Expr, count: int, semantic_type: str) -> list[Coord]:
    """Offsets of ``count`` equal steps ``pitch`` centred on 0, one declared parameter per distinct magnitude.

    Two: ``[-prefix, +prefix]`` with ``prefix = pitch * 0.5``; three: ``[-pitch, 0, pitch]``; four:
    ``prefix_inner = pitch * 0.5`` and ``prefix_outer = pitch * 1.5``; and so on.
    """
    factors = [i - (count - 1) / 2 for i in range(count)]
    magnitudes = sorted({abs(f) for f in factors if f})
    names: dict[float, Coord] = {}
    for j, m in enumerate(magnitudes):
        suffix = "" if len(magnitudes) == 1 else ("_inner" if j == 0 else "_outer" if j == len(magnitudes) - 1 else f"_{j + 1}")
        names[m] = pitch if m == 1 else s.derived(f"{prefix}{suffix}", pitch * _tidy(m), semantic_type)
    return [signed(names[abs(f)], 1 if f > 0 else -1) if f else 0 for f in factors]


def ring_points(s: Sampler, prefix: str, radius: Expr, count: int, start_deg: float, semantic_type: str) -> list[Point2]:
    """``count`` points evenly spaced on a circle of ``radius`` from ``start_deg`` (a bolt circle as positions).

    One parameter ``prefix_<n>`` is declared per distinct |cos| or |sin| factor other than 0 and 1
    (a six-hole circle at 0 degrees needs ``radius * 0.5`` and ``radius * 0.866025``), so the
    positions are references to the radius and its declared fractions.
    """
    factors: dict[float, Coord] = {}

    def coord(k: float) -> Coord:
        k = round(k, 6)
        if k == 0:
            return 0
        m = abs(k)
        if m not in factors:
            factors[m] = radius if m == 1 else s.derived(f"{prefix}_{len([f for f in factors if f != 1]) + 1}", radius * _tidy(m),
                                                         semantic_type)
        return signed(factors[m], 1 if k > 0 else -1)

    points = []
    for i in range(count):
        a = math.radians(start_deg + 360 * i / count)
        points.append([coord(math.cos(a)), coord(math.sin(a))])
    return points


def at(point: Point2) -> dict[str, Any]:
    """``{'position': point}``, or nothing for the origin (the face-feature default), to pass as ``**at(point)``."""
    return {} if all(isinstance(c, (int, float)) and c == 0 for c in point) else {"position": point}


def given(**pairs: Any) -> dict[str, Any]:
    """The keyword arguments whose value is not None: optional keywords passed as ``**given(angle=...)``.

    A call then leaves an extension keyword out at its default (no literal 0 in the program).
    """
    return {k: v for k, v in pairs.items() if v is not None}
