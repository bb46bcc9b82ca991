"""Plate and sheet-like families of levels 1-4: wedge stock, slotted plates, washers and shims,
profile plates, service covers, irregular plates, heatsink mounts and adapter plates.

Every dependent dimension is an expression of declared parameters, and parameter ranges are chosen
so that any combination inside them keeps walls, webs and margins positive.
"""

from __future__ import annotations

from typing import Any

from cadforge.cad.part import Part
from cadforge.templates import Sampler, template
from cadforge.templates.placement import CORNERS, polar, scaled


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
                                 position=(scaled(pitch, i - (count - 1) / 2), 0), angle=90,
                                 label=label).named(f"slot_{i + 1}")
        if count == 2 and s.chance(0.6):
            part.hole(target=body, face=face, diameter=s.param("center_hole_diameter", 6, 14, "diameter"),
                      label=s.choice(["through_hole", "mounting_hole"])).named("center_hole")
    else:
        dx = length / 2 - margin - slot_len / 2
        dy = width / 2 - margin
        for i, (sx, sy) in enumerate(CORNERS):
            body = part.slot_cut(target=body, face=face, length=slot_len, width=slot_w,
                                 position=(scaled(dx, sx), scaled(dy, sy)), angle=0, label=label).named(f"slot_{i + 1}")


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


# level 3 ---------------------------------------------------------------------------------------
@template("sketch_profile_plate", level=3, category="plate")
def sketch_profile_plate(s: Sampler, part) -> None:
    """A lobed spline cam plate on a hub, or an arched lifting lug with a pin hole and base holes."""
    if s.chance(0.5):
        _cam_plate(s, part)
    else:
        _lifting_lug(s, part)


def _cam_plate(s: Sampler, part: Part) -> None:
    """The cam plate: a lobed spline outline on a hub, with a bore, lobe holes and lightening holes."""
    count = s.integer(5, 8)
    turn = s.choice([0, 15, 30, 45])
    radii = [s.param(f"lobe_radius_{i + 1}", 26, 45, "radius") for i in range(count)]
    angles = [turn + 360 * i / count for i in range(count)]
    t = s.param("thickness", 4, 12, "thickness")
    hub_r = s.param("hub_radius", 8, 11, "radius")
    hub_h = s.param("hub_projection", 2, 10, "height")
    profile = part.sketch_spline(plane="XY", points=[polar(r, ang) for r, ang in zip(radii, angles)],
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
        where: dict[str, Any] = dict(target=body, face=face, diameter=hole_d, position=polar(radii[i] - tip_inset, angles[i]))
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


def _lifting_lug(s: Sampler, part: Part) -> None:
    """The lifting lug: an arched profile with a pin hole and base holes."""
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
                                    cbore_depth=t * 0.3, position=(scaled(w / 4, sx), row_y)).named(f"base_screw_{i + 1}")
    elif layout == "slot":
        part.slot_cut(target=body, face=face, length=w * 0.4, width=base_d, position=(0, row_y),
                      label="adjustment_slot").named("base_slot")
    else:
        count, spacing = (2, w / 2) if layout == "pair" else (3, w * 0.3)
        part.hole_pattern(target=body, face=face, diameter=base_d, count=count, spacing=spacing,
                          position=(0, row_y), label="hole_row").named("base_holes")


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
        for i, (sx, sy) in enumerate(CORNERS):
            b = part.countersink(target=b, face=plate.top_face(), diameter=hole_d, csk_diameter=hole_d * 1.8,
                                 position=(scaled(length / 2 - margin, sx), scaled(width / 2 - margin, sy))).named(f"screw_{i + 1}")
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
    outline = part.sketch_polyline(plane="XY", points=[polar(r, a) for r, a in zip(radii, angles)],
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
        circle = part.sketch_circle(plane="XY", radius=hole_r, center=polar(radii[i] - inset, angles[i])).named(f"hole_profile_{i + 1}")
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
    y0 = scaled(pitch, -(count - 1) / 2)
    if ribs:
        taper = s.param("fin_end_taper", 3, 10, "offset") if s.chance(0.6) else None
        for i in range(count):
            y = scaled(pitch, i - (count - 1) / 2)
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
        for i, (sx, sy) in enumerate(CORNERS):
            body = part.counterbore(target=body, face=base.top_face(), diameter=hole_d, cbore_diameter=cb_d,
                                    cbore_depth=cb_depth, position=(scaled(x, sx), scaled(width / 2 - edge, sy))).named(f"mount_{i + 1}")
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
                                      depth=base_t * 0.6, position=(scaled(fin_len, 0.3 * sx), 0)).named(f"clamp_thread_{i + 1}")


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
    for i, (sx, sy) in enumerate(CORNERS):
        corners.append(lambda bd, sx=sx, sy=sy, i=i: part.counterbore(
            target=bd, face=top, diameter=cb_hole, cbore_diameter=cb_d, cbore_depth=cb_depth,
            position=(scaled(length / 2 - margin, sx), scaled(width / 2 - margin, sy))).named(f"corner_screw_{i + 1}"))
    rows = s.integer(1, 2)
    grid = [lambda bd: part.hole_grid(target=bd, face=top, diameter=dowel_d, columns=2, rows=rows,
                                      column_spacing=length - margin * 2, row_spacing=width / 2,
                                      label=s.choice(["hole_grid", "bolt_grid"])).named("dowel_holes")]
    order = s.choice(["centre_first", "outer_first"])
    steps = steps + corners + grid if order == "centre_first" else corners + grid + steps
    for step in steps:
        body = step(body)
