"""Placement helpers shared by the template families: scaled expressions, polar points, corners.

Coordinates stay expressions of declared parameters, with tidy constants, so a program never
carries a dimension as a bare literal.
"""

from __future__ import annotations

import math
from typing import Union

from cadforge.cad.expressions import Expr

Coord = Union[Expr, float]
"""A coordinate or dimension in a template: an expression of parameters, or a tidy constant."""

Point2 = tuple[Coord, Coord]
"""A point in a sketch or on a face."""

CORNERS = [(1, 1), (-1, 1), (-1, -1), (1, -1)]
"""Quadrant signs of a rectangle's corners, counter-clockwise from +X+Y."""


def scaled(expr: Expr, k: float) -> Coord:
    """``expr * k`` with a tidy constant (0 gives the literal 0, +-1 the bare expression)."""
    k = round(k, 6)
    if k == 0:
        return 0
    if k == 1:
        return expr
    if k == -1:
        return -expr
    return expr * k if k > 0 else -(expr * -k)


def polar(radius: Expr, angle_deg: float) -> Point2:
    """A point ``radius`` away from the origin at a fixed angle (coordinates as expressions)."""
    a = math.radians(angle_deg)
    return (scaled(radius, math.cos(a)), scaled(radius, math.sin(a)))
