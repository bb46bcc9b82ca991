"""Starter families of levels 1 and 2: stocks, drilled plates and spacers."""

from __future__ import annotations

from cadforge.templates import Sampler, template


@template("rect_stock", level=1, category="stock")
def rect_stock(s: Sampler, part) -> None:
    """A rectangular block or plate of stock."""
    length = s.param("length", 20, 160, "length")
    width = s.param("width", 15, 100, "width")
    if s.chance(0.5):
        height = s.param("height", 10, 80, "height")
        part.box(length=length, width=width, height=height).named("stock")
    else:
        thickness = s.param("thickness", 2, 12, "thickness")
        part.plate(length=length, width=width, thickness=thickness).named("stock")


@template("round_stock", level=1, category="stock")
def round_stock(s: Sampler, part) -> None:
    """Round, tubular or hexagonal bar stock."""
    kind = s.choice(["cylinder", "tube", "prism"])
    height = s.param("length", 20, 200, "length")
    axis = s.choice(["Z", "X"])
    if kind == "cylinder":
        part.cylinder(radius=s.param("radius", 5, 50, "radius"), height=height, axis=axis).named("bar")
    elif kind == "tube":
        outer = s.param("outer_radius", 10, 50, "radius")
        wall = s.param("wall", 1.5, 8, "wall")
        part.tube(outer_radius=outer, inner_radius=outer - wall, height=height, axis=axis).named("bar")
    else:
        part.prism(sides=s.choice([6, 8]), diameter=s.param("across_corners", 10, 80, "diameter"),
                   height=height, axis=axis).named("bar")


@template("drilled_plate", level=2, category="plate")
def drilled_plate(s: Sampler, part) -> None:
    """A mounting plate with rounded corners and a grid or row of holes."""
    length = s.param("length", 60, 160, "length")
    width = s.param("width", 40, 100, "width")
    thickness = s.param("thickness", 3, 12, "thickness")
    margin = s.param("edge_margin", 8, 14, "offset")
    hole_d = s.param("hole_diameter", 3, 7, "diameter")
    plate = part.plate(length=length, width=width, thickness=thickness).named("plate")
    body = plate
    if s.chance(0.7):
        body = part.fillet(target=plate, edges=plate.edges("|Z"), radius=s.param("corner_radius", 2, 7, "radius"),
                           label="corner_round").named("rounded")
    if s.chance(0.5):
        columns = s.integer(2, 4)
        body = part.hole_grid(target=body, face=body.top_face(), diameter=hole_d, columns=columns, rows=2,
                              column_spacing=(length - margin * 2) / (columns - 1), row_spacing=width - margin * 2,
                              label="bolt_grid").named("holes")
    else:
        count = s.integer(2, 5)
        body = part.hole_pattern(target=body, face=body.top_face(), diameter=hole_d, count=count,
                                 spacing=(length - margin * 2) / (count - 1)).named("holes")
    if s.chance(0.5):
        part.chamfer(target=body, edges=body.edges(">Z"), distance=s.param("chamfer", 0.4, 1.2, "offset", 0.1))


@template("spacer_bushing", level=2, category="spacer")
def spacer_bushing(s: Sampler, part) -> None:
    """A spacer or bushing: a tube with chamfered or filleted ends, optionally flanged."""
    outer = s.param("outer_radius", 6, 30, "radius")
    wall = s.param("wall", 2, 5, "wall")
    height = s.param("height", 8, 60, "height")
    body = part.tube(outer_radius=outer, inner_radius=outer - wall, height=height, label="spacer_body").named("sleeve")
    if s.chance(0.5):
        flange_r = s.param("flange_overhang", 3, 10, "offset")
        flange_t = s.param("flange_thickness", 1.5, 4, "thickness")
        ring = part.tube(outer_radius=outer + flange_r, inner_radius=outer - wall, height=flange_t,
                         label="sleeve_body").named("flange_ring")
        body = part.join(target=body, tool=ring, label="merged_feature").named("flanged")
    edge = s.param("edge_break", 0.3, 1.0, "offset", 0.1)
    if s.chance(0.5):
        part.chamfer(target=body, edges=body.edges(">Z"), distance=edge, label="lead_in_chamfer")
    else:
        part.fillet(target=body, edges=body.edges(">Z"), radius=edge)
