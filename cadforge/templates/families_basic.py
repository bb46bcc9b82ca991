"""Starter families of levels 1 and 2: stocks, drilled plates and spacers, in the FllumaOne dialect.

Calls follow the dialect (``name=`` first, ``semantic_type=`` last, no arithmetic inside a call):
every derived dimension is a declared parameter with an expression. Plates and boxes sit centred in
X/Y on z = 0; face positions are global X/Y on the face.
"""

from __future__ import annotations

import math
from typing import Any

from cadforge.cad.expressions import Name
from cadforge.templates import Sampler, template
from cadforge.templates.placement import Coord, corner_points, row_offsets, signed


@template("rect_stock", level=1, category="stock")
def rect_stock(s: Sampler, part: Any) -> None:
    """A rectangular block or plate of stock."""
    length = s.param("length", 20, 160, "overall_length")
    width = s.param("width", 15, 100, "overall_width")
    if s.chance(0.5):
        height = s.param("height", 10, 80, "overall_height")
        part.box(name="stock", length=length, width=width, height=height,
                 semantic_type=s.choice(["stock_block", "main_body"]))
    else:
        thickness = s.param("thickness", 2, 12, "thickness")
        part.plate(name="stock", width=length, height=width, thickness=thickness,
                   semantic_type=s.choice(["base_plate", "plate_stock"]))


@template("round_stock", level=1, category="stock")
def round_stock(s: Sampler, part: Any) -> None:
    """Round, tubular or hexagonal bar stock (along Z or lying along X)."""
    kind = s.choice(["cylinder", "tube", "prism"])
    height = s.param("length", 20, 200, "overall_length")
    axis = {"axis": "X"} if s.chance(0.5) else {}
    if kind == "cylinder":
        part.cylinder(name="bar", radius=s.param("radius", 5, 50, "bar_radius"), height=height, **axis,
                      semantic_type=s.choice(["round_bar", "cylindrical_body"]))
    elif kind == "tube":
        outer = s.param("outer_radius", 10, 50, "outer_radius")
        wall = s.param("wall", 1.5, 8, "wall_thickness")
        inner = s.derived("inner_radius", outer - wall, "inner_radius")
        part.tube(name="bar", outer_radius=outer, inner_radius=inner, height=height, **axis,
                  semantic_type=s.choice(["tube_body", "tube_stock"]))
    else:  # a hexagon (a corner on the sketch's x axis) or an octagon (flats on both axes), extruded
        sides = s.choice([6, 8])
        radius = s.derived("circumradius", s.param("across_corners", 10, 80, "across_corners") * 0.5, "circumradius")
        outline = part.sketch_polygon(name="bar_outline", **({"plane": "YZ"} if axis else {}),
                                      points=_polygon_points(s, radius, sides, 0 if sides == 6 else 180 / sides), closed=True,
                                      semantic_type="hex_profile" if sides == 6 else "octagon_profile")
        part.extrude(name="bar", profile=outline, height=height,
                     semantic_type=s.choice(["polygonal_prism", "hex_bar" if sides == 6 else "octagon_bar"]))


def _polygon_points(s: Sampler, radius: Name, sides: int, start: float) -> list[list[Coord]]:
    """The corners of a regular polygon of circumradius ``radius``: one derived parameter per distinct coordinate magnitude."""
    magnitudes: dict[float, Coord] = {1.0: radius, 0.0: 0}

    def coord(value: float) -> Coord:
        m = round(abs(value), 6)
        if m not in magnitudes:
            magnitudes[m] = s.derived(f"vertex_offset_{len(magnitudes) - 1}", radius * m, "vertex_offset")
        return signed(magnitudes[m], 1 if value > 0 else -1)

    angles = [math.radians(start + 360 * i / sides) for i in range(sides)]
    return [[coord(math.cos(a)), coord(math.sin(a))] for a in angles]


@template("drilled_plate", level=2, category="plate")
def drilled_plate(s: Sampler, part: Any) -> None:
    """A mounting plate with rounded corners and a grid or a staggered row of holes."""
    length = s.param("length", 60, 160, "overall_length")
    width = s.param("width", 40, 100, "overall_width")
    thickness = s.param("thickness", 3, 12, "thickness")
    margin = s.param("edge_margin", 8, 14, "edge_margin")
    hole_r = s.param("hole_radius", 1.5, 3.5, "hole_radius", 0.1)
    body = part.plate(name="plate", width=length, height=width, thickness=thickness,
                      semantic_type=s.choice(["base_plate", "mounting_plate"]))
    if s.chance(0.7):
        body = part.fillet(name="rounded_corners", target=body.vertical_edges(),
                           radius=s.param("corner_radius", 2, 7, "corner_radius"), semantic_type="corner_fillet")
    hole_y = s.derived("hole_offset_y", width * 0.5 - margin, "hole_offset")
    if s.chance(0.5):
        columns = s.integer(2, 4)
        if columns == 2:
            positions = corner_points(s.derived("hole_offset_x", length * 0.5 - margin, "hole_offset"), hole_y)
        else:
            pitch = s.derived("hole_pitch", (length - margin * 2) / (columns - 1), "hole_spacing")
            xs = row_offsets(s, "hole_column_x", pitch, columns, "hole_offset")
            positions = [[x, y] for y in (hole_y, -hole_y) for x in xs]
        semantic = s.choice(["mounting_hole", "bolt_hole_pattern"])
    else:
        # a staggered row: the holes alternate between the two long edges
        count = s.integer(2, 5)
        pitch = s.derived("hole_pitch", (length - margin * 2) / (count - 1), "hole_spacing")
        xs = row_offsets(s, "hole_column_x", pitch, count, "hole_offset")
        positions = [[x, hole_y if i % 2 == 0 else -hole_y] for i, x in enumerate(xs)]
        semantic = s.choice(["mounting_hole", "staggered_holes"])
    body = part.hole_pattern(name="holes", target=body.top_face(), radius=hole_r, depth="through", positions=positions,
                             semantic_type=semantic)
    if s.chance(0.5):
        part.chamfer(name="edge_break", target=body.top_outer_edges(),
                     distance=s.param("chamfer", 0.4, 1.2, "chamfer_distance", 0.1), semantic_type="outer_chamfer")


@template("spacer_bushing", level=2, category="spacer")
def spacer_bushing(s: Sampler, part: Any) -> None:
    """A spacer or bushing: a tube with chamfered or filleted ends, optionally flanged."""
    outer = s.param("outer_radius", 6, 30, "outer_radius")
    wall = s.param("wall", 2, 5, "wall_thickness")
    height = s.param("height", 8, 60, "overall_height")
    inner = s.derived("inner_radius", outer - wall, "bore_radius")
    body = part.tube(name="sleeve", outer_radius=outer, inner_radius=inner, height=height,
                     semantic_type=s.choice(["spacer_body", "sleeve_body"]))
    if s.chance(0.5):
        overhang = s.param("flange_overhang", 3, 10, "flange_overhang")
        flange_t = s.param("flange_thickness", 1.5, 4, "flange_thickness")
        flange_r = s.derived("flange_radius", outer + overhang, "flange_radius")
        ring = part.tube(name="flange_ring", outer_radius=flange_r, inner_radius=inner, height=flange_t,
                         semantic_type="flange_ring")
        body = part.boolean_join(name="flanged", target=body, tool=ring, semantic_type="flanged_sleeve")
    edge = s.param("edge_break", 0.3, 1.0, "edge_break", 0.1)
    if s.chance(0.5):
        part.chamfer(name="end_chamfer", target=body.top_edges(), distance=edge, semantic_type="lead_in_chamfer")
    else:
        part.fillet(name="end_round", target=body.top_edges(), radius=edge, semantic_type="edge_fillet")
