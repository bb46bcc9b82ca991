"""Families of blocks, housings and manifolds machined from stock (levels 1-3).

The swept, lofted and shelled families (levels 3-4) are in :mod:`cadforge.templates.families_housings_swept`;
the two modules register in this order (module name order), keeping the template registry's order.

Programs are written in the FllumaOne dialect (see :mod:`cadforge.templates.families_plates`): calls
carry parameter references only, every dependent dimension is a declared derived parameter.
Side-face features use the face workplane of :mod:`cadforge.cad.ops_feature`: on a side face the
position's y is the global height Z (the workplane's origin is the global origin projected onto the
face). A ``box`` is centred on the origin in Z too (:mod:`cadforge.cad.ops_primitive`), so a bore at
mid-height of a block sits at the default position ``[0, 0]``; a ``plate`` stands on z = 0.
"""

from __future__ import annotations

from cadforge.cad.expressions import Expr, Name
from cadforge.cad.handles import Handle
from cadforge.cad.part import Part
from cadforge.templates import Sampler, template
from cadforge.templates.placement import Coord, Point2, corner_points, given, row_offsets, signed
from cadforge.templates.threads import thread_param


# level 1 --------------------------------------------------------------------------------------
@template("block_stock", level=1, category="stock")
def block_stock(s: Sampler, part: Part) -> None:
    """A block of stock: a box with one chamfered or rounded edge set, or a polygonal bar with a chamfered end."""
    kind = s.choice(["chamfered", "rounded", "prism"])
    if kind == "prism":
        axis = s.choice(["Z", "X", "Y"])
        turned = given(axis=axis if axis != "Z" else None)
        bar = part.prism(name="bar", sides=s.choice([5, 6, 6, 8]), diameter=s.param("across_corners", 16, 90, "across_corners"),
                         height=s.param("length", 20, 160, "overall_length"), **turned,
                         semantic_type=s.choice(["polygonal_prism", "hex_bar"]))
        part.chamfer(name="end_chamfer", target=bar.edges(f">{axis}"), distance=s.param("end_chamfer", 0.5, 3, "chamfer_distance", 0.1),
                     semantic_type="end_chamfer")
        return
    length = s.param("length", 20, 140, "overall_length")
    width = s.param("width", 15, 90, "overall_width")
    height = s.param("height", 10, 70, "overall_height")
    block = part.box(name="block", length=length, width=width, height=height,
                     semantic_type=s.choice(["stock_block", "base_block", "mounting_block"]))
    edges = block.edges(s.choice(["|Z", ">Z", "|X", "<Z", "|Y"]))
    if kind == "chamfered":
        part.chamfer(name="broken_edges", target=edges, distance=s.param("chamfer", 0.5, 4, "chamfer_distance", 0.1),
                     semantic_type=s.choice(["edge_chamfer", "lead_in_chamfer"]))
    else:
        part.fillet(name="rounded_edges", target=edges, radius=s.param("edge_radius", 0.5, 4, "fillet_radius", 0.1),
                    semantic_type=s.choice(["edge_fillet", "corner_round", "blend_fillet"]))


# level 2 --------------------------------------------------------------------------------------
@template("drilled_block", level=2, category="block")
def drilled_block(s: Sampler, part: Part) -> None:
    """A rectangular block drilled with one to four holes, an optional cross hole and chamfers."""
    length = s.param("length", 50, 120, "overall_length")
    width = s.param("width", 40, 80, "overall_width")
    height = s.param("height", 15, 50, "overall_height")
    body = part.box(name="block", length=length, width=width, height=height, semantic_type=s.choice(["stock_block", "mounting_block"]))
    chamfer_where = s.choice(["outer", "holes", "both"])
    if chamfer_where in ("outer", "both"):
        body = part.chamfer(name="edge_break", target=body.edges(s.choice(["|Z", ">Z"])),
                            distance=s.param("edge_chamfer", 0.5, 2.0, "chamfer_distance", 0.1), semantic_type="edge_chamfer")
    count = s.integer(1, 4)
    through = s.chance(0.6)
    depth: Coord | str = "through" if through else s.param("hole_depth", 6, 13, "hole_depth")
    label = s.choice(["through_hole" if through else "blind_hole", "mounting_hole"])
    if count == 1:
        blind = given(depth=None if through else depth)
        body = part.hole(name="hole", target=body.top_face(), diameter=s.param("hole_diameter", 4, 9, "hole_diameter"), **blind,
                         semantic_type=label)
    else:
        margin = s.param("edge_margin", 8, 12, "edge_margin")
        dx = s.derived("hole_offset_x", length / 2 - margin, "hole_offset")
        dy = s.derived("hole_offset_y", width / 2 - margin, "hole_offset") if count > 2 else 0
        layouts: dict[int, list[Point2]] = {2: [[-dx, 0], [dx, 0]], 3: [[-dx, -dy], [dx, -dy], [0, dy]], 4: corner_points(dx, dy)}
        spots = layouts[count]
        body = part.hole_pattern(name="holes", target=body.top_face(), radius=s.param("hole_radius", 2, 4.5, "hole_radius", 0.1),
                                 depth=depth, positions=spots, semantic_type=label)
    if count in (2, 4) and s.chance(0.5):
        face = body.back_face() if s.chance(0.5) else body.front_face()
        body = part.hole(name="cross_hole", target=face, diameter=s.param("cross_hole_diameter", 3, 6, "hole_diameter"),
                         semantic_type="cross_hole")
    if chamfer_where in ("holes", "both"):
        part.chamfer(name="hole_chamfers", target=body.edges("%CIRCLE"),
                     distance=s.param("hole_chamfer", 0.3, 1.2, "chamfer_distance", 0.1),
                     semantic_type="lead_in_chamfer")


@template("spacer_block", level=2, category="spacer")
def spacer_block(s: Sampler, part: Part) -> None:
    """A rectangular spacer block with a grid of clearance holes and broken corners."""
    length = s.param("length", 60, 140, "overall_length")
    width = s.param("width", 45, 90, "overall_width")
    height = s.param("thickness", 6, 30, "thickness")
    body = part.box(name="spacer", length=length, width=width, height=height, semantic_type=s.choice(["stock_block", "spacer_body"]))
    corner = s.choice(["fillet", "chamfer", "none"])
    if corner == "fillet":
        body = part.fillet(name="rounded", target=body.edges("|Z"), radius=s.param("corner_radius", 1.5, 5, "corner_radius"),
                           semantic_type="corner_round")
    elif corner == "chamfer":
        body = part.chamfer(name="chamfered", target=body.edges("|Z"), distance=s.param("corner_chamfer", 1, 4, "chamfer_distance"),
                            semantic_type="corner_chamfer")
    margin = s.param("edge_margin", 6, 12, "edge_margin")
    columns, rows = s.choice([(2, 2), (3, 2), (4, 2), (2, 3), (4, 3), (2, 2), (3, 2), (4, 2)])
    xs = row_offsets(s, "hole_offset_x", s.derived("hole_pitch_x", (length - margin * 2) / (columns - 1), "hole_spacing"), columns,
                     "hole_offset")
    ys = row_offsets(s, "hole_offset_y", s.derived("hole_pitch_y", (width - margin * 2) / (rows - 1), "hole_spacing"), rows, "hole_offset")
    top = s.chance(0.6)
    depth: Coord | str = s.derived("hole_depth", height * 0.6, "hole_depth") if s.chance(0.3) else "through"
    body = part.hole_pattern(name="holes", target=body.top_face() if top else body.bottom_face(),
                             radius=s.param("hole_radius", 1.5, 3.25, "hole_radius", 0.05), depth=depth,
                             positions=[[x, y] for y in ys for x in xs], semantic_type=s.choice(["clearance_hole", "mounting_hole"]))
    if corner == "none" and s.chance(0.6):
        part.chamfer(name="top_chamfer", target=body.edges(">Z"), distance=s.param("edge_chamfer", 0.3, 1.0, "chamfer_distance", 0.1),
                     semantic_type="edge_chamfer")


@template("pocketed_block", level=2, category="block")
def pocketed_block(s: Sampler, part: Part) -> None:
    """A block with rounded corners and a rectangular pocket, optionally drilled through the floor."""
    length = s.param("length", 50, 130, "overall_length")
    width = s.param("width", 35, 90, "overall_width")
    height = s.param("height", 15, 50, "overall_height")
    block = part.box(name="block", length=length, width=width, height=height, semantic_type=s.choice(["base_block", "mounting_block"]))
    body = part.fillet(name="rounded", target=block.edges("|Z"), radius=s.param("corner_radius", 2, 8, "corner_radius"),
                       semantic_type=s.choice(["corner_round", "edge_fillet"]))
    wall = s.param("pocket_wall", 5, 12, "wall_thickness")
    depth = s.param("pocket_depth", 4, 12, "pocket_depth")
    corner = given(corner_radius=s.param("pocket_corner_radius", 1, 5, "corner_radius") if s.chance(0.6) else None)
    body = part.rectangular_pocket(name="pocket", target=body.top_face(),
                                   length=s.derived("pocket_length", length - wall * 2, "pocket_length"),
                                   width=s.derived("pocket_width", width - wall * 2, "pocket_width"), depth=depth, **corner,
                                   semantic_type=s.choice(["pocket", "recess"]))
    if s.chance(0.5):
        part.hole(name="drain_hole", target=body.bottom_face(), diameter=s.param("drain_diameter", 4, 10, "hole_diameter"),
                  semantic_type=s.choice(["through_hole", "drain_hole"]))


# level 3 --------------------------------------------------------------------------------------
def _trim_envelope(s: Sampler, part: Part, kind: str, length: Name, width: Name, height: Name,
                   hole_r: Name) -> tuple[Handle, Name, Expr]:
    """The solid a mounting block is intersected with, the hole offset x it leaves and the row offset y (an expression,
    declared as ``hole_offset_y`` by the layouts that use it)."""
    if kind == "rounded_ends":
        trim = s.param("end_trim", 2, 9, "end_trim")
        # a disc extruded both ways from the block's mid-plane (a box is centred on z = 0)
        disc = part.sketch_circle(name="envelope_outline", radius=s.derived("envelope_radius", length / 2 - trim, "envelope_radius"),
                                  semantic_type="envelope_profile")
        envelope = part.extrude(name="end_envelope", profile=disc, height=s.derived("envelope_height", height * 1.2, "envelope_height"),
                                direction="both", semantic_type="trim_tool")
        end_wall = s.param("end_wall", 3, 7, "wall_thickness")
        hole_x = s.derived("hole_offset_x", length / 2 - trim - hole_r * 2 - end_wall - width * 0.1, "hole_offset")
        return envelope, hole_x, width * 0.2
    if kind == "crowned":
        crown_r = s.param("crown_radius", 50, 90, "crown_radius")
        lift = s.param("crown_flat", 0.2, 1.0, "crown_offset", 0.05)
        envelope = part.cylinder(name="crown_envelope", radius=crown_r, height=s.derived("crown_length", length * 1.2, "envelope_length"),
                                 axis="X", semantic_type="trim_tool")
        envelope = part.translate(name="envelope_place", target=envelope,
                                  offset=[-s.derived("crown_start_x", length * 0.6, "tool_offset"), 0,
                                          s.derived("crown_axis_z", height / 2 + lift - crown_r, "tool_offset")],
                                          semantic_type="tool_placement")
        end_margin = s.param("end_margin", 8, 14, "edge_margin")
        return envelope, s.derived("hole_offset_x", length / 2 - end_margin - hole_r, "hole_offset"), width * 0.225
    draft = s.param("draft_inset", 2.5, 6, "draft_inset")
    reach = s.derived("envelope_reach", height * 0.6, "plane_offset")  # the block is centred on z = 0
    base_plane = part.workplane(name="envelope_base_plane", plane="XY", offset=-reach, semantic_type="envelope_plane")
    top_plane = part.workplane(name="envelope_top_plane", plane="XY", offset=reach, semantic_type="envelope_plane")
    top_len = s.derived("envelope_top_length", length - draft * 2, "envelope_length")
    top_w = s.derived("envelope_top_width", width - draft * 2, "envelope_width")
    if s.chance(0.5):
        base = part.sketch_rectangle(name="envelope_base", plane=base_plane, width=length, height=width, semantic_type="envelope_profile")
        top = part.sketch_rectangle(name="envelope_top", plane=top_plane, width=top_len, height=top_w, semantic_type="envelope_profile")
    else:
        base = part.sketch_rounded_rectangle(name="envelope_base", plane=base_plane, width=length, height=width, corner_radius=draft,
                                             semantic_type="envelope_profile")
        top = part.sketch_rounded_rectangle(name="envelope_top", plane=top_plane, width=top_len, height=top_w,
                                            corner_radius=s.derived("envelope_top_corner", draft * 0.5, "corner_radius"),
                                            semantic_type="envelope_profile")
    envelope = part.loft(name="envelope", profiles=[base, top], ruled=True, semantic_type="trim_tool")
    end_wall = s.param("end_wall", 3, 7, "wall_thickness")
    hole_x = s.derived("hole_offset_x", length / 2 - draft - hole_r * 2 - end_wall, "hole_offset")
    return envelope, hole_x, (width / 2 - draft) * 0.5


def _cross_bore(s: Sampler, part: Part, stock: Handle) -> Handle:
    """A plain or counterbored bore across the block's middle (through its +Y or -Y face)."""
    face = stock.back_face() if s.chance(0.5) else stock.front_face()
    bore_d = s.param("cross_bore_diameter", 5, 9, "bore_diameter")
    if s.chance(0.5):
        return part.hole(name="cross_bore", target=face, diameter=bore_d, semantic_type="cross_bore")
    seat_d = s.derived("cross_bore_seat_diameter", bore_d + 2.5, "counterbore_diameter")
    return part.counterbore(name="cross_bore", target=face, diameter=bore_d, cbore_diameter=seat_d,
                            cbore_depth=s.param("bore_seat_depth", 1.5, 4, "counterbore_depth"), semantic_type="counterbored_bore")


def _row(s: Sampler, row_expr: Expr) -> Name:
    """The mounting holes' row offset ``hole_offset_y``, declared on first use."""
    return s.params["hole_offset_y"] if "hole_offset_y" in s.params else s.derived("hole_offset_y", row_expr, "hole_offset")


@template("intersected_mounting_block", level=3, category="block")
def intersected_mounting_block(s: Sampler, part: Part) -> None:
    """A mounting block trimmed by intersecting it with a cylinder or a lofted envelope, then drilled."""
    kind = s.choice(["rounded_ends", "crowned", "lofted"])
    length = s.param("length", 80, 140, "overall_length")
    width = s.param("width", 25, 42, "overall_width") if kind == "rounded_ends" else s.param("width", 36, 60, "overall_width")
    height = s.param("height", 24, 45, "overall_height")
    stock = part.box(name="block", length=length, width=width, height=height, semantic_type="mounting_block")
    if kind == "crowned" and s.chance(0.6):
        stock = part.fillet(name="rounded_block", target=stock.edges("|Z"), radius=s.param("corner_radius", 2, 6, "corner_radius"),
                            semantic_type="corner_round")
    if s.chance(0.5):
        stock = part.chamfer(name="broken_block", target=stock.edges(s.choice(["<Z", "|X"])),
                             distance=s.param("edge_chamfer", 0.8, 2.5, "chamfer_distance", 0.1), semantic_type="edge_chamfer")
    hole_r = s.param("hole_radius", 2, 3.5, "hole_radius", 0.1)
    envelope, hole_x, row_expr = _trim_envelope(s, part, kind, length, width, height, hole_r)
    cross = kind == "crowned" or s.chance(0.5)
    if cross:  # drilled before the trim: the lofted envelope slopes the block's sides
        stock = _cross_bore(s, part, stock)
    body = part.boolean_intersect(name="trimmed", target=stock, tool=envelope,
                                  semantic_type=s.choice(["intersected_body", "trimmed_block"]))
    style = s.choice(["pair", "grid", "counterbored"])
    columns = 2
    if style == "pair" or kind == "crowned" and style == "counterbored":
        body = part.hole_pattern(name="mount_holes", target=body.bottom_face(), radius=hole_r, depth="through",
                                 positions=[[-hole_x, 0], [hole_x, 0]], semantic_type="mounting_hole")
    elif style == "grid":
        columns = 2 if cross else s.choice([2, 3])
        xs: list[Coord] = [-hole_x, hole_x] if columns == 2 else [-hole_x, 0, hole_x]
        body = part.hole_pattern(name="mount_holes", target=body.bottom_face(), radius=hole_r, depth="through",
                                 positions=[[x, y] for y in (-_row(s, row_expr), _row(s, row_expr)) for x in xs],
                                 semantic_type="mounting_hole")
    else:
        cb_d = s.param("cbore_diameter", 8, 11, "counterbore_diameter")
        hole_d = s.derived("hole_diameter", hole_r * 2, "hole_diameter")
        cb_depth = s.derived("cbore_depth", height * 0.25, "counterbore_depth")
        spots: list[Point2] = [[-hole_x, 0], [hole_x, 0]] if s.chance(0.5) else corner_points(hole_x, _row(s, row_expr))
        for i, spot in enumerate(spots):
            body = part.counterbore(name=f"mount_cbore_{i + 1}", target=body.top_face(), diameter=hole_d, cbore_diameter=cb_d,
                                    cbore_depth=cb_depth, position=spot, semantic_type="counterbored_hole")
    if not (style == "grid" and columns == 3) and s.chance(0.6):
        body = part.rectangular_pocket(name="relief_pocket", target=body.bottom_face(),
                                       length=s.derived("relief_length", (hole_x - hole_r * 2) * 2, "pocket_length"),
                                       width=s.derived("relief_width", width * 0.3, "pocket_width"),
                                       depth=s.derived("relief_depth", height * 0.12, "pocket_depth"),
                                       semantic_type=s.choice(["relief_pocket", "recess"]))
    if not cross:
        tap_d, pitch = thread_param(s, "tap", 4, 7)
        depth = s.derived("top_tap_depth", height * 0.4, "thread_depth")
        x = s.derived("top_tap_offset_x", hole_x * 0.4, "thread_offset")
        y = s.derived("top_tap_offset_y", row_expr * 0.5, "thread_offset")
        for i, sign in enumerate((-1, 1)):  # a diagonal pair
            body = part.threaded_hole_on_face(name=f"top_tap_{i + 1}", target=body.top_face(), major_diameter=tap_d, pitch=pitch,
                                              depth=depth, offset=[signed(x, sign), signed(y, sign)], semantic_type="threaded_hole")
    elif kind == "crowned" and s.chance(0.7):
        tap_d, pitch = thread_param(s, "tap", 4, 7)
        depth = s.derived("end_tap_depth", s.params["end_margin"] * 0.6, "thread_depth")
        for i, side in enumerate(s.choice([["right"], ["left"], ["right", "left"]])):
            face = body.right_face() if side == "right" else body.left_face()
            body = part.threaded_hole_on_face(name=f"end_tap_{i + 1}", target=face, major_diameter=tap_d, pitch=pitch, depth=depth,
                                              semantic_type="threaded_hole")


@template("pillow_block", level=3, category="housing")
def pillow_block(s: Sampler, part: Part) -> None:
    """A pillow block: a slotted base carrying a bored pedestal (an arched profile extruded along the shaft, which runs along Y)."""
    base_len = s.param("base_length", 45, 90, "overall_length")
    ear = s.param("ear_width", 16, 26, "ear_width")
    radius = s.param("housing_radius", 12, 28, "housing_radius")
    base_w = s.derived("base_width", radius * 2 + ear * 2, "overall_width")
    t = s.param("base_thickness", 8, 16, "thickness")
    stand = s.param("neck_height", 2, 14, "neck_height")
    housing_len = s.param("housing_length", 25, 42, "housing_length")
    wall = s.param("housing_wall", 3, 8, "wall_thickness")
    centre_z = s.derived("shaft_height", t / 2 + stand + radius, "shaft_height")  # above the base's mid-plane (a box is centred)
    body = part.box(name="base", length=base_w, width=base_len, height=t, semantic_type="base_block")
    edge = s.param("base_edge_break", 1.5, 5, "edge_break")
    if s.chance(0.7):
        body = part.chamfer(name="base_chamfer", target=body.edges("|Z"), distance=edge, semantic_type="corner_chamfer")
    else:
        body = part.fillet(name="base_round", target=body.edges("|Z"), radius=edge, semantic_type="corner_round")
    body = _pillow_slots(s, part, body, base_len, ear, radius)
    # the pedestal: a rectangle up to the shaft axis capped by a half circle of the housing radius, in the XZ plane
    outline = part.sketch_arc_profile(name="pedestal_profile", plane="XZ", width=s.derived("housing_width", radius * 2, "housing_width"),
                                      height=centre_z, arc_height=radius, semantic_type="pedestal_profile")
    pedestal = part.extrude(name="pedestal", profile=outline, height=housing_len, direction="both", semantic_type="housing_pedestal")
    if s.chance(0.5):  # the pedestal on the base, then a bore tool through it
        body = part.boolean_join(name="with_housing", target=body, tool=pedestal, semantic_type="joined_housing")
        tool = part.cylinder(name="bore_tool", radius=s.derived("bore_radius", radius - wall, "bore_radius"),
                             height=s.derived("bore_length", housing_len * 1.2, "bore_length"), axis="Y", semantic_type="bore_tool")
        tool = part.translate(name="bore_tool_place", target=tool,
                              offset=[0, -s.derived("bore_start_y", housing_len * 0.6, "tool_offset"), centre_z],
                              semantic_type="tool_placement")
        part.boolean_cut(name="bore", target=body, tool=tool, semantic_type="bore")
        return
    face = pedestal.back_face() if s.chance(0.5) else pedestal.front_face()
    spot: Point2 = [0, centre_z]
    bore_d = s.derived("bore_diameter", (radius - wall) * 2, "bore_diameter")
    if s.chance(0.5):
        pedestal = part.hole(name="bore", target=face, diameter=bore_d, position=spot, semantic_type="bore")
    else:
        pedestal = part.counterbore(name="bore", target=face, diameter=bore_d,
                                    cbore_diameter=s.derived("bore_seat_diameter", (radius - wall * 0.5) * 2, "counterbore_diameter"),
                                    cbore_depth=s.derived("bore_seat_depth", housing_len * 0.2, "counterbore_depth"), position=spot,
                                    semantic_type="bearing_seat")
    part.boolean_join(name="with_housing", target=body, tool=pedestal, semantic_type="joined_housing")


def _pillow_slots(s: Sampler, part: Part, body: Handle, base_len: Name, ear: Name, radius: Name) -> Handle:
    """Mounting slots across the base's ears (along X, either side of the pedestal): a diagonal pair, or one at each corner."""
    slot_w = s.param("slot_width", 5, 8, "slot_width")
    slot_len = s.derived("slot_length", ear - slot_w - 6, "slot_length")
    x = s.derived("slot_offset_x", radius + ear / 2, "slot_offset")
    y = s.derived("slot_offset_y", base_len / 4, "slot_offset")
    spots = corner_points(x, y, [(-1, -1), (1, 1)] if s.chance(0.5) else [(-1, -1), (1, -1), (1, 1), (-1, 1)])
    for i, spot in enumerate(spots):
        body = part.slot_cut(name=f"slot_{i + 1}", target=body.top_face(), length=slot_len, width=slot_w, position=spot,
                             semantic_type="adjustment_slot")
    return body


@template("manifold_block", level=3, category="manifold")
def manifold_block(s: Sampler, part: Part) -> None:
    """A fluid manifold block: a main gallery with ported ends and tapped and counterbored side ports."""
    length = s.param("length", 60, 120, "overall_length")
    width = s.param("width", 40, 70, "overall_width")
    height = s.param("height", 35, 60, "overall_height")
    body = part.box(name="block", length=length, width=width, height=height, semantic_type=s.choice(["manifold_body", "stock_block"]))
    if s.chance(0.7):
        body = part.chamfer(name="edge_break", target=body.edges(s.choice(["|Z", ">Z", "|X"])),
                            distance=s.param("edge_chamfer", 0.8, 2.5, "chamfer_distance", 0.1), semantic_type="edge_chamfer")
    gallery_d = s.param("gallery_diameter", 8, 13, "bore_diameter")
    inlet = s.choice(["left", "right"])
    ends = {"left": body.left_face, "right": body.right_face}
    body = part.counterbore(name="gallery", target=ends[inlet](), diameter=gallery_d,
                            cbore_diameter=s.derived("gallery_seat_diameter",
                                                     gallery_d + s.param("port_seat_step", 3, 7, "counterbore_step"),
                                                     "counterbore_diameter"),
                            cbore_depth=s.param("port_seat_depth", 2, 6, "counterbore_depth"), semantic_type="gallery_bore")
    end_d, end_pitch = thread_param(s, "end_port", 4, 6)
    outlet = body.right_face() if inlet == "left" else body.left_face()
    body = part.threaded_hole_on_face(name="outlet_port", target=outlet,
                                      major_diameter=s.derived("outlet_diameter", gallery_d + end_d, "thread_major_diameter"),
                                      pitch=end_pitch, depth=s.derived("outlet_depth", length * 0.15, "thread_depth"),
                                      semantic_type="threaded_port")
    tap_d, tap_pitch = thread_param(s, "gauge_port", 4, 7)
    gauge_x = s.derived("gauge_port_offset", length / 4, "port_offset")
    gauge_depth = s.derived("gauge_port_depth", height / 2 + gallery_d * 0.25, "thread_depth")
    spots: list[Point2] = [[gauge_x, 0]] if s.chance(0.4) else [[-gauge_x, 0], [gauge_x, 0]]
    for i, spot in enumerate(spots):
        body = part.threaded_hole_on_face(name=f"gauge_port_{i + 1}", target=body.top_face(), major_diameter=tap_d, pitch=tap_pitch,
                                          depth=gauge_depth, offset=spot, semantic_type="threaded_port")
    port_d = s.param("side_port_diameter", 4, 7, "port_diameter")
    cb_d = s.derived("side_seat_diameter", port_d + s.param("side_seat_step", 3, 6, "counterbore_step"), "counterbore_diameter")
    port_depth = s.derived("side_port_depth", width / 2, "port_depth")
    for i, side in enumerate(s.choice([["back"], ["front"], ["back", "front"]])):
        body = part.counterbore(name=f"side_port_{i + 1}", target=body.back_face() if side == "back" else body.front_face(),
                                diameter=port_d,
                                cbore_diameter=cb_d, cbore_depth=s.param(f"side_seat_depth_{i + 1}", 2, 5, "counterbore_depth"),
                                depth=port_depth, semantic_type="side_port")
    _manifold_mounts(s, part, body, length, width, height)


def _manifold_mounts(s: Sampler, part: Part, body: Handle, length: Name, width: Name, height: Name) -> None:
    """Four mounting holes near the corners: through the top, tapped from below, or counterbored from the top."""
    margin = s.param("mount_margin", 6, 9, "edge_margin")
    corners = corner_points(s.derived("mount_offset_x", length / 2 - margin, "hole_offset"),
                            s.derived("mount_offset_y", width / 2 - margin, "hole_offset"), [(-1, -1), (1, -1), (1, 1), (-1, 1)])
    mount = s.choice(["through", "tapped", "counterbored"])
    if mount == "through":
        part.hole_pattern(name="mount_holes", target=body.top_face(), radius=s.param("mount_hole_radius", 2, 3.5, "hole_radius", 0.1),
                          depth="through", positions=corners, semantic_type="mounting_hole")
    elif mount == "tapped":
        mount_d, mount_pitch = thread_param(s, "mount", 4, 7)
        depth = s.derived("mount_tap_depth", height * 0.3, "thread_depth")
        for i, spot in enumerate(corners):
            body = part.threaded_hole_on_face(name=f"mount_tap_{i + 1}", target=body.bottom_face(), major_diameter=mount_d,
                                              pitch=mount_pitch,
                                              depth=depth, offset=spot, semantic_type="threaded_hole")
    else:
        mount_d = s.param("mount_hole_diameter", 3.5, 5.5, "hole_diameter")
        cb_d = s.derived("mount_cbore_diameter", mount_d * 1.7, "counterbore_diameter")
        cb_depth = s.derived("mount_cbore_depth", height * 0.15, "counterbore_depth")
        for i, spot in enumerate(corners):
            body = part.counterbore(name=f"mount_cbore_{i + 1}", target=body.top_face(), diameter=mount_d, cbore_diameter=cb_d,
                                    cbore_depth=cb_depth, position=spot, semantic_type="counterbored_hole")
