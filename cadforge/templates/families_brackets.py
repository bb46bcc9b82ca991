"""Bracket-like families of levels 2-4: gussets, motor, U, Z and mirrored brackets, hinge leaves,
clamp bars and mounting rails.

Every dependent dimension is an expression of declared parameters, and parameter ranges are chosen
so that any combination inside them keeps walls, webs and margins positive.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from cadforge.cad.handles import Handle
from cadforge.templates import Sampler, template
from cadforge.templates.placement import CORNERS, Coord, Point2, scaled


@template("gusset_plate", level=2, category="bracket")
def gusset_plate(s: Sampler, part) -> None:
    """A triangular gusset plate (optionally with clipped tips) drilled along both legs."""
    a = s.param("leg_a", 60, 140, "length")
    b = s.param("leg_b", 60, 140, "length")
    t = s.param("thickness", 3, 10, "thickness")
    if s.chance(0.6):
        c1 = s.param("tip_flat_a", 4, 10, "length")
        c2 = s.param("tip_flat_b", 4, 10, "length")
        points = [(0, 0), (a, 0), (a, c1), (c2, b), (0, b)]
    else:
        points = [(0, 0), (a, 0), (0, b)]
    profile = part.sketch_polyline(plane="XY", points=points,
                                   label=s.choice(["polyline_profile", "irregular_profile"])).named("gusset_profile")
    gusset = part.extrude(sketch=profile, distance=t, label=s.choice(["extruded_plate", "extruded_profile_body"])).named("gusset")
    body = gusset
    dress = s.choice(["none", "chamfer", "fillet"])
    if dress == "chamfer":
        body = part.chamfer(target=gusset, edges=gusset.edges("|Z"),
                            distance=s.param("corner_chamfer", 0.5, 2, "offset", 0.1), label="edge_chamfer").named("dressed")
    elif dress == "fillet":
        body = part.fillet(target=gusset, edges=gusset.edges("|Z"),
                           radius=s.param("corner_radius", 0.8, 1.8, "radius", 0.1), label="corner_round").named("dressed")
    inset = s.param("hole_inset", 6, 10, "offset")
    hole_d = s.param("hole_diameter", 3.5, 6.5, "diameter")
    face = gusset.top_face()  # bounding-box centre (a/2, b/2)
    count = s.integer(2, 3)
    centre_f, spacing_f = (0.425, 0.25) if count == 2 else (0.45, 0.17)
    rows: list[tuple[str, dict[str, Any]]]
    rows = [("leg_a_holes", dict(spacing=scaled(a, spacing_f), position=(scaled(a, centre_f - 0.5), inset - b / 2))),
            ("leg_b_holes", dict(spacing=scaled(b, spacing_f), position=(inset - a / 2, scaled(b, centre_f - 0.5)), angle=90))]
    if s.chance(0.5):
        rows.reverse()
    for name, row in rows:
        body = part.hole_pattern(target=body, face=face, diameter=hole_d, count=count,
                                 label=s.choice(["hole_row", "hole_row", "vent_holes"]), **row).named(name)
    if s.chance(0.5):
        part.hole(target=body, face=face, diameter=s.param("lightening_diameter", 8, 13, "diameter"),
                  position=(scaled(a, -0.1), scaled(b, -0.1)), label="through_hole").named("lightening_hole")


@template("motor_bracket", level=3, category="bracket")
def motor_bracket(s: Sampler, part) -> None:
    """A stepper-motor mount: a flat plate or an angle bracket with a pilot cutout and counterbored bolt square."""
    spacing = s.param("bolt_spacing", 28, 48, "spacing")
    pilot_d = s.param("pilot_diameter", 16, 26, "diameter")
    t = s.param("thickness", 4, 10, "thickness")
    screw_d = s.param("screw_diameter", 3, 5.5, "diameter")
    cbore_d = s.param("cbore_diameter", 6.5, 9, "diameter")
    cbore_depth = s.param("cbore_depth", 1.5, 3, "depth", 0.1)
    angle = s.chance(0.65)
    gussets = angle and s.chance(0.45)
    edge = s.param("edge_margin", 10 if gussets else 7, 14, "offset")
    size = s.derived("plate_width", spacing + edge * 2, "width")
    if angle:
        depth = s.param("foot_depth", 30, 70, "length")
        foot = part.plate(length=size, width=depth, thickness=t, label="base_plate").named("foot")
        upright = part.box(length=size, width=t, height=t + size, origin=(0, depth / 2 - t / 2, 0),
                           label=s.choice(["mounting_block", "base_block"])).named("upright")
        body = part.join(target=foot, tool=upright, label=s.choice(["joined_body", "merged_feature"])).named("angle")
        if s.chance(0.6):
            body = part.fillet(target=body, edges=body.edges("|X"), radius=s.param("bend_radius", 0.5, 1.8, "radius", 0.1),
                               label=s.choice(["blend_fillet", "edge_fillet"])).named("bends")
        motor_face = upright.faces("<Y")  # bounding-box centre (0, depth/2 - t, (t + size)/2)
        centre: Point2 = (0, t / 2)
    else:
        ear = s.param("ear_length", 12, 20, "length")
        plate = part.plate(length=size + ear * 2, width=size, thickness=t,
                           label=s.choice(["mounting_plate", "base_plate"])).named("plate")
        body = plate
        if s.chance(0.6):
            body = part.fillet(target=plate, edges=plate.edges("|Z"), radius=s.param("corner_radius", 2, 6, "radius"),
                               label="corner_round").named("rounded")
        motor_face = plate.top_face()
        centre = (0, 0)
    plane = part.sketch_on_face(face=motor_face).named("motor_plane")
    pilot = part.sketch_circle(plane=plane, radius=pilot_d / 2, center=centre).named("pilot_profile")
    body = part.face_extrude_cut(target=body, sketch=pilot, label=s.choice(["face_cutout", "service_opening"])).named("pilot")
    for i, (sx, sy) in enumerate(CORNERS):
        body = part.counterbore(target=body, face=motor_face, diameter=screw_d, cbore_diameter=cbore_d,
                                cbore_depth=cbore_depth,
                                position=(scaled(spacing / 2, sx), centre[1] + scaled(spacing / 2, sy))).named(f"motor_screw_{i + 1}")
    mount_d = s.param("mount_hole_diameter", 4, 6, "diameter")
    slots = s.chance(0.5)
    if angle:
        foot_margin = s.param("foot_hole_margin", 11 if gussets else 6, 14, "offset")
        if gussets:
            rib_t = s.param("gusset_thickness", 2.5, 4.5, "thickness", 0.1)
            g = s.param("gusset_size", 10, 20, "length")
            y0 = depth / 2 - t
            for i, sx in enumerate((1, -1)):
                wp = part.workplane(plane="YZ", offset=scaled(size / 2 - rib_t / 2, sx)).named(f"gusset_plane_{i + 1}")
                web = part.sketch_polyline(plane=wp, points=[(y0, t), (y0 - g, t), (y0, t + g)],
                                           label="polyline_profile").named(f"gusset_profile_{i + 1}")
                body = part.rib(target=body, sketch=web, thickness=rib_t,
                                label=s.choice(["gusset_web", "stiffening_rib"])).named(f"gusset_{i + 1}")
        row = dict(target=body, face=foot.top_face(), position=(0, -t / 2))
        if slots:
            slot_len = s.param("slot_length", 4, 10, "length")
            for i, sx in enumerate((1, -1)):
                body = part.slot_cut(target=body, face=foot.top_face(), length=slot_len, width=mount_d,
                                     position=(scaled(size / 2 - foot_margin, sx), -t / 2), angle=90,
                                     label="adjustment_slot").named(f"foot_slot_{i + 1}")
        else:
            part.hole_pattern(diameter=mount_d, count=2, spacing=size - foot_margin * 2, label="hole_row",
                              **row).named("foot_holes")
    else:
        x = size / 2 + ear / 2
        if slots:
            slot_len = s.param("slot_length", 4, 12, "length")
            per_side = s.integer(1, 2)
            ys = [0] if per_side == 1 else [size / 4, -(size / 4)]
            k = 0
            for sx in (1, -1):
                for y in ys:
                    k += 1
                    body = part.slot_cut(target=body, face=plate.top_face(), length=slot_len, width=mount_d,
                                         position=(scaled(x, sx), y), angle=90, label="adjustment_slot").named(f"ear_slot_{k}")
        else:
            part.hole_grid(target=body, face=plate.top_face(), diameter=mount_d, columns=2, rows=2,
                           column_spacing=size + ear, row_spacing=size / 2, label="bolt_grid").named("ear_holes")


@template("u_bracket", level=3, category="bracket")
def u_bracket(s: Sampler, part) -> None:
    """A U channel or hat-section bracket with a cross pin hole through both arms and base holes."""
    w = s.param("outer_width", 34, 80, "width")
    h = s.param("arm_height", 30, 70, "height")
    t = s.param("thickness", 3, 8, "thickness")
    depth = s.param("depth", 30, 80, "length")
    hat = s.chance(0.4)
    if hat:
        f = s.param("flange_width", 12, 25, "width")
        points = [(-w / 2, 0), (w / 2, 0), (w / 2, h - t), (w / 2 + f, h - t), (w / 2 + f, h), (w / 2 - t, h),
                  (w / 2 - t, t), (-w / 2 + t, t), (-w / 2 + t, h), (-w / 2 - f, h), (-w / 2 - f, h - t), (-w / 2, h - t)]
    else:
        points = [(-w / 2, 0), (w / 2, 0), (w / 2, h), (w / 2 - t, h), (w / 2 - t, t), (-w / 2 + t, t),
                  (-w / 2 + t, h), (-w / 2, h)]
    profile = part.sketch_polyline(plane="XZ", points=points,
                                   label=s.choice(["polyline_profile", "irregular_profile"])).named("channel_profile")
    channel = part.extrude(sketch=profile, distance=depth, direction="both",
                           label=s.choice(["extruded_profile_body", "extruded_solid"])).named("channel")
    body = channel
    if s.chance(0.6):
        body = part.fillet(target=channel, edges=channel.edges("|Y"), radius=s.param("bend_radius", 0.4, 1.4, "radius", 0.1),
                           label=s.choice(["blend_fillet", "edge_fillet"])).named("bends")
    if hat:
        cross_d = s.param("pin_diameter", 5, 9, "diameter")
        cross_pos = (0, t / 2 - h / 2)  # the <X face is the flange end: centre height h - t/2
    else:
        cross_d = s.param("pin_diameter", 5, 14, "diameter")
        cross_pos = (0, t / 2)  # the <X face is the arm: centre height h/2; pin at (h + t)/2
    steps: list[Callable[..., Handle]] = []
    steps.append(lambda b: part.hole(target=b, face=channel.faces("<X"), diameter=cross_d, position=cross_pos,
                                     label=s.choice(["bore", "through_hole"])).named("cross_hole"))
    base_d = s.param("base_hole_diameter", 4, 8, "diameter")
    base = s.choice(["slot", "row", "row", "counterbored"])
    if base == "counterbored":
        extra = s.param("base_cbore_extra", 2.5, 4, "offset", 0.1)

        def counterbores(b):
            for i, sy in enumerate((1, -1)):
                b = part.counterbore(target=b, face=channel.faces("<Z[1]"), diameter=base_d, cbore_diameter=base_d + extra,
                                     cbore_depth=t * 0.4, position=(0, scaled(depth / 4, sy))).named(f"base_screw_{i + 1}")
            return b

        steps.append(counterbores)
    elif base == "slot":
        slot_len = s.param("base_slot_length", 6, 16, "length")
        steps.append(lambda b: part.slot_cut(target=b, face=channel.bottom_face(), length=slot_len, width=base_d, angle=90,
                                             label="adjustment_slot").named("base_slot"))
    else:
        count = s.integer(2, 3)
        spacing = depth / 2 if count == 2 else depth * 0.3
        steps.append(lambda b: part.hole_pattern(target=b, face=channel.bottom_face(), diameter=base_d, count=count,
                                                 spacing=spacing, angle=90, label="hole_row").named("base_holes"))
    if hat:
        flange_d = s.param("flange_hole_diameter", 3.5, 7, "diameter")
        if s.chance(0.5):
            steps.append(lambda b: part.hole_pattern(target=b, face=channel.bottom_face(), diameter=flange_d, count=2,
                                                     spacing=w + f, label="hole_row").named("flange_holes"))
        else:
            steps.append(lambda b: part.hole_grid(target=b, face=channel.bottom_face(), diameter=flange_d, columns=2,
                                                  rows=2, column_spacing=w + f, row_spacing=depth / 2,
                                                  label="bolt_grid").named("flange_holes"))
    if s.chance(0.5):
        steps.reverse()
    for step in steps:
        body = step(body)


@template("hinge_leaf", level=3, category="hinge")
def hinge_leaf(s: Sampler, part) -> None:
    """A butt-hinge leaf: a plate with patterned knuckles, clearance notches, a pin bore and countersunk holes."""
    knuckles = s.integer(2, 3)
    kl = s.param("knuckle_length", 10, 22, "length")
    gap = s.param("knuckle_gap", 0.3, 1.0, "clearance", 0.05)
    rk = s.param("knuckle_radius", 3.5, 7, "radius", 0.1)
    wall = s.param("knuckle_wall", 1.2, 2.2, "wall", 0.1)
    width = s.param("leaf_width", 22, 45, "width")
    t = s.param("thickness", 2.5, 5, "thickness", 0.1)
    length = s.derived("leaf_length", kl * (2 * knuckles - 1) + gap * (2 * knuckles - 2), "length")
    pitch = kl * 2 + gap * 2
    leaf = part.plate(length=length, width=width, thickness=t, label=s.choice(["base_plate", "mounting_plate"])).named("leaf")
    body = leaf
    if s.chance(0.5):
        body = part.chamfer(target=leaf, edges=leaf.edges("<Y"), distance=s.param("edge_chamfer", 0.3, 0.8, "offset", 0.05),
                            label="edge_chamfer").named("free_edge")
    notch = part.box(length=kl + gap, width=rk * 2 + gap, height=t * 2,
                     origin=(-length / 2 + kl * 1.5 + gap, width / 2 - gap / 2, -t / 2), label="stock_block").named("notch_tool")
    if knuckles == 2:
        body = part.cut_solid(target=body, tool=notch, label="clearance_cut").named("notched")
    else:
        body = part.linear_pattern(target=body, tool=notch, count=knuckles - 1, spacing=pitch, direction="X", mode="cut",
                                   label="linear_feature_pattern").named("notched")
    knuckle = part.cylinder(radius=rk, height=kl, axis="X", origin=(-length / 2, width / 2, t / 2),
                            label=s.choice(["round_boss_body", "cylindrical_stock"])).named("knuckle")
    body = part.linear_pattern(target=body, tool=knuckle, count=knuckles, spacing=pitch, direction="X",
                               label=s.choice(["linear_feature_pattern", "fin_array"])).named("knuckles")
    pin_d = s.derived("pin_diameter", rk * 2 - wall * 2, "diameter")
    hole_d = s.param("screw_diameter", 2.5, 4.2, "diameter", 0.1)
    y = -(rk + gap) / 2
    xs = [scaled(length, -0.25), scaled(length, 0.25)] if knuckles == 2 or s.chance(0.4) else \
        [scaled(length, -1 / 3), 0, scaled(length, 1 / 3)]
    steps: list[Callable[..., Handle]] = [lambda b: part.hole(target=b, face=knuckle.faces("<X"), diameter=pin_d,
                                 label=s.choice(["bore", "through_hole"])).named("pin_bore")]
    for i, x in enumerate(xs):
        def screw(b: Handle, x: Coord = x, i: int = i) -> Handle:
            return part.countersink(target=b, face=leaf.top_face(), diameter=hole_d,
                                    csk_diameter=hole_d * 2, position=(x, y)).named(f"screw_{i + 1}")

        steps.append(screw)
    if s.chance(0.5):
        steps = steps[1:] + steps[:1]
    for step in steps:
        body = step(body)


@template("clamp_bar", level=3, category="clamp")
def clamp_bar(s: Sampler, part) -> None:
    """A split shaft-clamp bar: a block with a bore, a slit to one end and tapped clamp screws across it."""
    bore_d = s.param("bore_diameter", 8, 25, "diameter")
    jaw = s.param("jaw_wall", 5, 12, "wall")
    zone = s.param("screw_zone", 14, 30, "length")
    double = s.chance(0.4)
    height = s.param("height", 28 if double else 16, 45 if double else 40, "height")
    width = s.derived("width", bore_d + jaw * 2, "width")
    length = s.derived("length", bore_d + jaw * 2 + zone, "length")
    block = part.box(length=length, width=width, height=height,
                     label=s.choice(["mounting_block", "stock_block", "base_block"])).named("block")
    body = block
    if s.chance(0.5):
        sel = s.choice(["|Z", ">Z"])
        body = part.chamfer(target=block, edges=block.edges(sel), distance=s.param("edge_chamfer", 0.5, 2, "offset", 0.1),
                            label="edge_chamfer").named("bevelled")
    body = part.hole(target=body, face=block.top_face(), diameter=bore_d, position=(scaled(zone, -0.5), 0),
                     label="bore").named("bore")
    if s.chance(0.5):
        body = part.chamfer(target=body, edges=body.edges("%CIRCLE"), distance=s.param("bore_chamfer", 0.4, 1.2, "offset", 0.1),
                            label="lead_in_chamfer").named("bore_lead_in")
    slit = s.param("slit_width", 1, 2.5, "clearance", 0.1)
    slit_profile = part.sketch_rectangle(plane="XY", width=bore_d / 2 + jaw * 2 + zone, height=slit,
                                         center=(bore_d / 4 + jaw, 0)).named("slit_profile")
    body = part.profile_cut(target=body, sketch=slit_profile, label=s.choice(["profile_cutout", "lightening_cut"])).named("slit")
    screw_d = s.param("screw_diameter", 3, 6, "diameter")
    pitch = s.derived("thread_pitch", screw_d * 0.1667, "spacing")
    x = bore_d / 2 + jaw
    zs = [scaled(height, 0.25), scaled(height, -0.25)] if double else [0]
    counterbored = s.chance(0.6)
    clearance = s.param("screw_clearance", 0.3, 0.8, "clearance", 0.05)
    if counterbored:
        cb_depth = s.param("cbore_depth", 2, 5, "depth", 0.1)
    for i, z in enumerate(zs):
        body = part.threaded_hole(target=body, face=block.faces("<Y"), diameter=screw_d, pitch=pitch,
                                  position=(x, z)).named(f"clamp_thread_{i + 1}")
        if counterbored:
            body = part.counterbore(target=body, face=block.faces(">Y"), diameter=screw_d + clearance,
                                    cbore_diameter=screw_d * 1.8, cbore_depth=cb_depth, depth=width / 2,
                                    position=(-x, z)).named(f"screw_head_{i + 1}")
        else:
            body = part.hole(target=body, face=block.faces(">Y"), diameter=screw_d + clearance, depth=width / 2,
                             position=(-x, z), label="blind_hole").named(f"screw_clearance_{i + 1}")
    if s.chance(0.6):
        end_d = s.param("end_thread_diameter", 3, 5, "diameter")
        part.threaded_hole(target=body, face=block.faces("<X"), diameter=end_d, pitch=end_d * 0.1667,
                           depth=jaw * 0.7).named("end_thread")


@template("mounting_rail", level=3, category="rail")
def mounting_rail(s: Sampler, part) -> None:
    """A long mounting rail: a row of holes with lightening pockets milled between them."""
    count = s.integer(3, 5)
    length = s.param("length", 160, 360, "length")
    width = s.param("width", 24, 50, "width")
    t = s.param("thickness", 5, 12, "thickness")
    end = s.param("end_margin", 10, 20, "offset")
    hole_d = s.param("hole_diameter", 4, 7, "diameter")
    rail = part.plate(length=length, width=width, thickness=t, label=s.choice(["base_plate", "mounting_plate"])).named("rail")
    body = rail
    if s.chance(0.6):
        body = part.fillet(target=body, edges=body.edges("|Z"), radius=s.param("corner_radius", 2, 6, "radius"),
                           label="corner_round").named("rounded")
    if s.chance(0.4):
        body = part.chamfer(target=body, edges=body.edges(">Z"), distance=s.param("edge_chamfer", 0.3, 1, "offset", 0.05),
                            label="edge_chamfer").named("edge_break")
    pitch = s.derived("hole_pitch", (length - end * 2) / (count - 1), "spacing")

    def holes(b):
        return part.hole_pattern(target=b, face=rail.top_face(), diameter=hole_d, count=count, spacing=pitch,
                                 label=s.choice(["hole_row", "hole_row", "vent_holes"])).named("holes")

    holes_first = s.chance(0.5)
    if holes_first:
        body = holes(body)
    web = s.param("web", 3, 5, "wall", 0.1)
    rim = s.param("rim", 3, 6, "wall", 0.1)
    floor = s.param("floor", 1.5, 3, "thickness", 0.1)
    radius = s.param("pocket_corner_radius", 0.5, 2.5, "radius", 0.1) if s.chance(0.7) else 0
    face = rail.bottom_face() if s.chance(0.3) else rail.top_face()
    label = s.choice(["rect_pocket", "recess"])
    for i in range(count - 1):
        body = part.pocket(target=body, face=face, length=pitch - hole_d - web * 2, width=width - rim * 2,
                           depth=t - floor, corner_radius=radius, position=(scaled(pitch, i - (count - 2) / 2), 0),
                           label=label).named(f"pocket_{i + 1}")
    if not holes_first:
        holes(body)


@template("z_bracket_gusseted", level=4, category="bracket")
def z_bracket_gusseted(s: Sampler, part) -> None:
    """A Z-section offset bracket with rib gussets in both inside corners, slotted foot and drilled top flange."""
    per_corner = s.integer(1, 2)
    web_hole = per_corner == 2 and s.chance(0.6)
    a = s.param("bottom_flange", 50, 90, "length")
    b = s.param("top_flange", 36, 70, "length")
    h = s.param("height", 40, 80, "height")
    t = s.param("thickness", 3, 8, "thickness")
    depth = s.param("depth", 40 if web_hole else 30, 80, "length")
    g = s.param("gusset_size", 12, 22, "length")
    rib_t = s.param("gusset_thickness", 2, 5, "thickness", 0.1)
    points = [(-a, 0), (t, 0), (t, h - t), (t + b, h - t), (t + b, h), (0, h), (0, t), (-a, t)]
    profile = part.sketch_polyline(plane="XZ", points=points, label=s.choice(["polyline_profile", "irregular_profile"])).named("z_profile")
    z = part.extrude(sketch=profile, distance=depth, direction="both",
                     label=s.choice(["extruded_profile_body", "extruded_solid"])).named("z_section")
    body = z
    dress = s.choice(["fillet", "fillet", "chamfer", "none"])
    if dress == "fillet":
        body = part.fillet(target=z, edges=z.edges("|Y"), radius=s.param("bend_radius", 0.4, 1.2, "radius", 0.1),
                           label="blend_fillet").named("bends")
    elif dress == "chamfer":
        body = part.chamfer(target=z, edges=z.edges(s.choice(["<X", ">X"])),
                            distance=s.param("end_chamfer", 0.3, 1.2, "offset", 0.1), label="edge_chamfer").named("end_bevel")
    if per_corner == 1:
        ys: list[Coord] = [0]
    else:
        gi = s.param("gusset_inset", 5, 8 if web_hole else 12, "offset")
        ys = [depth / 2 - gi, -(depth / 2 - gi)]
    steps: list[Callable[..., Handle]] = []
    k = 0
    for corner in (1, 2):
        for y in ys:
            k += 1

            def gusset(bd, y=y, corner=corner, k=k):
                wp = "XZ" if isinstance(y, int) else part.workplane(plane="XZ", offset=-y).named(f"gusset_plane_{k}")
                if corner == 1:
                    pts = [(0, t), (-g, t), (0, t + g)]
                else:
                    pts = [(t, h - t), (t + g, h - t), (t, h - t - g)]
                web = part.sketch_polyline(plane=wp, points=pts, label="polyline_profile").named(f"gusset_profile_{k}")
                return part.rib(target=bd, sketch=web, thickness=rib_t,
                                label=s.choice(["gusset_web", "stiffening_rib"])).named(f"gusset_{k}")

            steps.append(gusset)
    slot_len = s.param("slot_length", 4, 10, "length")
    slot_w = s.param("slot_width", 4, 7, "width")
    slot_ys = [0] if s.chance(0.4) else [scaled(depth, 0.25), scaled(depth, -0.25)]
    slot_x = -(g + t) / 2  # in the foot's face frame (centre x = (t - a)/2)
    sketched = s.chance(0.5)
    foot_plane = part.sketch_on_face(face=z.bottom_face()).named("foot_plane") if sketched else None
    for i, y in enumerate(slot_ys):
        if sketched:
            def slot(bd, y=y, i=i):
                sk = part.sketch_slot(plane=foot_plane, length=slot_len, width=slot_w, center=(slot_x, y)).named(f"slot_profile_{i + 1}")
                return part.face_extrude_cut(target=bd, sketch=sk, label="face_cutout").named(f"foot_slot_{i + 1}")
        else:
            def slot(bd, y=y, i=i):
                return part.slot_cut(target=bd, face=z.bottom_face(), length=slot_len, width=slot_w, position=(slot_x, y),
                                     label="adjustment_slot").named(f"foot_slot_{i + 1}")
        steps.append(slot)
    hole_d = s.param("hole_diameter", 4, 7, "diameter")
    count = s.integer(2, 3)
    spacing = depth / 2 if count == 2 else depth * 0.3
    steps.append(lambda bd: part.hole_pattern(target=bd, face=z.top_face(), diameter=hole_d, count=count, spacing=spacing,
                                              angle=90, position=((t + g) / 2, 0), label="hole_row").named("flange_holes"))
    if web_hole:
        web_d = s.param("web_hole_diameter", 5, 12, "diameter")
        steps.append(lambda bd: part.hole(target=bd, face=z.faces("<X"), diameter=web_d, position=(0, h / 2 - t / 2),
                                          label=s.choice(["through_hole", "bore"])).named("web_hole"))
    order = s.choice(["as_built", "cuts_first"])
    if order == "cuts_first":
        steps = steps[len(ys) * 2:] + steps[:len(ys) * 2]
    for step in steps:
        body = step(body)


@template("mirrored_bracket", level=4, category="bracket")
def mirrored_bracket(s: Sampler, part) -> None:
    """A symmetric bracket modelled as one half and mirrored: a clevis with arched ears or a gusseted angle."""
    if s.chance(0.55):
        _clevis_half(s, part)
    else:
        _angle_half(s, part)


def _clevis_half(s: Sampler, part) -> None:
    length = s.param("base_length", 110, 200, "length")
    width = s.param("base_width", 44, 80, "width")
    tb = s.param("base_thickness", 5, 10, "thickness")
    side = s.param("ear_side_inset", 3, 6, "offset")
    he = s.param("ear_height", 32, 55, "height")
    rise = s.param("ear_arc_rise", 11, 15.5, "height")
    te = s.param("ear_thickness", 5, 10, "thickness")
    outside = s.choice(["flush", "gusset", "boss"])
    inset = s.param("ear_inset", 12, 20, "offset") if outside == "gusset" or s.chance(0.4) else None
    half = part.box(length=length / 2, width=width, height=tb, origin=(length / 4, 0, 0),
                    label=s.choice(["base_block", "mounting_block"])).named("base_half")
    body = half
    if s.chance(0.8):
        body = part.fillet(target=half, edges=half.edges("|X"), radius=s.param("edge_radius", 0.5, 2, "radius", 0.1),
                           label="edge_fillet").named("base_rounded")
    x_out = length / 2 if inset is None else length / 2 - inset
    x_ear = x_out - te
    ear_plane = part.workplane(plane="YZ", offset=x_ear).named("ear_plane")
    ear_profile = part.sketch_arc_profile(plane=ear_plane, width=width - side * 2, height=he, arc_height=rise).named("ear_profile")
    ear = part.extrude(sketch=ear_profile, distance=te, label=s.choice(["extruded_plate", "extruded_profile_body"])).named("ear")
    body = part.join(target=body, tool=ear, label=s.choice(["joined_body", "merged_feature"])).named("half_bracket")
    pin_d = s.param("pin_diameter", 6, 11, "diameter")
    pin = (0, (he - rise) / 2)  # in the ear's outer face frame (centre height (he + rise)/2)
    if outside == "gusset":
        g = s.param("gusset_size", 6, 10, "length")
        web = part.sketch_polyline(plane="XZ", points=[(x_out, tb), (x_out + g, tb), (x_out, tb + g)],
                                   label="polyline_profile").named("gusset_profile")
        body = part.rib(target=body, sketch=web, thickness=s.param("gusset_thickness", 3, 6, "thickness", 0.1),
                        label=s.choice(["gusset_web", "stiffening_rib"])).named("gusset")
    elif outside == "boss":
        body = part.boss(target=body, face=ear.faces(">X"), diameter=pin_d + s.param("boss_wall", 2.5, 4.5, "wall", 0.1) * 2,
                         height=s.param("boss_height", 2, 5, "height", 0.1), position=pin,
                         label=s.choice(["cylindrical_boss", "standoff_boss"])).named("pin_boss")
    hole_x = x_ear / 2 - length / 4  # midway between the mirror plane and the ear, in the base face frame
    hole_d = s.param("mount_hole_diameter", 4.5, 7, "diameter")
    if s.chance(0.5):
        cb_d = s.param("cbore_diameter", 8, 11, "diameter")
        cb_depth = s.param("cbore_depth", 1.5, 4, "depth", 0.1)
        for i, sy in enumerate((1, -1)):
            body = part.counterbore(target=body, face=half.top_face(), diameter=hole_d, cbore_diameter=cb_d,
                                    cbore_depth=cb_depth, position=(hole_x, scaled(width, sy * 0.25))).named(f"mount_{i + 1}")
    else:
        body = part.hole_pattern(target=body, face=half.top_face(), diameter=hole_d, count=2, spacing=width / 2, angle=90,
                                 position=(hole_x, 0), label="hole_row").named("mount_holes")
    body = part.mirror(target=body, plane="YZ", label=s.choice(["mirrored_half", "symmetric_body"])).named("clevis")
    body = part.hole(target=body, face=ear.faces(">X"), diameter=pin_d, position=pin,
                     label=s.choice(["bore", "through_hole"])).named("pin_bore")
    if s.chance(0.5):
        part.slot_cut(target=body, face=half.top_face(), length=s.param("center_slot_length", 6, 16, "length"),
                      width=s.param("center_slot_width", 5, 8, "width"), position=(-(length / 4), 0), angle=90,
                      label=s.choice(["adjustment_slot", "slot_cutout"])).named("center_slot")


def _angle_half(s: Sampler, part) -> None:
    a = s.param("base_length", 50, 100, "length")
    b = s.param("upright_height", 50, 100, "height")
    width = s.param("width", 40, 100, "width")
    t = s.param("thickness", 4, 10, "thickness")
    profile = part.sketch_polyline(plane="XZ", points=[(0, 0), (a, 0), (a, t), (t, t), (t, b), (0, b)],
                                   label="irregular_profile").named("angle_profile")
    half = part.extrude(sketch=profile, distance=width / 2, direction="reverse",
                        label=s.choice(["extruded_profile_body", "extruded_solid"])).named("half_angle")
    body = half
    dress = s.choice(["fillet", "fillet", "chamfer", "none"])
    if dress == "fillet":
        body = part.fillet(target=half, edges=half.edges("|Y"), radius=s.param("bend_radius", 0.5, 1.8, "radius", 0.1),
                           label=s.choice(["blend_fillet", "edge_fillet"])).named("bends")
    g = s.param("gusset_size", 12, 22, "length")
    gi = s.param("gusset_inset", 4, 10, "offset")
    wp = part.workplane(plane="XZ", offset=-(width / 2 - gi)).named("gusset_plane")
    web = part.sketch_polyline(plane=wp, points=[(t, t), (t + g, t), (t, t + g)], label="polyline_profile").named("gusset_profile")
    body = part.rib(target=body, sketch=web, thickness=s.param("gusset_thickness", 3, 6, "thickness", 0.1),
                    label=s.choice(["gusset_web", "stiffening_rib"])).named("gusset")
    hole_d = s.param("hole_diameter", 4, 8, "diameter")
    off = (t + g) / 2  # holes sit midway between the gusset toe and the free edge
    if s.chance(0.5):
        cb_d = s.param("cbore_diameter", 9, 12, "diameter")
        body = part.counterbore(target=body, face=half.faces("<Z"), diameter=hole_d, cbore_diameter=cb_d,
                                cbore_depth=t * 0.4, position=(off, 0)).named("base_hole")
    else:
        body = part.hole(target=body, face=half.faces("<Z"), diameter=hole_d, position=(off, 0),
                         label="mounting_hole").named("base_hole")
    body = part.hole(target=body, face=half.faces("<X"), diameter=hole_d, position=(0, off),
                     label="mounting_hole").named("upright_hole")
    body = part.mirror(target=body, plane="XZ", label=s.choice(["mirrored_half", "symmetric_body"])).named("angle")
    if s.chance(0.5):
        body = part.slot_cut(target=body, face=half.faces("<Z"), length=s.param("slot_length", 4, 8, "length"),
                             width=s.param("slot_width", 4, 7, "width"), position=(off, width / 4),
                             label="adjustment_slot").named("base_slot")
    if s.chance(0.5):
        body = part.hole(target=body, face=half.faces("<X"), diameter=s.param("center_hole_diameter", 4, 8, "diameter"),
                         position=(width / 4, off), label="through_hole").named("upright_center_hole")
    if dress == "chamfer":
        part.chamfer(target=body, edges=body.edges(">Z"), distance=s.param("top_chamfer", 0.4, 1.5, "offset", 0.1),
                     label="edge_chamfer").named("top_bevel")
