"""Plate, sheet-like and bracket families of levels 1-4: wedge stock, slotted plates, washers and
shims, gussets, profile plates, motor/U/Z/mirrored brackets, hinge leaves, clamp bars, mounting
rails, service covers, irregular plates, heatsink mounts and adapter plates.

Every dependent dimension is an expression of declared parameters, and parameter ranges are chosen
so that any combination inside them keeps walls, webs and margins positive.
"""

from __future__ import annotations

import math

from . import Sampler, template

_CORNERS = [(1, 1), (-1, 1), (-1, -1), (1, -1)]


def _k(expr, k: float):
    """``expr * k`` with a tidy constant (0 gives the literal 0, +-1 the bare expression)."""
    k = round(k, 6)
    if k == 0:
        return 0
    if k == 1:
        return expr
    if k == -1:
        return -expr
    return expr * k if k > 0 else -(expr * -k)


def _polar(radius, angle_deg: float):
    """A point ``radius`` away from the origin at a fixed angle (coordinates as expressions)."""
    a = math.radians(angle_deg)
    return (_k(radius, math.cos(a)), _k(radius, math.sin(a)))


# level 1 ---------------------------------------------------------------------------------------
@template("wedge_stock", level=1, category="stock")
def wedge_stock(s: Sampler, part) -> None:
    """A wedge or ramp block of stock, or a plate with one bevelled edge set."""
    if s.chance(0.6):
        length = s.param("length", 40, 160, "length")
        width = s.param("width", 15, 100, "width")
        height = s.param("height", 8, 60, "height")
        top = 0 if s.chance(0.35) else length - s.param("ramp_run", 10, 36, "length")
        part.wedge(length=length, width=width, height=height, top_length=top,
                   label=s.choice(["wedge_block", "ramp_block"])).named("wedge")
    else:
        length = s.param("length", 30, 160, "length")
        width = s.param("width", 20, 100, "width")
        thickness = s.param("thickness", 3, 20, "thickness")
        stock = part.plate(length=length, width=width, thickness=thickness,
                           label=s.choice(["base_plate", "cover_plate"])).named("plate")
        if s.chance(0.5):
            part.chamfer(target=stock, edges=stock.edges("|Z"), distance=s.param("corner_chamfer", 1, 8, "offset"),
                         label="edge_chamfer").named("bevel")
        else:
            part.chamfer(target=stock, edges=stock.edges(">Z"),
                         distance=s.param("edge_chamfer", 0.5, 2.5, "offset", 0.1),
                         label=s.choice(["edge_chamfer", "lead_in_chamfer"])).named("bevel")


# level 2 ---------------------------------------------------------------------------------------
@template("slotted_plate", level=2, category="plate")
def slotted_plate(s: Sampler, part) -> None:
    """An adjustment plate with obround slots in a row or at its corners, optionally rounded and edge-broken."""
    length = s.param("length", 80, 200, "length")
    width = s.param("width", 45, 110, "width")
    t = s.param("thickness", 3, 12, "thickness")
    plate = part.plate(length=length, width=width, thickness=t,
                       label=s.choice(["base_plate", "mounting_plate"])).named("plate")
    body = plate
    if s.chance(0.6):
        body = part.fillet(target=body, edges=body.edges("|Z"), radius=s.param("corner_radius", 2, 8, "radius"),
                           label="corner_round").named("rounded")
    if s.chance(0.35):
        body = part.chamfer(target=body, edges=body.edges(">Z"),
                            distance=s.param("edge_chamfer", 0.3, 1.0, "offset", 0.05),
                            label="edge_chamfer").named("edge_break")
    slot_w = s.param("slot_width", 4, 8, "width")
    slot_len = s.param("slot_length", 6, 18, "length")
    margin = s.param("edge_margin", 10, 16, "offset")
    face = plate.top_face()
    label = s.choice(["adjustment_slot", "slot_cutout"])
    if s.chance(0.55):
        count = s.integer(2, 4)
        pitch = (length - margin * 2) / (count - 1)
        for i in range(count):
            body = part.slot_cut(target=body, face=face, length=slot_len, width=slot_w,
                                 position=(_k(pitch, i - (count - 1) / 2), 0), angle=90,
                                 label=label).named(f"slot_{i + 1}")
        if count == 2 and s.chance(0.6):
            part.hole(target=body, face=face, diameter=s.param("center_hole_diameter", 6, 14, "diameter"),
                      label=s.choice(["through_hole", "mounting_hole"])).named("center_hole")
    else:
        dx = length / 2 - margin - slot_len / 2
        dy = width / 2 - margin
        for i, (sx, sy) in enumerate(_CORNERS):
            body = part.slot_cut(target=body, face=face, length=slot_len, width=slot_w,
                                 position=(_k(dx, sx), _k(dy, sy)), angle=0, label=label).named(f"slot_{i + 1}")


@template("washer_shim", level=2, category="spacer")
def washer_shim(s: Sampler, part) -> None:
    """A flat washer or shim ring, optionally bevelled, tabbed, split or drilled on a bolt circle."""
    holes = s.chance(0.45)
    split = s.chance(0.35)
    tab = s.chance(0.35)
    inner = s.param("inner_radius", 4 if holes else 2.5, 20, "radius")
    ring = s.param("ring_width", 6 if holes else 3, 16, "width")
    outer = s.derived("outer_radius", inner + ring, "radius")
    t = s.param("thickness", 0.8, 6, "thickness", 0.1)
    profile = part.sketch_annulus(plane="XY", outer_radius=outer, inner_radius=inner).named("ring_profile")
    washer = part.extrude(sketch=profile, distance=t, label=s.choice(["extruded_plate", "extruded_solid"])).named("washer")
    body = washer
    edge = s.choice(["none", "chamfer", "chamfer", "fillet"])
    if edge == "chamfer":
        body = part.chamfer(target=washer, edges=washer.edges(">Z"),
                            distance=s.param("edge_chamfer", 0.15, 0.6, "offset", 0.05),
                            label=s.choice(["edge_chamfer", "lead_in_chamfer"])).named("bevelled")
    elif edge == "fillet":
        body = part.fillet(target=washer, edges=washer.edges(">Z"),
                           radius=s.param("edge_radius", 0.15, 0.6, "radius", 0.05),
                           label="edge_fillet").named("rounded")
    centre_r = inner + ring / 2
    if tab:
        tab_w = s.param("tab_width", 3, 8, "width")
        tab_len = s.param("tab_length", 3, 10, "length")
        tab_profile = part.sketch_rectangle(plane="XY", width=tab_w, height=ring / 2 + tab_len,
                                            center=(0, -(centre_r + outer + tab_len) / 2)).named("tab_profile")
        body = part.face_extrude_add(target=body, sketch=tab_profile, distance=t,
                                     label=s.choice(["mounting_ear", "face_pad"])).named("tab")
    if split:
        gap = s.param("split_gap", 0.6, 2.0, "clearance", 0.1)
        split_profile = part.sketch_rectangle(plane="XY", width=gap, height=outer + ring / 2 - inner / 2,
                                              center=(0, (inner / 2 + outer + ring / 2) / 2)).named("split_profile")
        body = part.profile_cut(target=body, sketch=split_profile, label="profile_cutout").named("split")
    if holes:
        count = s.integer(3, 6 if split else 8)
        start = 90 + 180 / count if split else s.choice([0, 90 + 180 / count])
        part.bolt_circle(target=body, face=washer.top_face(),
                         diameter=s.param("hole_diameter", 1.5, 3, "diameter", 0.1), count=count,
                         radius=centre_r, start_angle=start,
                         label=s.choice(["bolt_circle", "flange_bolt_holes"])).named("bolt_holes")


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
    rows = [("leg_a_holes", dict(spacing=_k(a, spacing_f), position=(_k(a, centre_f - 0.5), inset - b / 2))),
            ("leg_b_holes", dict(spacing=_k(b, spacing_f), position=(inset - a / 2, _k(b, centre_f - 0.5)), angle=90))]
    if s.chance(0.5):
        rows.reverse()
    for name, row in rows:
        body = part.hole_pattern(target=body, face=face, diameter=hole_d, count=count,
                                 label=s.choice(["hole_row", "hole_row", "vent_holes"]), **row).named(name)
    if s.chance(0.5):
        part.hole(target=body, face=face, diameter=s.param("lightening_diameter", 8, 13, "diameter"),
                  position=(_k(a, -0.1), _k(b, -0.1)), label="through_hole").named("lightening_hole")


# level 3 ---------------------------------------------------------------------------------------
@template("sketch_profile_plate", level=3, category="plate")
def sketch_profile_plate(s: Sampler, part) -> None:
    """A lobed spline cam plate on a hub, or an arched lifting lug with a pin hole and base holes."""
    if s.chance(0.5):
        count = s.integer(5, 8)
        turn = s.choice([0, 15, 30, 45])
        radii = [s.param(f"lobe_radius_{i + 1}", 26, 45, "radius") for i in range(count)]
        angles = [turn + 360 * i / count for i in range(count)]
        t = s.param("thickness", 4, 12, "thickness")
        hub_r = s.param("hub_radius", 8, 11, "radius")
        hub_h = s.param("hub_projection", 2, 10, "height")
        profile = part.sketch_spline(plane="XY", points=[_polar(r, ang) for r, ang in zip(radii, angles)],
                                     label=s.choice(["spline_profile", "organic_profile"])).named("outline")
        plate = part.extrude(sketch=profile, distance=t, label="extruded_profile_body").named("cam_plate")
        hub = part.cylinder(radius=hub_r, height=t + hub_h, origin=(0, 0, -hub_h),
                            label=s.choice(["round_boss_body", "shaft_body"])).named("hub")
        hub_tool = hub
        if s.chance(0.5):
            hub_tool = part.chamfer(target=hub, edges=hub.edges("<Z"),
                                    distance=s.param("hub_chamfer", 0.4, 1.2, "offset", 0.1),
                                    label="edge_chamfer").named("hub_chamfered")
        body = part.join(target=plate, tool=hub_tool, label=s.choice(["joined_body", "merged_feature"])).named("cam")
        face = hub.top_face()  # flush with the plate's top face, centred on the hub axis
        bore_d = s.param("bore_diameter", 4, 9.5, "diameter")
        body = part.hole(target=body, face=face, diameter=bore_d, label="bore").named("bore")
        if s.chance(0.5):
            depth = s.param("keyway_depth", 1, 2, "depth", 0.1)
            key = part.sketch_rectangle(plane="XY", width=depth * 2, height=s.param("keyway_width", 1.5, 3, "width", 0.1),
                                        center=(bore_d / 2, 0)).named("keyway_profile")
            body = part.profile_cut(target=body, sketch=key, label="profile_cutout").named("keyway")
        tip_inset = s.param("tip_inset", 7, 9, "offset")
        hole_d = s.param("lobe_hole_diameter", 3, 5, "diameter")
        kind = s.choice(["hole", "countersink", "counterbore"])
        if kind == "counterbore":
            cb_d = s.param("lobe_cbore_diameter", 6, 7.5, "diameter")
            cb_depth = s.param("lobe_cbore_depth", 1, 2.5, "depth", 0.1)
        step = 1 if count < (6 if kind != "hole" else 7) else 2
        for i in range(0, count - (count % 2 if step == 2 else 0), step):
            where = dict(target=body, face=face, diameter=hole_d, position=_polar(radii[i] - tip_inset, angles[i]))
            if kind == "hole":
                body = part.hole(**where, label=s.choice(["through_hole", "mounting_hole"]))
            elif kind == "countersink":
                body = part.countersink(**where, csk_diameter=hole_d * 1.8)
            else:
                body = part.counterbore(**where, cbore_diameter=cb_d, cbore_depth=cb_depth)
            body.named(f"lobe_hole_{i + 1}")
        if s.chance(0.6):
            part.bolt_circle(target=body, face=face, diameter=s.param("lightening_diameter", 3, 5, "diameter", 0.1),
                             count=count, radius=s.param("lightening_radius", 15.5, 17.5, "radius", 0.1),
                             start_angle=turn + 180 / count, label="bolt_circle").named("lightening_holes")
    else:
        w = s.param("width", 44, 90, "width")
        h = s.param("shoulder_height", 30, 60, "height")
        rise = s.param("arc_rise", 12, 20, "height")
        t = s.param("thickness", 5, 16, "thickness")
        profile = part.sketch_arc_profile(plane="XY", width=w, height=h, arc_height=rise).named("lug_profile")
        lug = part.extrude(sketch=profile, distance=t, label=s.choice(["extruded_plate", "extruded_profile_body"])).named("lug")
        body = lug
        dress = s.choice(["chamfer", "fillet", "none"])
        if dress == "chamfer":
            body = part.chamfer(target=lug, edges=lug.edges("<Y"), distance=s.param("base_chamfer", 0.5, 1.5, "offset", 0.1),
                                label="edge_chamfer").named("base_bevel")
        elif dress == "fillet":
            body = part.fillet(target=lug, edges=lug.edges("<Y"), radius=s.param("base_edge_radius", 0.5, 1.5, "radius", 0.1),
                               label=s.choice(["edge_fillet", "blend_fillet"])).named("base_rounded")
        face = lug.top_face()  # bounding-box centre (0, (h + rise) / 2)
        pin = (0, (h - rise) / 2)
        pin_d = s.param("pin_diameter", 6, 14, "diameter")
        boss = s.chance(0.4)
        if boss:
            body = part.boss(target=body, face=face, diameter=pin_d + s.param("boss_wall", 3, 4.5, "wall", 0.1) * 2,
                             height=s.param("boss_height", 2, 6, "height"), position=pin,
                             label=s.choice(["cylindrical_boss", "standoff_boss"])).named("pin_boss")
        if not boss and s.chance(0.5):
            body = part.counterbore(target=body, face=face, diameter=pin_d,
                                    cbore_diameter=pin_d + s.param("bushing_recess", 3, 6, "offset"),
                                    cbore_depth=s.param("recess_depth", 1, 3, "depth", 0.1), position=pin).named("pin_hole")
        else:
            body = part.hole(target=body, face=face, diameter=pin_d, position=pin, label="bore").named("pin_hole")
        inset = s.param("base_hole_inset", 7, 11, "offset")
        base_d = s.param("base_hole_diameter", 4, 7, "diameter")
        row_y = inset - (h + rise) / 2
        layout = s.choice(["pair", "triple", "slot", "counterbored"])
        if layout == "counterbored":
            extra = s.param("base_cbore_extra", 2.5, 4, "offset", 0.1)
            for i, sx in enumerate((1, -1)):
                body = part.counterbore(target=body, face=face, diameter=base_d, cbore_diameter=base_d + extra,
                                        cbore_depth=t * 0.3, position=(_k(w / 4, sx), row_y)).named(f"base_screw_{i + 1}")
        elif layout == "slot":
            part.slot_cut(target=body, face=face, length=w * 0.4, width=base_d, position=(0, row_y),
                          label="adjustment_slot").named("base_slot")
        else:
            count, spacing = (2, w / 2) if layout == "pair" else (3, w * 0.3)
            part.hole_pattern(target=body, face=face, diameter=base_d, count=count, spacing=spacing,
                              position=(0, row_y), label="hole_row").named("base_holes")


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
        centre = (0, t / 2)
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
    for i, (sx, sy) in enumerate(_CORNERS):
        body = part.counterbore(target=body, face=motor_face, diameter=screw_d, cbore_diameter=cbore_d,
                                cbore_depth=cbore_depth,
                                position=(_k(spacing / 2, sx), centre[1] + _k(spacing / 2, sy))).named(f"motor_screw_{i + 1}")
    mount_d = s.param("mount_hole_diameter", 4, 6, "diameter")
    slots = s.chance(0.5)
    if angle:
        foot_margin = s.param("foot_hole_margin", 11 if gussets else 6, 14, "offset")
        if gussets:
            rib_t = s.param("gusset_thickness", 2.5, 4.5, "thickness", 0.1)
            g = s.param("gusset_size", 10, 20, "length")
            y0 = depth / 2 - t
            for i, sx in enumerate((1, -1)):
                wp = part.workplane(plane="YZ", offset=_k(size / 2 - rib_t / 2, sx)).named(f"gusset_plane_{i + 1}")
                web = part.sketch_polyline(plane=wp, points=[(y0, t), (y0 - g, t), (y0, t + g)],
                                           label="polyline_profile").named(f"gusset_profile_{i + 1}")
                body = part.rib(target=body, sketch=web, thickness=rib_t,
                                label=s.choice(["gusset_web", "stiffening_rib"])).named(f"gusset_{i + 1}")
        row = dict(target=body, face=foot.top_face(), position=(0, -t / 2))
        if slots:
            slot_len = s.param("slot_length", 4, 10, "length")
            for i, sx in enumerate((1, -1)):
                body = part.slot_cut(target=body, face=foot.top_face(), length=slot_len, width=mount_d,
                                     position=(_k(size / 2 - foot_margin, sx), -t / 2), angle=90,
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
                                         position=(_k(x, sx), y), angle=90, label="adjustment_slot").named(f"ear_slot_{k}")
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
    steps = []
    steps.append(lambda b: part.hole(target=b, face=channel.faces("<X"), diameter=cross_d, position=cross_pos,
                                     label=s.choice(["bore", "through_hole"])).named("cross_hole"))
    base_d = s.param("base_hole_diameter", 4, 8, "diameter")
    base = s.choice(["slot", "row", "row", "counterbored"])
    if base == "counterbored":
        extra = s.param("base_cbore_extra", 2.5, 4, "offset", 0.1)

        def counterbores(b):
            for i, sy in enumerate((1, -1)):
                b = part.counterbore(target=b, face=channel.faces("<Z[1]"), diameter=base_d, cbore_diameter=base_d + extra,
                                     cbore_depth=t * 0.4, position=(0, _k(depth / 4, sy))).named(f"base_screw_{i + 1}")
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
    xs = [_k(length, -0.25), _k(length, 0.25)] if knuckles == 2 or s.chance(0.4) else \
        [_k(length, -1 / 3), 0, _k(length, 1 / 3)]
    steps = [lambda b: part.hole(target=b, face=knuckle.faces("<X"), diameter=pin_d,
                                 label=s.choice(["bore", "through_hole"])).named("pin_bore")]
    for i, x in enumerate(xs):
        steps.append(lambda b, x=x, i=i: part.countersink(target=b, face=leaf.top_face(), diameter=hole_d,
                                                          csk_diameter=hole_d * 2, position=(x, y)).named(f"screw_{i + 1}"))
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
    body = part.hole(target=body, face=block.top_face(), diameter=bore_d, position=(_k(zone, -0.5), 0),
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
    zs = [_k(height, 0.25), _k(height, -0.25)] if double else [0]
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
    holes = lambda b: part.hole_pattern(target=b, face=rail.top_face(), diameter=hole_d, count=count, spacing=pitch,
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
                           depth=t - floor, corner_radius=radius, position=(_k(pitch, i - (count - 2) / 2), 0),
                           label=label).named(f"pocket_{i + 1}")
    if not holes_first:
        holes(body)


@template("face_feature_cover", level=3, category="cover")
def face_feature_cover(s: Sampler, part) -> None:
    """A service cover: a plate with a raised pad sketched on its face, a window cut through it and screw holes."""
    length = s.param("length", 110, 200, "length")
    width = s.param("width", 60, 100, "width")
    t = s.param("thickness", 2.5, 8, "thickness", 0.1)
    margin = s.param("hole_margin", 6, 10, "offset")
    hole_d = s.param("hole_diameter", 3, 6, "diameter")
    pad_inset = s.param("pad_inset", 14, 22, "offset")
    pad_h = s.param("pad_height", 2, 6, "height")
    frame = s.param("frame_width", 3, 8, "width")
    plate = part.plate(length=length, width=width, thickness=t, label=s.choice(["cover_plate", "cover_plate", "base_plate"])).named("cover")
    body = plate
    if s.chance(0.6):
        body = part.fillet(target=plate, edges=plate.edges("|Z"), radius=s.param("corner_radius", 2, 6, "radius"),
                           label="corner_round").named("rounded")
    pad_len = length - pad_inset * 2
    pad_w = width - pad_inset * 2

    def holes(b):
        if s.chance(0.6):
            cols = s.integer(2, 3)
            return part.hole_grid(target=b, face=plate.top_face(), diameter=hole_d, columns=cols, rows=2,
                                  column_spacing=(length - margin * 2) / (cols - 1), row_spacing=width - margin * 2,
                                  label=s.choice(["hole_grid", "bolt_grid"])).named("screw_holes")
        for i, (sx, sy) in enumerate(_CORNERS):
            b = part.countersink(target=b, face=plate.top_face(), diameter=hole_d, csk_diameter=hole_d * 1.8,
                                 position=(_k(length / 2 - margin, sx), _k(width / 2 - margin, sy))).named(f"screw_{i + 1}")
        return b

    holes_first = s.chance(0.4)
    if holes_first:
        body = holes(body)
    base_plane = part.sketch_on_face(face=plate.top_face()).named("cover_plane")
    pad_profile = part.sketch_rectangle(plane=base_plane, width=pad_len, height=pad_w).named("pad_profile")
    pad = part.face_extrude_add(target=body, sketch=pad_profile, distance=pad_h,
                                label=s.choice(["raised_pad", "face_pad"])).named("pad")
    body = pad
    if s.chance(0.4):
        body = part.chamfer(target=pad, edges=pad.edges(">Z"), distance=s.param("pad_chamfer", 0.3, 1, "offset", 0.05),
                            label="edge_chamfer").named("pad_bevel")
    pad_plane = part.sketch_on_face(face=pad.faces(">Z")).named("pad_plane")
    window = s.choice(["rect", "rounded", "circle", "slot"])
    if window == "rect":
        sk = part.sketch_rectangle(plane=pad_plane, width=pad_len - frame * 2, height=pad_w - frame * 2)
    elif window == "rounded":
        sk = part.sketch_rounded_rectangle(plane=pad_plane, width=pad_len - frame * 2, height=pad_w - frame * 2,
                                           corner_radius=s.param("window_corner_radius", 1, 4, "radius", 0.1))
    elif window == "circle":
        sk = part.sketch_circle(plane=pad_plane, radius=pad_w / 2 - frame)
    else:
        sk = part.sketch_slot(plane=pad_plane, length=pad_len - pad_w, width=pad_w - frame * 2)
    sk.named("window_profile")
    through = s.chance(0.7)
    depth = None if through else pad_h + s.param("recess_depth", 0.5, 2, "depth", 0.1)
    body = part.face_extrude_cut(target=body, sketch=sk, depth=depth,
                                 label="window_cutout" if through else "face_cutout").named("window")
    if not holes_first:
        holes(body)


@template("irregular_profile_part", level=3, category="plate")
def irregular_profile_part(s: Sampler, part) -> None:
    """An irregular polygonal plate with a central cutout and holes on a ring, cut from sketches."""
    count = s.integer(5, 9)
    turn = s.rng.uniform(0, 360 / count)
    angles = [round(turn + 360 * (i + s.rng.uniform(-0.18, 0.18)) / count, 2) for i in range(count)]
    radii = [s.param(f"vertex_radius_{i + 1}", 38, 62, "radius") for i in range(count)]
    t = s.param("thickness", 3, 12, "thickness")
    outline = part.sketch_polyline(plane="XY", points=[_polar(r, a) for r, a in zip(radii, angles)],
                                   label="irregular_profile").named("outline")
    plate = part.extrude(sketch=outline, distance=t, label=s.choice(["extruded_plate", "extruded_profile_body"])).named("plate")
    body = plate
    dress = s.choice(["none", "fillet", "chamfer"])
    if dress == "fillet":
        body = part.fillet(target=plate, edges=plate.edges("|Z"), radius=s.param("corner_radius", 1, 3, "radius", 0.1),
                           label=s.choice(["corner_round", "edge_fillet"])).named("dressed")
    elif dress == "chamfer":
        body = part.chamfer(target=plate, edges=plate.edges("|Z"), distance=s.param("corner_chamfer", 1, 3, "offset", 0.1),
                            label="edge_chamfer").named("dressed")
    shape = s.choice(["circle", "rect", "polygon", "slot"])
    if shape == "circle":
        cut = part.sketch_circle(plane="XY", radius=s.param("cutout_radius", 6, 14, "radius"))
    elif shape == "rect":
        cut = part.sketch_rectangle(plane="XY", width=s.param("cutout_width", 8, 19, "width"),
                                    height=s.param("cutout_height", 8, 19, "height"), angle=s.choice([0, 30, 45]))
    elif shape == "polygon":
        cut = part.sketch_polygon(plane="XY", sides=s.choice([3, 5, 6]), diameter=s.param("cutout_diameter", 12, 28, "diameter"),
                                  angle=s.choice([0, 15, 30]))
    else:
        cut = part.sketch_slot(plane="XY", length=s.param("cutout_length", 4, 12, "length"),
                               width=s.param("cutout_width", 6, 12, "width"), angle=s.choice([0, 45, 90]))
    cut.named("cutout_profile")
    body = part.profile_cut(target=body, sketch=cut, label=s.choice(["profile_cutout", "lightening_cut"])).named("cutout")
    inset = s.param("hole_inset", 13, 17, "offset")
    hole_r = s.param("hole_radius", 1.8, 3, "radius", 0.1)
    step = s.choice([1, 2]) if count >= 6 else 1
    for i in range(0, count - (count % 2 if step == 2 else 0), step):
        circle = part.sketch_circle(plane="XY", radius=hole_r, center=_polar(radii[i] - inset, angles[i])).named(f"hole_profile_{i + 1}")
        body = part.profile_cut(target=body, sketch=circle, label="profile_cutout").named(f"hole_{i + 1}")


# level 4 ---------------------------------------------------------------------------------------
@template("ribbed_heatsink_mount", level=4, category="heatsink")
def ribbed_heatsink_mount(s: Sampler, part) -> None:
    """A finned heatsink mount: a base plate with patterned fins or rib fins, mounting holes and a thermal recess."""
    ribs = s.chance(0.4)
    if ribs:
        count = s.integer(3, 5)
        fin_t = s.param("fin_thickness", 2, 4, "thickness", 0.1)
        pitch = s.param("fin_pitch", 8, 16, "spacing")
        side = s.param("side_margin", 3, 8, "offset")
    else:
        count = s.integer(5, 12)
        fin_t = s.param("fin_thickness", 1.2, 3, "thickness", 0.1)
        pitch = s.param("fin_pitch", 5, 10, "spacing")
        side = s.param("side_margin", 2, 6, "offset")
    fin_len = s.param("fin_length", 40, 120, "length")
    fin_h = s.param("fin_height", 10, 35, "height")
    end = s.param("end_zone", 10, 18, "length")
    base_t = s.param("base_thickness", 3, 8, "thickness")
    width = s.derived("width", pitch * (count - 1) + fin_t + side * 2, "width")
    length = s.derived("length", fin_len + end * 2, "length")
    base = part.plate(length=length, width=width, thickness=base_t, label=s.choice(["base_plate", "mounting_plate"])).named("base")
    body = base
    if s.chance(0.8):
        sel = s.choice(["|Z", "<Z"])
        body = part.chamfer(target=base, edges=base.edges(sel), distance=s.param("edge_chamfer", 0.8, 2.5, "offset", 0.1),
                            label="edge_chamfer").named("bevelled")
    y0 = _k(pitch, -(count - 1) / 2)
    if ribs:
        taper = s.param("fin_end_taper", 3, 10, "offset") if s.chance(0.6) else None
        for i in range(count):
            y = _k(pitch, i - (count - 1) / 2)
            wp = "XZ" if isinstance(y, int) else part.workplane(plane="XZ", offset=-y).named(f"fin_plane_{i + 1}")
            if taper is None:
                sk = part.sketch_rectangle(plane=wp, width=fin_len, height=fin_h + base_t / 2,
                                           center=(0, base_t * 0.75 + fin_h / 2))
            else:
                sk = part.sketch_polyline(plane=wp, points=[(-fin_len / 2, base_t / 2), (fin_len / 2, base_t / 2),
                                                            (fin_len / 2 - taper, base_t + fin_h),
                                                            (-fin_len / 2 + taper, base_t + fin_h)])
            sk.named(f"fin_profile_{i + 1}")
            body = part.rib(target=body, sketch=sk, thickness=fin_t,
                            label=s.choice(["cooling_fin", "stiffening_rib"])).named(f"fin_{i + 1}")
    else:
        fin = part.box(length=fin_len, width=fin_t, height=fin_h, origin=(0, y0, base_t), label="stock_block").named("fin")
        body = part.linear_pattern(target=body, tool=fin, count=count, spacing=pitch, direction="Y",
                                   label=s.choice(["fin_array", "linear_feature_pattern"])).named("fins")
        if s.chance(0.35):
            clip = s.param("clip_groove_depth", 3, 8, "depth")
            groove = part.box(length=s.param("clip_groove_width", 4, 10, "width"), width=width, height=clip * 2,
                              origin=(0, 0, base_t + fin_h - clip), label="stock_block").named("clip_groove_tool")
            body = part.cut_solid(target=body, tool=groove, label=s.choice(["clearance_cut", "cut_body"])).named("clip_groove")
    hole_d = s.param("hole_diameter", 3, 5, "diameter", 0.1)
    edge = s.param("hole_edge_margin", 5, 8, "offset")
    x = (fin_len + end) / 2
    if s.chance(0.6):
        cb_d = s.param("cbore_diameter", 6, 9, "diameter")
        cb_depth = s.param("cbore_depth", 1.5, 2.5, "depth", 0.1)
        for i, (sx, sy) in enumerate(_CORNERS):
            body = part.counterbore(target=body, face=base.top_face(), diameter=hole_d, cbore_diameter=cb_d,
                                    cbore_depth=cb_depth, position=(_k(x, sx), _k(width / 2 - edge, sy))).named(f"mount_{i + 1}")
    else:
        rows = 3 if count >= 8 and s.chance(0.5) else 2
        body = part.hole_grid(target=body, face=base.top_face(), diameter=hole_d, columns=2, rows=rows,
                              column_spacing=fin_len + end, row_spacing=(width - edge * 2) / (rows - 1),
                              label=s.choice(["bolt_grid", "hole_grid"])).named("mount_holes")
    if s.chance(0.7):
        pm = s.param("recess_margin", 3, 6, "offset")
        body = part.pocket(target=body, face=base.bottom_face(), length=fin_len - pm * 2, width=width - pm * 2,
                           depth=s.param("recess_depth", 0.5, 1.5, "depth", 0.1),
                           corner_radius=s.param("recess_corner_radius", 1, 4, "radius", 0.1) if s.chance(0.5) else 0,
                           label=s.choice(["recess", "rect_pocket"])).named("thermal_recess")
    if s.chance(0.5):
        tap_d = s.param("clamp_thread_diameter", 2.5, 4, "diameter", 0.1)
        for i, sx in enumerate((1, -1)):
            body = part.threaded_hole(target=body, face=base.bottom_face(), diameter=tap_d, pitch=tap_d * 0.1667,
                                      depth=base_t * 0.6, position=(_k(fin_len, 0.3 * sx), 0)).named(f"clamp_thread_{i + 1}")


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
        ys = [0]
    else:
        gi = s.param("gusset_inset", 5, 8 if web_hole else 12, "offset")
        ys = [depth / 2 - gi, -(depth / 2 - gi)]
    steps = []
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
    slot_ys = [0] if s.chance(0.4) else [_k(depth, 0.25), _k(depth, -0.25)]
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
                                    cbore_depth=cb_depth, position=(hole_x, _k(width, sy * 0.25))).named(f"mount_{i + 1}")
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


@template("adapter_plate", level=4, category="plate")
def adapter_plate(s: Sampler, part) -> None:
    """An adapter plate between two bolt patterns: register pocket, bore, bolt circle, counterbores and dowel grid."""
    pocket_size = s.param("pocket_size", 50, 90, "length")
    rim_x = s.param("rim_x", 20, 28, "offset")
    rim_y = s.param("rim_y", 20, 32, "offset")
    t = s.param("thickness", 8, 16, "thickness")
    length = s.derived("length", pocket_size + rim_x * 2, "length")
    width = s.derived("width", pocket_size + rim_y * 2, "width")
    plate = part.plate(length=length, width=width, thickness=t, label=s.choice(["mounting_plate", "base_plate"])).named("plate")
    body = plate
    if s.chance(0.7):
        body = part.fillet(target=body, edges=body.edges("|Z"), radius=s.param("corner_radius", 3, 8, "radius"),
                           label="corner_round").named("rounded")
    if s.chance(0.8):
        body = part.chamfer(target=body, edges=body.edges(">Z"), distance=s.param("edge_chamfer", 0.4, 1.5, "offset", 0.1),
                            label="edge_chamfer").named("edge_break")
    bc_inset = s.param("bolt_circle_inset", 5, 9, "offset")
    bolt_d = s.param("bolt_hole_diameter", 3, 5.5, "diameter")
    bore_wall = s.param("bore_wall", 3, 6, "wall", 0.1)
    bc_r = s.derived("bolt_circle_radius", pocket_size / 2 - bc_inset, "radius")
    bore_d = s.derived("bore_diameter", pocket_size - bc_inset * 2 - bolt_d - bore_wall * 2, "diameter")
    top = plate.top_face()
    margin = s.param("corner_margin", 8, 12, "offset")
    cb_d = s.param("cbore_diameter", 8, 11, "diameter")
    cb_hole = s.param("cbore_hole_diameter", 4.5, 6.5, "diameter")
    cb_depth = s.param("cbore_depth", 2, 5, "depth", 0.1)
    dowel_d = s.param("dowel_diameter", 3, 6, "diameter")
    if s.chance(0.4):
        spigot = s.param("spigot_wall", 1.5, 2.8, "wall", 0.1)
        body = part.boss(target=body, face=plate.bottom_face(), diameter=bore_d + spigot * 2,
                         height=s.param("spigot_height", 2, 5, "height", 0.1),
                         label=s.choice(["cylindrical_boss", "locating_pin"])).named("spigot")
    count = s.integer(3, 8)
    radius = s.param("pocket_corner_radius", 1, 8, "radius") if s.chance(0.7) else 0
    steps = [
        lambda bd: part.pocket(target=bd, face=top, length=pocket_size, width=pocket_size,
                               depth=s.param("pocket_depth", 1, 3, "depth", 0.1), corner_radius=radius,
                               label=s.choice(["recess", "rect_pocket"])).named("register_pocket"),
        lambda bd: part.hole(target=bd, face=top, diameter=bore_d, label="bore").named("bore"),
        lambda bd: part.bolt_circle(target=bd, face=top, diameter=bolt_d, count=count, radius=bc_r,
                                    start_angle=s.choice([0, 180 / count, 90 / count]),
                                    label=s.choice(["bolt_circle", "flange_bolt_holes"])).named("bolt_circle"),
    ]
    corners = []
    for i, (sx, sy) in enumerate(_CORNERS):
        corners.append(lambda bd, sx=sx, sy=sy, i=i: part.counterbore(
            target=bd, face=top, diameter=cb_hole, cbore_diameter=cb_d, cbore_depth=cb_depth,
            position=(_k(length / 2 - margin, sx), _k(width / 2 - margin, sy))).named(f"corner_screw_{i + 1}"))
    rows = s.integer(1, 2)
    grid = [lambda bd: part.hole_grid(target=bd, face=top, diameter=dowel_d, columns=2, rows=rows,
                                      column_spacing=length - margin * 2, row_spacing=width / 2,
                                      label=s.choice(["hole_grid", "bolt_grid"])).named("dowel_holes")]
    order = s.choice(["centre_first", "outer_first"])
    steps = steps + corners + grid if order == "centre_first" else corners + grid + steps
    for step in steps:
        body = step(body)
