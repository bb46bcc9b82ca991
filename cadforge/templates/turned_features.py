"""Features shared by the turned-part families: derived dimensions, bolt-circle positions, D-flats,
keyways, rectangular and V grooves on round bodies, written in the FllumaOne dialect.

Dialect rules these helpers keep (see ``/tmp/helpers/templates.md`` of issue 13): a call never
carries arithmetic, so every dependent dimension becomes a *declared derived parameter* with a
readable name (:class:`Dims`); tools are built as primitives, placed, and combined with
``boolean_cut`` (the real dialect's vocabulary); negated references (``-params['x']``) are fine.

Geometry conventions (those of :mod:`cadforge.cad.ops_primitive`): a box is centred on its
``origin`` in X, Y *and Z* (so a tool box is placed by its centre); cylinders stand on their
bottom disc; turned profiles are drawn with x = radius and y = height and
revolved about global Z. Groove sketches are drawn on the ``'XZ'`` plane, whose local y is global
Z, so the section lies at (radius, height) whichever of the two readings of a revolved sketch
(placed plane revolved about global Z, or sketch y laid on Z) the kernel takes.
"""

from __future__ import annotations

import math
from typing import Any, Union

from cadforge.cad.expressions import Expr, Name, Neg

HEX_CORNER = 1.154701  # across-corners / across-flats of a hexagon
OCT_CORNER = 1.082392  # across-corners / across-flats of an octagon

Coord = Union[Expr, float, int]
"""A coordinate or dimension: a parameter reference (maybe negated), a derived one, or a literal."""


def _is_reference(value: object) -> bool:
    return isinstance(value, Name) or (isinstance(value, Neg) and isinstance(value.operand, Name))


class Dims:
    """Derived-dimension declarations of one family instance.

    ``d('hub_radius', bore + wall, 'hub_radius')`` declares a derived parameter (the runtime
    computes its value, min and max from the inputs) and returns its reference. A plain reference,
    a negated reference or a number is returned unchanged (nothing to declare); a negated
    expression declares its magnitude and returns the negated reference. An expression declared
    before (under any name) returns the existing parameter: one dimension, one parameter, also
    when a helper runs twice.
    """

    def __init__(self, s: Any):
        self.s = s
        self._scaled: dict[tuple[str, float], Coord] = {}
        self._by_text: dict[str, Name] = {}

    def __call__(self, name: str, expr: Coord, semantic_type: str | None = None) -> Coord:
        if not isinstance(expr, Expr) or _is_reference(expr):
            return expr
        if isinstance(expr, Neg):
            magnitude = self(name, expr.operand, semantic_type)
            return -magnitude
        text = expr.to_text()
        if text in self._by_text:
            return self._by_text[text]
        if name in self.s.params:
            raise ValueError(f"derived parameter {name!r}: declared again with another expression ({text})")
        ref: Name = self.s.derived(name, expr, semantic_type or name)
        self._by_text[text] = ref
        return ref

    def scaled(self, prefix: str, value: Coord, k: float, semantic_type: str) -> Coord:
        """``value * k`` as a tidy coordinate: 0, +-value, or +- a derived ``<prefix>_<n>``."""
        k = round(k, 6)
        if abs(k) < 1e-9:
            return 0
        if abs(abs(k) - 1) < 1e-9:
            return value if k > 0 else -value
        key = (prefix, abs(k))
        if key not in self._scaled:
            n = sum(1 for p, _ in self._scaled if p == prefix) + 1
            self._scaled[key] = self(f"{prefix}_{n}", value * abs(k), semantic_type)
        magnitude = self._scaled[key]
        return magnitude if k > 0 else -magnitude


def ring_positions(d: Dims, prefix: str, radius: Coord, count: int, start: float) -> list[list[Coord]]:
    """``count`` points evenly spaced on a circle of ``radius`` from ``start`` degrees (face X/Y).

    Components are derived parameters ``<prefix>_<n>`` (one per distinct magnitude), so a
    position list carries references only (a literal 0 where a point lies on an axis).
    """
    points: list[list[Coord]] = []
    for i in range(count):
        a = math.radians(start + 360 * i / count)
        points.append([d.scaled(prefix, radius, math.cos(a), "hole_offset"),
                       d.scaled(prefix, radius, math.sin(a), "hole_offset")])
    return points


def _on_axis(start: float, count: int) -> bool:
    """True when a ring of ``count`` points from ``start`` degrees puts a point on the X or Y axis."""
    for i in range(count):
        a = math.radians(start + 360 * i / count)
        if abs(math.cos(a)) < 1e-9 or abs(math.sin(a)) < 1e-9:
            return True
    return False


def ring_start(s: Any, count: int, options: tuple[float, ...] = (0, 15, 30, 45)) -> float:
    """A start angle for a ring of ``count`` holes, chosen among ``options`` that keep every point
    off the X and Y axes (a position on an axis carries a literal 0); any option when none does."""
    clear = [a for a in options if not _on_axis(a, count)]
    return float(s.choice(clear or list(options)))


def first_clear_start(count: int, options: tuple[float, ...]) -> float:
    """The first of ``options`` that keeps a ring of ``count`` points off the axes (else the first)."""
    for a in options:
        if not _on_axis(a, count):
            return a
    return options[0]


def counterbored_holes(d: Dims, part: Any, body: Any, positions: list[list[Coord]], diameter: Coord, head_diameter: Coord,
                       head_depth: Coord, name: str) -> Any:
    """Counterbored bolt holes from the body's bottom face as two hole patterns (the real dialect's way):
    the through holes, then the heads' blind recesses at the same positions."""
    holes = part.hole_pattern(name=name, target=body.bottom_face(), radius=d(f"{name}_radius", diameter * 0.5, "hole_radius"),
                              depth="through", positions=positions, semantic_type="bolt_hole_pattern")
    return part.hole_pattern(name=f"{name}_counterbores", target=holes.bottom_face(),
                             radius=d(f"{name}_head_radius", head_diameter * 0.5, "counterbore_radius"), depth=head_depth,
                             positions=positions, semantic_type="counterbore_pattern")


def cut_flat(d: Dims, part: Any, body: Any, radius: Coord, depth: Coord, center: Coord, height: Coord, side: str,
             name: str) -> Any:
    """Mill a D-flat ``depth`` deep into a round body of ``radius`` over a band ``height`` tall around z = ``center``.

    The tool is a box straddling the surface (``2 * depth`` thick, ``4 * radius`` wide, shifted a
    radius sideways so that it still covers the body and its origin carries no literal 0), cut
    with ``boolean_cut``. Returns the cut; its flat is ``flat.faces(side)`` (``'+X'``, ``'-X'``,
    ``'+Y'``, ``'-Y'``). The band's centre and ``height`` are declared as ``<name>_center`` /
    ``<name>_height`` when they are expressions.
    """
    thick = d(f"{name}_tool_thickness", depth * 2, "tool_thickness")
    wide = d(f"{name}_tool_width", radius * 4, "tool_width")
    z = d(f"{name}_center", center, "flat_center_height")
    tall = d(f"{name}_height", height, "flat_height")
    centre = radius if side[0] == "+" else -radius
    if side[1] == "X":  # shifted sideways by a radius: still covers the body, and no coordinate is a literal 0
        tool = part.box(name=f"{name}_tool", length=thick, width=wide, height=tall, origin=[centre, radius, z],
                        semantic_type="flat_cutter")
    else:
        tool = part.box(name=f"{name}_tool", length=wide, width=thick, height=tall, origin=[radius, centre, z],
                        semantic_type="flat_cutter")
    return part.boolean_cut(name=name, target=body, tool=tool, semantic_type="milled_flat")


def set_screw_flat(s: Any, d: Dims, part: Any, body: Any, radius: Coord, rb: Coord, center: Coord, height: Coord,
                   z_screw: Coord) -> Any:
    """A D-flat on +X of a hub of ``radius`` (``height`` tall around ``center``) with a tapped set screw at
    height ``z_screw``, drilled toward the bore of radius ``rb``.

    Declares ``flat_depth`` and ``set_screw_diameter``. Cut it while the flat is the body's only planar
    face looking along +X (``faces('+X')`` is the farthest such face).
    """
    fd = s.param("flat_depth", 0.8, 2, "flat_depth", 0.05)
    flat = cut_flat(d, part, body, radius, fd, center, height, "+X", "screw_flat")
    ss = s.param("set_screw_diameter", 3, 5, "thread_major_diameter", 0.05)
    return part.threaded_hole_on_face(name="set_screw", target=flat.faces("+X"), major_diameter=ss,
                                      pitch=d("set_screw_pitch", ss * 0.15, "thread_pitch"),
                                      depth=d("set_screw_depth", radius - fd - rb * 0.5, "thread_depth"),
                                      offset=side_position(d, "set_screw", z_screw),
                                      semantic_type="set_screw_hole")


def keyway_box(d: Dims, part: Any, body: Any, width: Coord, reach: Coord, center: Coord, height: Coord,
               name: str = "keyway", side: str = "+Y") -> Any:
    """Cut a rectangular keyway from the axis out to ``reach`` (bore radius + key depth) on ``side``,
    ``height`` long around z = ``center`` (a box centred there; make it overhang the part).

    ``reach`` is declared as ``<name>_reach`` and the tool's centre as ``<name>_reach_half``; the
    span's centre and ``height`` as ``<name>_center`` / ``<name>_length`` when they are expressions.
    """
    reach_ref = d(f"{name}_reach", reach, "key_reach")
    half = d(f"{name}_reach_half", reach_ref * 0.5, "key_offset")
    z = d(f"{name}_center", center, "keyway_center_height")
    tall = d(f"{name}_length", height, "keyway_length")
    y = half if side == "+Y" else -half
    tool = part.box(name=f"{name}_tool", length=width, width=reach_ref, height=tall, origin=[0, y, z],
                    semantic_type="keyway_cutter")
    return part.boolean_cut(name=name, target=body, tool=tool, semantic_type="keyway")


def groove_rect(d: Dims, part: Any, radius: Coord, depth: Coord, z: Coord, width: Coord, name: str) -> Any:
    """A rectangle on ``'XZ'`` straddling ``radius`` (``depth`` inward and outward) at height ``z``."""
    across = d(f"{name}_span", depth * 2, "groove_tool_width")
    zc = d(f"{name}_z", z, "groove_height")
    return part.sketch_rectangle(name=name, plane="XZ", width=across, height=width, center=[radius, zc],
                                 semantic_type="groove_section")


def ring_groove(d: Dims, part: Any, body: Any, radius: Coord, depth: Coord, z: Coord, width: Coord, name: str,
                semantic_type: str = "turned_groove") -> Any:
    """A rectangular groove turned into ``body`` (``groove_rect`` revolved about Z and cut)."""
    sk = groove_rect(d, part, radius, depth, z, width, f"{name}_profile")
    return part.groove(name=name, target=body, sketch=sk, semantic_type=semantic_type)


def v_groove(d: Dims, part: Any, body: Any, radius: Coord, depth: Coord, top_width: Coord, z: Coord, name: str) -> Any:
    """Cut a V belt groove (flanks at about 17 degrees) of ``top_width`` at ``radius`` around height ``z``.

    The section (x = radius, y = height; its corners derived parameters of the groove's inputs) is
    revolved into a ring and cut with ``boolean_cut``, as real programs turn a groove.
    """
    ext = depth * 0.5
    half = top_width * 0.5
    r_out = d("v_groove_outer_radius", radius + ext, "groove_outer_radius")
    r_in = d("v_groove_root_radius", radius - depth, "groove_root_radius")
    if isinstance(z, (int, float)) and z == 0:  # centred on z = 0: the section is symmetric
        rim = d("v_groove_rim_half_width", half + ext * 0.3, "groove_half_width")
        root = d("v_groove_root_half_width", half - depth * 0.3, "groove_half_width")
        pts = [[r_out, -rim], [r_in, -root], [r_in, root], [r_out, rim]]
    else:
        pts = [[r_out, d(f"{name}_z1", z - half - ext * 0.3, "groove_flank_height")],
               [r_in, d(f"{name}_z2", z - half + depth * 0.3, "groove_flank_height")],
               [r_in, d(f"{name}_z3", z + half - depth * 0.3, "groove_flank_height")],
               [r_out, d(f"{name}_z4", z + half + ext * 0.3, "groove_flank_height")]]
    sk = part.sketch_polygon(name=f"{name}_profile", points=pts, closed=True, semantic_type="v_groove_section")
    ring = part.revolve(name=f"{name}_ring", profile=sk, semantic_type="groove_ring")
    return part.boolean_cut(name=name, target=body, tool=ring, semantic_type="belt_groove")


def polar_point(d: Dims, prefix: str, radius: Coord, angle_deg: float) -> list[Coord]:
    """The point ``radius`` from the axis at ``angle_deg`` (off the axes), as ``[<prefix>_x, <prefix>_y]``.

    Round tools that a circular pattern copies are placed at half a pitch off the X axis this
    way, so that their origin carries references rather than a literal 0.
    """
    a = math.radians(angle_deg)
    return [d(f"{prefix}_x", radius * round(math.cos(a), 6), "tool_offset"),
            d(f"{prefix}_y", radius * round(math.sin(a), 6), "tool_offset")]


def side_position(d: Dims, name: str, z: Coord) -> list[Coord]:
    """A position on a side face (a flat whose normal lies in the XY plane) at global height ``z``.

    On such a face the workplane's local x is horizontal and its local y is global Z, with the
    origin at the axis's height 0 (CadQuery's projected-origin workplane), so the point is
    ``[0, z]``; ``z`` is declared as ``<name>_height`` when it is an expression.
    """
    return [0, d(f"{name}_height", z, "port_height")]
