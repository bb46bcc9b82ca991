"""Families of blocks, housings and manifolds machined from stock (levels 1-3).

The swept, lofted and shelled families (levels 3-4) are in :mod:`cadforge.templates.families_housings_swept`;
the two modules register in this order (module name order), keeping the template registry's order.
"""

from __future__ import annotations

from cadforge.cad.expressions import Name
from cadforge.cad.handles import Handle
from cadforge.cad.part import Part
from cadforge.errors import OperationError
from cadforge.templates import Sampler, template
from cadforge.templates.placement import Coord, Point2
from cadforge.templates.threads import thread_param


# level 1 --------------------------------------------------------------------------------------
@template("block_stock", level=1, category="stock")
def block_stock(s: Sampler, part) -> None:
    """A block of stock: a box with one chamfered or rounded edge set, or a polygonal bar."""
    kind = s.choice(["chamfered", "rounded", "prism"])
    if kind == "prism":
        part.prism(sides=s.choice([5, 6, 6, 8]), diameter=s.param("across_corners", 16, 90, "diameter"),
                   height=s.param("length", 20, 160, "length"), axis=s.choice(["Z", "X", "Y"]),
                   label=s.choice(["polygonal_prism", "hex_body"])).named("bar")
        return
    length = s.param("length", 20, 140, "length")
    width = s.param("width", 15, 90, "width")
    height = s.param("height", 10, 70, "height")
    block = part.box(length=length, width=width, height=height,
                     label=s.choice(["stock_block", "base_block", "mounting_block"])).named("block")
    edges = block.edges(s.choice(["|Z", ">Z", "|X", "<Z", "|Y"]))
    if kind == "chamfered":
        part.chamfer(target=block, edges=edges, distance=s.param("chamfer", 0.5, 4, "offset", 0.1),
                     label=s.choice(["edge_chamfer", "lead_in_chamfer"])).named("broken_edges")
    else:
        part.fillet(target=block, edges=edges, radius=s.param("edge_radius", 0.5, 4, "radius", 0.1),
                    label=s.choice(["edge_fillet", "corner_round", "blend_fillet"])).named("rounded_edges")


# level 2 --------------------------------------------------------------------------------------
@template("drilled_block", level=2, category="block")
def drilled_block(s: Sampler, part) -> None:
    """A rectangular block drilled with one to four holes, an optional cross hole and chamfers."""
    length = s.param("length", 50, 120, "length")
    width = s.param("width", 40, 80, "width")
    height = s.param("height", 15, 50, "height")
    block = part.box(length=length, width=width, height=height,
                     label=s.choice(["stock_block", "mounting_block"])).named("block")
    body = block
    chamfer_where = s.choice(["outer", "holes", "both"])
    if chamfer_where in ("outer", "both"):
        body = part.chamfer(target=block, edges=block.edges(s.choice(["|Z", ">Z"])),
                            distance=s.param("edge_chamfer", 0.5, 2.0, "offset", 0.1)).named("edge_break")
    hole_d = s.param("hole_diameter", 4, 9, "diameter")
    count = s.integer(1, 4)
    margin = s.param("edge_margin", 8, 12, "offset") if count > 1 else None
    through = s.chance(0.6)
    depth = None if through else s.param("hole_depth", 6, 13, "depth")
    label = "through_hole" if through else "blind_hole"
    dx: Coord
    dy: Coord
    dx, dy = (length / 2 - margin, width / 2 - margin) if margin is not None else (0, 0)
    layouts: dict[int, list[Point2]] = {1: [(0, 0)], 2: [(-dx, 0), (dx, 0)], 3: [(-dx, 0), (0, 0), (dx, 0)],
                                        4: [(-dx, -dy), (dx, -dy), (dx, dy), (-dx, dy)]}
    spots = layouts[count]
    for i, spot in enumerate(spots):
        body = part.hole(target=body, face=block.top_face(), diameter=hole_d, depth=depth, position=spot,
                         label=s.choice([label, "mounting_hole"])).named(f"hole_{i + 1}")
    if count in (2, 4) and s.chance(0.5):
        body = part.hole(target=body, face=block.faces(s.choice([">Y", "<Y"])),
                         diameter=s.param("cross_hole_diameter", 3, 6, "diameter"), label="through_hole",
                         role="detail_feature").named("cross_hole")
    if chamfer_where in ("holes", "both"):
        part.chamfer(target=body, edges=body.edges("%CIRCLE"), distance=s.param("hole_chamfer", 0.3, 1.2, "offset", 0.1),
                     label="lead_in_chamfer").named("hole_chamfers")


@template("spacer_block", level=2, category="spacer")
def spacer_block(s: Sampler, part) -> None:
    """A rectangular spacer block with a grid of clearance holes and broken corners."""
    length = s.param("length", 60, 140, "length")
    width = s.param("width", 45, 90, "width")
    height = s.param("thickness", 6, 30, "thickness")
    block = part.box(length=length, width=width, height=height, label=s.choice(["stock_block", "base_block"])).named("spacer")
    body = block
    corner = s.choice(["fillet", "chamfer", "none"])
    if corner == "fillet":
        body = part.fillet(target=block, edges=block.edges("|Z"), radius=s.param("corner_radius", 1.5, 5, "radius"),
                           label="corner_round").named("rounded")
    elif corner == "chamfer":
        body = part.chamfer(target=block, edges=block.edges("|Z"), distance=s.param("corner_chamfer", 1, 4, "offset"),
                            label="edge_chamfer").named("chamfered")
    margin = s.param("edge_margin", 6, 12, "offset")
    columns, rows = s.choice([(2, 2), (3, 2), (4, 2), (2, 3), (3, 3), (4, 3), (3, 1), (4, 1)])
    face = block.top_face() if s.chance(0.6) else block.bottom_face()
    grid = dict(target=body, face=face, diameter=s.param("hole_diameter", 3, 6.5, "diameter"), columns=columns, rows=rows,
                column_spacing=(length - margin * 2) / (columns - 1),
                row_spacing=(width - margin * 2) / (rows - 1) if rows > 1 else margin,
                label=s.choice(["hole_grid", "bolt_grid"]))
    if s.chance(0.3):
        grid["depth"] = height * 0.6
    body = part.hole_grid(**grid).named("holes")
    if corner == "none" and s.chance(0.6):
        part.chamfer(target=body, edges=body.edges(">Z"), distance=s.param("edge_chamfer", 0.3, 1.0, "offset", 0.1),
                     label="edge_chamfer").named("top_chamfer")


@template("pocketed_block", level=2, category="block")
def pocketed_block(s: Sampler, part) -> None:
    """A block with rounded corners and a rectangular pocket, optionally drilled through the floor."""
    length = s.param("length", 50, 130, "length")
    width = s.param("width", 35, 90, "width")
    height = s.param("height", 15, 50, "height")
    block = part.box(length=length, width=width, height=height, label=s.choice(["base_block", "mounting_block"])).named("block")
    body = part.fillet(target=block, edges=block.edges("|Z"), radius=s.param("corner_radius", 2, 8, "radius"),
                       label=s.choice(["corner_round", "edge_fillet"])).named("rounded")
    wall = s.param("pocket_wall", 5, 12, "wall")
    depth = s.param("pocket_depth", 4, 12, "depth")
    pocket = dict(target=body, face=block.top_face(), length=length - wall * 2, width=width - wall * 2, depth=depth,
                  label=s.choice(["rect_pocket", "recess"]))
    if s.chance(0.6):
        pocket["corner_radius"] = s.param("pocket_corner_radius", 1, 5, "radius")
    body = part.pocket(**pocket).named("pocket")
    if s.chance(0.5):
        part.hole(target=body, face=block.bottom_face(), diameter=s.param("drain_diameter", 4, 10, "diameter"),
                  label=s.choice(["through_hole", "bore"])).named("drain_hole")


# level 3 --------------------------------------------------------------------------------------
def _trim_envelope(s: Sampler, part: Part, kind: str, length: Name, width: Name, height: Name,
                   hole_d: Name) -> tuple[Handle, Coord, Coord, Coord | None]:
    """The solid a mounting block is intersected with, the hole offsets it leaves and, crowned, the end margin."""
    end_margin: Coord | None = None
    hole_x: Coord
    row_y: Coord
    if kind == "rounded_ends":
        trim = s.param("end_trim", 2, 9, "offset")
        envelope = part.cylinder(radius=length / 2 - trim, height=height * 1.2, origin=(0, 0, -height * 0.1),
                                 label="round_boss_body").named("end_envelope")
        hole_x = length / 2 - trim - hole_d - s.param("end_wall", 3, 7, "wall") - width * 0.1
        row_y = width * 0.2
    elif kind == "crowned":
        crown_r = s.param("crown_radius", 50, 90, "radius")
        lift = s.param("crown_flat", 0.2, 1.0, "offset", 0.05)
        envelope = part.cylinder(radius=crown_r, height=length * 1.2, axis="X",
                                 origin=(-length * 0.6, 0, height + lift - crown_r),
                                 label="cylindrical_stock").named("crown_envelope")
        end_margin = s.param("end_margin", 8, 14, "offset")
        hole_x = length / 2 - end_margin - hole_d * 0.5
        row_y = width * 0.225
    else:
        draft = s.param("draft_inset", 2.5, 6, "offset")
        base_plane = part.workplane(plane="XY", offset=-height * 0.1).named("envelope_base_plane")
        top_plane = part.workplane(plane="XY", offset=height * 1.1).named("envelope_top_plane")
        if s.chance(0.5):
            base = part.sketch_rectangle(plane=base_plane, width=length, height=width).named("envelope_base")
            top = part.sketch_rectangle(plane=top_plane, width=length - draft * 2, height=width - draft * 2).named("envelope_top")
        else:
            base = part.sketch_rounded_rectangle(plane=base_plane, width=length, height=width,
                                                 corner_radius=draft).named("envelope_base")
            top = part.sketch_rounded_rectangle(plane=top_plane, width=length - draft * 2, height=width - draft * 2,
                                                corner_radius=draft * 0.5).named("envelope_top")
        envelope = part.loft(sections=[base, top], ruled=True, label="lofted_body").named("envelope")
        hole_x = length / 2 - draft - hole_d - s.param("end_wall", 3, 7, "wall")
        row_y = (width / 2 - draft) * 0.5
    return envelope, hole_x, row_y, end_margin


def _required(value: Coord | None) -> Coord:
    if value is None:  # pragma: no cover - a crowned block always declares its end margin
        raise OperationError("intersected_mounting_block: a crowned block without an end margin")
    return value


@template("intersected_mounting_block", level=3, category="block")
def intersected_mounting_block(s: Sampler, part) -> None:
    """A mounting block trimmed by intersecting it with a cylinder or a lofted envelope, then drilled."""
    kind = s.choice(["rounded_ends", "crowned", "lofted"])
    length = s.param("length", 80, 140, "length")
    width = s.param("width", 25, 42, "width") if kind == "rounded_ends" else s.param("width", 36, 60, "width")
    height = s.param("height", 24, 45, "height")
    block = part.box(length=length, width=width, height=height, label="mounting_block").named("block")
    stock = block
    if kind == "crowned" and s.chance(0.6):
        stock = part.fillet(target=block, edges=block.edges("|Z"), radius=s.param("corner_radius", 2, 6, "radius"),
                            label="corner_round").named("rounded_block")
    if s.chance(0.5):
        stock = part.chamfer(target=stock, edges=stock.edges(s.choice(["<Z", "|X"])),
                             distance=s.param("edge_chamfer", 0.8, 2.5, "offset", 0.1), label="edge_chamfer").named("broken_block")
    hole_d = s.param("hole_diameter", 4, 7, "diameter")
    envelope, hole_x, row_y, end_margin = _trim_envelope(s, part, kind, length, width, height, hole_d)
    body = part.intersect_solid(target=stock, tool=envelope,
                                label=s.choice(["intersected_body", "trimmed_envelope"])).named("trimmed")
    cross = kind == "crowned" or s.chance(0.5)
    style = s.choice(["pair", "grid", "counterbored"])
    columns = 2
    if style == "pair" or kind == "crowned" and style == "counterbored":
        body = part.hole_pattern(target=body, face=block.bottom_face(), diameter=hole_d, count=2, spacing=hole_x * 2,
                                 label="hole_row").named("mount_holes")
    elif style == "grid":
        columns = 2 if cross else s.choice([2, 3])
        body = part.hole_grid(target=body, face=block.bottom_face(), diameter=hole_d, columns=columns, rows=2,
                              column_spacing=hole_x * 2 / (columns - 1), row_spacing=row_y * 2,
                              label="bolt_grid").named("mount_holes")
    else:
        cb_d = s.param("cbore_diameter", 8, 11, "diameter")
        spots = [(-hole_x, 0), (hole_x, 0)] if s.chance(0.5) else [
            (0 - hole_x, 0 - row_y), (hole_x, 0 - row_y), (hole_x, row_y), (0 - hole_x, row_y)]
        for i, spot in enumerate(spots):
            body = part.counterbore(target=body, face=block.top_face(), diameter=hole_d, cbore_diameter=cb_d,
                                    cbore_depth=height * 0.25, position=spot).named(f"mount_cbore_{i + 1}")
    if not (style == "grid" and columns == 3) and s.chance(0.6):
        body = part.pocket(target=body, face=block.bottom_face(), length=(hole_x - hole_d) * 2, width=width * 0.3,
                           depth=height * 0.12, label=s.choice(["recess", "rect_pocket"])).named("relief_pocket")
    if cross:
        bore_face = block.faces(s.choice([">Y", "<Y"]))
        bore_d = s.param("cross_bore_diameter", 5, 9, "diameter")
        if s.chance(0.5):
            body = part.hole(target=body, face=bore_face, diameter=bore_d, position=(0, -height * 0.08), label="bore",
                             role="primary_feature").named("cross_bore")
        else:
            body = part.counterbore(target=body, face=bore_face, diameter=bore_d, cbore_diameter=bore_d + 2.5,
                                    cbore_depth=s.param("bore_seat_depth", 1.5, 4, "depth"),
                                    position=(0, -height * 0.08), role="primary_feature").named("cross_bore")
        if kind == "crowned" and s.chance(0.7):
            tap_d, pitch = thread_param(s, "tap", 4, 7)
            for i, side in enumerate(s.choice([[">X"], ["<X"], [">X", "<X"]])):
                body = part.threaded_hole(target=body, face=block.faces(side), diameter=tap_d, pitch=pitch,
                                          depth=_required(end_margin) * 0.6).named(f"end_tap_{i + 1}")
    else:
        tap_d, pitch = thread_param(s, "tap", 4, 7)
        for i, sx in enumerate((-1, 1)):
            body = part.threaded_hole(target=body, face=block.top_face(), diameter=tap_d, pitch=pitch,
                                      depth=height * 0.4, position=(hole_x * 0.4 * sx, 0)).named(f"top_tap_{i + 1}")


@template("pillow_block", level=3, category="housing")
def pillow_block(s: Sampler, part) -> None:
    """A pillow block: base with mounting slots, a neck and a horizontal bored housing boss."""
    base_len = s.param("base_length", 45, 90, "length")
    ear = s.param("ear_width", 16, 26, "width")
    radius = s.param("housing_radius", 12, 28, "radius")
    base_w = s.derived("base_width", radius * 2 + ear * 2, "width")
    t = s.param("base_thickness", 8, 16, "thickness")
    stand = s.param("neck_height", 2, 14, "height")
    housing_len = s.param("housing_length", 25, 42, "length")
    wall = s.param("housing_wall", 3, 8, "wall")
    centre_z = s.derived("shaft_height", t + stand + radius, "height")
    base = part.box(length=base_len, width=base_w, height=t, label="base_block").named("base")
    body = base
    edge = s.param("base_edge_break", 1.5, 5, "offset")
    if s.chance(0.7):
        body = part.chamfer(target=base, edges=base.edges("|Z"), distance=edge, label="edge_chamfer").named("base_chamfer")
    else:
        body = part.fillet(target=base, edges=base.edges("|Z"), radius=edge, label="corner_round").named("base_round")
    neck = part.box(length=housing_len * 0.7, width=radius * 1.4, height=centre_z - t * 0.5, origin=(0, 0, t * 0.5),
                    label="mounting_block", role="primary_feature").named("neck")
    housing = part.cylinder(radius=radius, height=housing_len, axis="X", origin=(-housing_len / 2, 0, centre_z),
                            label="round_boss_body", role="primary_feature").named("housing")
    if s.chance(0.5):
        body = part.join(target=body, tool=neck).named("with_neck")
        body = part.join(target=body, tool=housing, label="merged_feature").named("with_housing")
    else:
        upper = part.join(target=housing, tool=neck).named("housing_neck")
        body = part.join(target=body, tool=upper, label="merged_feature").named("with_housing")
    bore_face = housing.faces(s.choice([">X", "<X"]))
    if s.chance(0.5):
        body = part.hole(target=body, face=bore_face, diameter=(radius - wall) * 2, label="bore").named("bore")
    else:
        body = part.counterbore(target=body, face=bore_face, diameter=(radius - wall) * 2,
                                cbore_diameter=(radius - wall * 0.5) * 2, cbore_depth=housing_len * 0.2).named("bore")
    slot_w = s.param("slot_width", 5, 8, "width")
    y = radius + ear / 2
    slot_len: Coord
    spots: list[Point2]
    if s.chance(0.5):
        slot_len = s.param("slot_length", 6, 16, "length")
        spots, angle = [(0, -y), (0, y)], 0
    else:
        slot_len = ear - slot_w - 6
        spots = [(0, -y), (0, y)] if s.chance(0.5) else [(-base_len / 4, -y), (base_len / 4, -y), (base_len / 4, y), (-base_len / 4, y)]
        angle = 90
    for i, spot in enumerate(spots):
        body = part.slot_cut(target=body, face=base.top_face(), length=slot_len, width=slot_w, position=spot, angle=angle,
                             label="adjustment_slot").named(f"slot_{i + 1}")


@template("manifold_block", level=3, category="manifold")
def manifold_block(s: Sampler, part) -> None:
    """A fluid manifold block: a main gallery with ported ends and tapped and counterbored side ports."""
    length = s.param("length", 60, 120, "length")
    width = s.param("width", 40, 70, "width")
    height = s.param("height", 35, 60, "height")
    block = part.box(length=length, width=width, height=height, label=s.choice(["mounting_block", "stock_block"])).named("block")
    body = block
    if s.chance(0.7):
        body = part.chamfer(target=block, edges=block.edges(s.choice(["|Z", ">Z", "|X"])),
                            distance=s.param("edge_chamfer", 0.8, 2.5, "offset", 0.1)).named("edge_break")
    gallery_d = s.param("gallery_diameter", 8, 13, "diameter")
    inlet = s.choice(["<X", ">X"])
    outlet = ">X" if inlet == "<X" else "<X"
    body = part.counterbore(target=body, face=block.faces(inlet), diameter=gallery_d,
                            cbore_diameter=gallery_d + s.param("port_seat_step", 3, 7, "clearance"),
                            cbore_depth=s.param("port_seat_depth", 2, 6, "depth"), label="counterbored_hole",
                            role="primary_feature").named("gallery")
    end_d, end_pitch = thread_param(s, "end_port", 4, 6)
    body = part.threaded_hole(target=body, face=block.faces(outlet), diameter=gallery_d + end_d, pitch=end_pitch,
                              depth=length * 0.15).named("outlet_port")
    tap_d, tap_pitch = thread_param(s, "gauge_port", 4, 7)
    top_spots: list[Point2] = [(length / 4, 0)] if s.chance(0.4) else [(-length / 4, 0), (length / 4, 0)]
    for i, spot in enumerate(top_spots):
        body = part.threaded_hole(target=body, face=block.top_face(), diameter=tap_d, pitch=tap_pitch,
                                  depth=height / 2 + gallery_d * 0.25, position=spot).named(f"gauge_port_{i + 1}")
    port_d = s.param("side_port_diameter", 4, 7, "diameter")
    cb_d = port_d + s.param("side_seat_step", 3, 6, "clearance")
    sides = s.choice([[">Y"], ["<Y"], [">Y", "<Y"]])
    for i, side in enumerate(sides):
        body = part.counterbore(target=body, face=block.faces(side), diameter=port_d, cbore_diameter=cb_d,
                                cbore_depth=s.param(f"side_seat_depth_{i + 1}", 2, 5, "depth"), depth=width / 2,
                                position=(0, 0)).named(f"side_port_{i + 1}")
    margin = s.param("mount_margin", 6, 9, "offset")
    mount = s.choice(["through", "tapped", "counterbored"])
    corners: list[Point2] = [(sx * (length / 2 - margin), sy * (width / 2 - margin)) for sx, sy in [(-1, -1), (1, -1), (1, 1), (-1, 1)]]
    if mount == "through":
        part.hole_grid(target=body, face=block.top_face(), diameter=s.param("mount_hole_diameter", 4, 7, "diameter"),
                       columns=2, rows=2, column_spacing=length - margin * 2, row_spacing=width - margin * 2,
                       label="bolt_grid").named("mount_holes")
    elif mount == "tapped":
        mount_d, mount_pitch = thread_param(s, "mount", 4, 7)
        for i, spot in enumerate(corners):
            body = part.threaded_hole(target=body, face=block.bottom_face(), diameter=mount_d, pitch=mount_pitch,
                                      depth=height * 0.3, position=spot).named(f"mount_tap_{i + 1}")
    else:
        mount_d = s.param("mount_hole_diameter", 3.5, 5.5, "diameter")
        for i, spot in enumerate(corners):
            body = part.counterbore(target=body, face=block.top_face(), diameter=mount_d, cbore_diameter=mount_d * 1.7,
                                    cbore_depth=height * 0.15, position=spot).named(f"mount_cbore_{i + 1}")
