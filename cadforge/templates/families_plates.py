"""Plate and sheet-like families of levels 1-4: wedge stock, slotted plates, washers and shims,
profile plates, service covers, irregular plates, heatsink mounts and adapter plates.

Programs are written in the FllumaOne dialect: every call names its feature and its semantic type,
takes its face or edges from the feature it modifies (``target=body.top_face()``), and carries only
parameter references and counts: each dependent dimension is a declared parameter with an
expression (``hole_offset_x = length / 2 - edge_margin``). Parameter ranges are chosen so that any
combination inside them keeps walls, webs and margins positive.

Where a feature must sit on a face other than the body's top face after a raised feature was added
(the cover's screw holes beside its pad), the face is picked with a CadQuery selector string
(``faces('>Z[-2]')``: the second-highest level of faces normal to Z).
"""

from __future__ import annotations

from typing import Any

from cadforge.cad.part import Part
from cadforge.templates import Sampler, template
from cadforge.templates.placement import Coord, Point2, at, corner_points, given, polar, ring_points, row_offsets, signed


# level 1 ---------------------------------------------------------------------------------------
@template("wedge_stock", level=1, category="stock")
def wedge_stock(s: Sampler, part: Part) -> None:
    """A wedge or ramp block of stock, or a plate with one bevelled edge set."""
    if s.chance(0.6):
        length = s.param("length", 40, 160, "overall_length")
        width = s.param("width", 15, 100, "overall_width")
        height = s.param("height", 8, 60, "overall_height")
        top: Coord = 0  # a ridge
        if not s.chance(0.35):
            top = s.derived("top_length", length - s.param("ramp_run", 10, 36, "ramp_length"), "top_length")
        part.wedge(name="wedge", size=[length, width, height], ltx=top, semantic_type=s.choice(["wedge_block", "ramp_block"]))
        return
    length = s.param("length", 30, 160, "overall_length")
    width = s.param("width", 20, 100, "overall_width")
    thickness = s.param("thickness", 3, 20, "thickness")
    stock = part.plate(name="plate", width=length, height=width, thickness=thickness,
                       semantic_type=s.choice(["base_plate", "cover_plate"]))
    if s.chance(0.5):
        part.chamfer(name="bevel", target=stock.edges("|Z"), distance=s.param("corner_chamfer", 1, 8, "chamfer_distance"),
                     semantic_type="corner_chamfer")
    else:
        part.chamfer(name="bevel", target=stock.edges(">Z"), distance=s.param("edge_chamfer", 0.5, 2.5, "chamfer_distance", 0.1),
                     semantic_type=s.choice(["edge_chamfer", "lead_in_chamfer"]))


# level 2 ---------------------------------------------------------------------------------------
@template("slotted_plate", level=2, category="plate")
def slotted_plate(s: Sampler, part: Part) -> None:
    """An adjustment plate with obround slots in a row or at its corners, optionally rounded and edge-broken."""
    length = s.param("length", 80, 200, "overall_length")
    width = s.param("width", 45, 110, "overall_width")
    t = s.param("thickness", 3, 12, "thickness")
    row = s.chance(0.55)  # a row of slots across the plate (the plate's length then runs along Y), or four corner slots
    size: dict[str, Any] = {"width": width, "height": length} if row else {"width": length, "height": width}
    body = part.plate(name="plate", **size, thickness=t, semantic_type=s.choice(["base_plate", "mounting_plate"]))
    if s.chance(0.6):
        body = part.fillet(name="rounded", target=body.edges("|Z"), radius=s.param("corner_radius", 2, 8, "corner_radius"),
                           semantic_type="corner_round")
    if s.chance(0.35):
        body = part.chamfer(name="edge_break", target=body.edges(">Z"),
                            distance=s.param("edge_chamfer", 0.3, 1.0, "chamfer_distance", 0.05), semantic_type="edge_chamfer")
    slot_w = s.param("slot_width", 4, 8, "slot_width")
    slot_len = s.param("slot_length", 6, 18, "slot_length")
    margin = s.param("edge_margin", 10, 16, "edge_margin")
    label = s.choice(["adjustment_slot", "slot_cutout"])
    if row:
        count = s.integer(2, 4)
        pitch = s.derived("slot_pitch", (length - margin * 2) / (count - 1), "slot_spacing")
        for i, y in enumerate(row_offsets(s, "slot_offset", pitch, count, "slot_offset")):
            body = part.slot_cut(name=f"slot_{i + 1}", target=body.top_face(), length=slot_len, width=slot_w, **at([0, y]),
                                 semantic_type=label)
        if count == 2 and s.chance(0.6):
            part.hole(name="center_hole", target=body.top_face(), diameter=s.param("center_hole_diameter", 6, 14, "hole_diameter"),
                      semantic_type=s.choice(["through_hole", "center_hole"]))
        return
    dx = s.derived("slot_offset_x", length / 2 - margin - slot_len / 2, "slot_offset")
    dy = s.derived("slot_offset_y", width / 2 - margin, "slot_offset")
    for i, spot in enumerate(corner_points(dx, dy)):
        body = part.slot_cut(name=f"slot_{i + 1}", target=body.top_face(), length=slot_len, width=slot_w, position=spot,
                             semantic_type=label)


@template("washer_shim", level=2, category="spacer")
def washer_shim(s: Sampler, part: Part) -> None:
    """A flat washer or shim ring, optionally bevelled, tabbed, split or drilled on a bolt circle."""
    holes = s.chance(0.45)
    split = s.chance(0.35)
    tab = s.chance(0.35)
    inner = s.param("inner_radius", 4 if holes else 2.5, 20, "inner_radius")
    ring = s.param("ring_width", 6 if holes else 3, 16, "ring_width")
    outer = s.derived("outer_radius", inner + ring, "outer_radius")
    t = s.param("thickness", 0.8, 6, "thickness", 0.1)
    profile = part.sketch_annulus(name="ring_profile", outer_radius=outer, inner_radius=inner, semantic_type="annulus_profile")
    washer = part.extrude(name="washer", profile=profile, height=t, semantic_type=s.choice(["washer_body", "shim_ring"]))
    body = washer
    edge = s.choice(["none", "chamfer", "chamfer", "fillet"])
    if edge == "chamfer":
        body = part.chamfer(name="bevelled", target=washer.edges(">Z"),
                            distance=s.param("edge_chamfer", 0.15, 0.6, "chamfer_distance", 0.05),
                            semantic_type=s.choice(["edge_chamfer", "lead_in_chamfer"]))
    elif edge == "fillet":
        body = part.fillet(name="rounded", target=washer.edges(">Z"), radius=s.param("edge_radius", 0.15, 0.6, "fillet_radius", 0.05),
                           semantic_type="edge_fillet")
    if tab:
        tab_w = s.param("tab_width", 3, 8, "tab_width")
        tab_len = s.param("tab_length", 3, 10, "tab_length")
        span = s.derived("tab_span", ring / 2 + tab_len, "tab_length")
        reach = s.derived("tab_center_offset", inner + ring * 0.75 + tab_len / 2, "tab_offset")
        tab_profile = part.sketch_rectangle(name="tab_profile", width=tab_w, height=span, center=[0, -reach],
                                            semantic_type="tab_profile")
        ear = part.extrude(name="tab", profile=tab_profile, height=t, semantic_type=s.choice(["mounting_ear", "tab_body"]))
        body = part.boolean_join(name="tabbed_washer", target=body, tool=ear, semantic_type="joined_tab")
    if split:
        gap = s.param("split_gap", 0.6, 2.0, "gap_width", 0.1)
        split_len = s.derived("split_length", outer + ring / 2 - inner / 2, "gap_length")
        split_y = s.derived("split_center_offset", inner / 4 + outer / 2 + ring / 4, "gap_offset")
        split_profile = part.sketch_rectangle(name="split_profile", width=gap, height=split_len, center=[0, split_y],
                                              semantic_type="gap_profile")
        body = part.profile_cut_on_face(name="split", target=body.top_face(), profile=split_profile, depth=t, semantic_type="split_gap")
    if holes:
        count = s.integer(3, 6 if split else 8)
        start = 90 + 180 / count if split else s.choice([0, 90 + 180 / count])
        circle_r = s.derived("hole_circle_radius", inner + ring / 2, "bolt_circle_radius")
        part.hole_pattern(name="bolt_holes", target=body.top_face(), radius=s.param("hole_radius", 0.75, 1.5, "hole_radius", 0.05),
                          depth="through", positions=ring_points(s, "hole_circle_offset", circle_r, count, start, "hole_offset"),
                          semantic_type=s.choice(["bolt_circle", "flange_bolt_holes"]))


# level 3 ---------------------------------------------------------------------------------------
@template("sketch_profile_plate", level=3, category="plate")
def sketch_profile_plate(s: Sampler, part: Part) -> None:
    """A lobed spline cam plate on a hub, or an arched lifting lug with a pin hole and base holes."""
    if s.chance(0.5):
        _cam_plate(s, part)
    else:
        _lifting_lug(s, part)


def _cam_plate(s: Sampler, part: Part) -> None:
    """The cam plate: a lobed spline outline on a hub, with a bore, lobe holes and lightening holes."""
    count = s.integer(5, 8)
    # a turn that puts no lobe on an axis (a point on an axis would carry a literal 0)
    turn = s.choice([a for a in (10, 15, 20, 30, 40) if all((a + 360 * i / count) % 90 for i in range(count))])
    radii = [s.param(f"lobe_radius_{i + 1}", 26, 45, "lobe_radius") for i in range(count)]
    angles = [turn + 360 * i / count for i in range(count)]
    t = s.param("thickness", 4, 12, "thickness")
    hub_r = s.param("hub_radius", 8, 11, "hub_radius")
    hub_h = s.param("hub_projection", 2, 10, "hub_height")
    points = [polar(s, f"lobe_tip_{i + 1}", r, a, "lobe_offset") for i, (r, a) in enumerate(zip(radii, angles))]
    # the hub stands on z = 0 and projects below the plate, which is sketched on a plane raised by the projection
    plane = part.workplane(name="plate_plane", plane="XY", offset=hub_h, semantic_type="plate_plane")
    profile = part.sketch_spline(name="outline", plane=plane, points=points, semantic_type=s.choice(["spline_profile", "organic_profile"]))
    plate = part.extrude(name="cam_plate", profile=profile, height=t, semantic_type="cam_plate")
    hub_len = s.derived("hub_length", t + hub_h, "hub_length")
    hub = part.cylinder(name="hub", radius=hub_r, height=hub_len, semantic_type=s.choice(["hub_body", "shaft_body"]))
    if s.chance(0.5):
        hub = part.chamfer(name="hub_chamfered", target=hub.edges("<Z"), distance=s.param("hub_chamfer", 0.4, 1.2, "chamfer_distance", 0.1),
                           semantic_type="edge_chamfer")
    body = part.boolean_join(name="cam", target=plate, tool=hub, semantic_type=s.choice(["joined_body", "cam_with_hub"]))
    bore_d = s.param("bore_diameter", 4, 9.5, "bore_diameter")
    body = part.hole(name="bore", target=body.top_face(), diameter=bore_d, semantic_type="bore")
    if s.chance(0.5):
        depth = s.param("keyway_depth", 1, 2, "keyway_depth", 0.1)
        key = part.sketch_rectangle(name="keyway_profile", width=s.derived("keyway_span", depth * 2, "keyway_length"),
                                    height=s.param("keyway_width", 1.5, 3, "keyway_width", 0.1),
                                    center=[s.derived("keyway_offset", bore_d / 2, "keyway_offset"), 0], semantic_type="keyway_profile")
        body = part.profile_cut_on_face(name="keyway", target=body.top_face(), profile=key, depth=hub_len, semantic_type="keyway")
    tip_inset = s.param("tip_inset", 7, 9, "hole_inset")
    kind = s.choice(["hole", "countersink", "counterbore"])
    step = 1 if count < (6 if kind != "hole" else 7) else 2
    lobes = range(0, count - (count % 2 if step == 2 else 0), step)
    spots = [polar(s, f"lobe_hole_{i + 1}", radii[i] - tip_inset, angles[i], "hole_offset") for i in lobes]
    if kind == "hole":
        lobe_r = s.param("lobe_hole_radius", 1.5, 2.5, "hole_radius", 0.1)
        body = part.hole_pattern(name="lobe_holes", target=body.top_face(), radius=lobe_r, depth="through", positions=spots,
                                 semantic_type=s.choice(["mounting_hole", "lobe_hole"]))
    else:
        hole_d = s.param("lobe_hole_diameter", 3, 5, "hole_diameter")
        if kind == "counterbore":
            cb_d = s.param("lobe_cbore_diameter", 6, 7.5, "counterbore_diameter")
            cb_depth = s.param("lobe_cbore_depth", 1, 2.5, "counterbore_depth", 0.1)
        else:
            csk_d = s.derived("lobe_csk_diameter", hole_d * 1.8, "countersink_diameter")
        for i, spot in zip(lobes, spots):
            if kind == "countersink":
                body = part.countersink(name=f"lobe_hole_{i + 1}", target=body.top_face(), diameter=hole_d, csk_diameter=csk_d,
                                        position=spot, semantic_type="countersunk_hole")
            else:
                body = part.counterbore(name=f"lobe_hole_{i + 1}", target=body.top_face(), diameter=hole_d, cbore_diameter=cb_d,
                                        cbore_depth=cb_depth, position=spot, semantic_type="counterbored_hole")
    if s.chance(0.6):
        part.bolt_circle(name="lightening_holes", target=body.top_face(),
                         diameter=s.param("lightening_diameter", 3, 5, "hole_diameter", 0.1), count=count,
                         radius=s.param("lightening_radius", 15.5, 17.5, "bolt_circle_radius", 0.1),
                         start_angle=round(turn + 180 / count, 4), semantic_type="lightening_hole")


def _lifting_lug(s: Sampler, part: Part) -> None:
    """The lifting lug: an arched profile (base on y = 0) with base holes, then a pin hole, maybe in a boss."""
    w = s.param("width", 44, 90, "overall_width")
    h = s.param("shoulder_height", 30, 60, "shoulder_height")
    rise = s.param("arc_rise", 12, 20, "arc_height")
    t = s.param("thickness", 5, 16, "thickness")
    profile = part.sketch_arc_profile(name="lug_profile", width=w, height=h, arc_height=rise, semantic_type="arched_profile")
    lug = part.extrude(name="lug", profile=profile, height=t, semantic_type=s.choice(["lug_plate", "extruded_profile_body"]))
    body = lug
    dress = s.choice(["chamfer", "fillet", "none"])
    if dress == "chamfer":
        body = part.chamfer(name="base_bevel", target=lug.edges("<Y"), distance=s.param("base_chamfer", 0.5, 1.5, "chamfer_distance", 0.1),
                            semantic_type="edge_chamfer")
    elif dress == "fillet":
        body = part.fillet(name="base_rounded", target=lug.edges("<Y"), radius=s.param("base_edge_radius", 0.5, 1.5, "fillet_radius", 0.1),
                           semantic_type=s.choice(["edge_fillet", "blend_fillet"]))
    pin_d = s.param("pin_diameter", 6, 14, "pin_diameter")
    boss = s.chance(0.4)
    inset = s.param("base_hole_inset", 7, 11, "hole_inset")
    layout = s.choice(["pair", "triple", "slot", "counterbored"])
    if layout == "counterbored":
        base_d = s.param("base_hole_diameter", 4, 7, "hole_diameter")
        extra = s.param("base_cbore_extra", 2.5, 4, "counterbore_step", 0.1)
        cb_d = s.derived("base_cbore_diameter", base_d + extra, "counterbore_diameter")
        cb_depth = s.derived("base_cbore_depth", t * 0.3, "counterbore_depth")
        x = s.derived("base_hole_offset", w / 4, "hole_offset")
        for i, sx in enumerate((1, -1)):
            body = part.counterbore(name=f"base_screw_{i + 1}", target=body.top_face(), diameter=base_d, cbore_diameter=cb_d,
                                    cbore_depth=cb_depth, position=[signed(x, sx), inset], semantic_type="counterbored_hole")
    elif layout == "slot":
        body = part.slot_cut(name="base_slot", target=body.top_face(), length=s.derived("base_slot_length", w * 0.4, "slot_length"),
                             width=s.param("base_slot_width", 4, 7, "slot_width"), position=[0, inset], semantic_type="adjustment_slot")
    else:
        x = s.derived("base_hole_offset", w * (0.25 if layout == "pair" else 0.3), "hole_offset")
        spots: list[Point2] = [[-x, inset], [x, inset]] if layout == "pair" else [[-x, inset], [0, inset], [x, inset]]
        body = part.hole_pattern(name="base_holes", target=body.top_face(), radius=s.param("base_hole_radius", 2, 3.5, "hole_radius", 0.1),
                                 depth="through", positions=spots, semantic_type="mounting_hole")
    pin: Point2 = [0, h]
    if boss:
        boss_wall = s.param("boss_wall", 3, 4.5, "wall_thickness", 0.1)
        boss_d = s.derived("boss_diameter", pin_d + boss_wall * 2, "boss_diameter")
        body = part.boss(name="pin_boss", target=body.top_face(), diameter=boss_d,
                         height=s.param("boss_height", 2, 6, "boss_height"), position=pin,
                         semantic_type=s.choice(["cylindrical_boss", "pin_boss"]))
    if not boss and s.chance(0.5):
        part.counterbore(name="pin_hole", target=body.top_face(), diameter=pin_d,
                         cbore_diameter=s.derived("pin_cbore_diameter", pin_d + s.param("bushing_recess", 3, 6, "counterbore_step"),
                                                  "counterbore_diameter"),
                         cbore_depth=s.param("recess_depth", 1, 3, "counterbore_depth", 0.1), position=pin, semantic_type="bushing_seat")
    else:
        part.hole(name="pin_hole", target=body.top_face(), diameter=pin_d, position=pin, semantic_type="pin_bore")


@template("face_feature_cover", level=3, category="cover")
def face_feature_cover(s: Sampler, part: Part) -> None:
    """A service cover: a plate with a raised pad sketched on its face, a window cut through it and screw holes."""
    length = s.param("length", 110, 200, "overall_length")
    width = s.param("width", 60, 100, "overall_width")
    t = s.param("thickness", 2.5, 8, "thickness", 0.1)
    margin = s.param("hole_margin", 6, 10, "edge_margin")
    hole_d = s.param("hole_diameter", 3, 6, "hole_diameter")
    pad_inset = s.param("pad_inset", 14, 22, "pad_inset")
    pad_h = s.param("pad_height", 2, 6, "pad_height")
    frame = s.param("frame_width", 3, 8, "frame_width")
    body = part.plate(name="cover", width=length, height=width, thickness=t,
                      semantic_type=s.choice(["cover_plate", "cover_plate", "base_plate"]))
    if s.chance(0.6):
        body = part.fillet(name="rounded", target=body.edges("|Z"), radius=s.param("corner_radius", 2, 6, "corner_radius"),
                           semantic_type="corner_round")
    pad_len = s.derived("pad_length", length - pad_inset * 2, "pad_length")
    pad_w = s.derived("pad_width", width - pad_inset * 2, "pad_width")
    hole_x = s.derived("hole_offset_x", length / 2 - margin, "hole_offset")
    hole_y = s.derived("hole_offset_y", width / 2 - margin, "hole_offset")
    grid = s.chance(0.6)
    holes_first = s.chance(0.4)
    if holes_first:
        body = _cover_holes(s, part, body, None, grid, hole_d, hole_x, hole_y)
    outline = part.sketch_on_face(name="pad_outline", target=body.top_face(), profile="rectangle", width=pad_len, height=pad_w,
                                  semantic_type="pad_sketch")
    body = part.extrude_on_face(name="pad", target=body.top_face(), sketch=outline, height=pad_h, operation="join",
                                semantic_type=s.choice(["raised_pad", "raised_boss"]))
    if s.chance(0.4):
        body = part.chamfer(name="pad_bevel", target=body.edges(">Z"), distance=s.param("pad_chamfer", 0.3, 1, "chamfer_distance", 0.05),
                            semantic_type="edge_chamfer")
    window = s.choice(["rect", "rounded", "circle", "slot"])
    if window == "rect":
        window_len = s.derived("window_length", pad_len - frame * 2, "window_length")
        window_w = s.derived("window_width", pad_w - frame * 2, "window_width")
        sk = part.sketch_on_face(name="window_profile", target=body.top_face(), profile="rectangle", width=window_len, height=window_w,
                                 semantic_type="window_sketch")
    else:
        plane = part.workplane_on_face(name="pad_plane", target=body.top_face(), semantic_type="pad_workplane")
        if window == "rounded":
            sk = part.sketch_rounded_rectangle(name="window_profile", plane=plane,
                                               width=s.derived("window_length", pad_len - frame * 2, "window_length"),
                                               height=s.derived("window_width", pad_w - frame * 2, "window_width"),
                                               corner_radius=s.param("window_corner_radius", 1, 4, "corner_radius", 0.1),
                                               semantic_type="window_profile")
        elif window == "circle":
            window_r = s.derived("window_radius", pad_w / 2 - frame, "window_radius")
            sk = part.sketch_circle(name="window_profile", plane=plane, radius=window_r, semantic_type="window_profile")
        else:
            slot_len = s.derived("window_slot_length", pad_len - pad_w, "window_length")
            sk = part.sketch_slot(name="window_profile", plane=plane, length=slot_len,
                                  width=s.derived("window_width", pad_w - frame * 2, "window_width"),
                                  semantic_type="window_profile")
    if s.chance(0.7):
        body = part.extrude_on_face(name="window", target=body.top_face(), sketch=sk, operation="cut", semantic_type="window_cutout")
    else:
        recess = s.param("recess_depth", 0.5, 2, "recess_depth", 0.1)
        body = part.extrude_on_face(name="window", target=body.top_face(), sketch=sk,
                                    depth=s.derived("window_depth", pad_h + recess, "window_depth"), operation="cut",
                                    semantic_type="face_recess")
    if not holes_first:
        _cover_holes(s, part, body, ">Z[-2]", grid, hole_d, hole_x, hole_y)


def _cover_holes(s: Sampler, part: Part, body, selector: str | None, grid: bool, hole_d: Coord, hole_x: Coord, hole_y: Coord):
    """The cover's screw holes on the plate's top face (``body.top_face()``, or ``body.faces(selector)`` beside a pad)."""
    def face(bd):
        return bd.top_face() if selector is None else bd.faces(selector)

    if grid:
        cols = s.integer(2, 3)
        return part.hole_grid(name="screw_holes", target=face(body), diameter=hole_d, columns=cols, rows=2,
                              column_spacing=s.derived("hole_pitch_x", hole_x * 2 / (cols - 1), "hole_spacing"),
                              row_spacing=s.derived("hole_pitch_y", hole_y * 2, "hole_spacing"),
                              semantic_type=s.choice(["hole_grid", "bolt_grid"]))
    csk_d = s.derived("csk_diameter", hole_d * 1.8, "countersink_diameter")
    for i, spot in enumerate(corner_points(hole_x, hole_y)):
        body = part.countersink(name=f"screw_{i + 1}", target=face(body), diameter=hole_d, csk_diameter=csk_d, position=spot,
                                semantic_type="countersunk_hole")
    return body


@template("irregular_profile_part", level=3, category="plate")
def irregular_profile_part(s: Sampler, part: Part) -> None:
    """An irregular polygonal plate with a central cutout and holes on a ring, cut from sketches."""
    count = s.integer(5, 9)
    turn = s.rng.uniform(0, 360 / count)
    angles = [round(turn + 360 * (i + s.rng.uniform(-0.18, 0.18)) / count, 2) for i in range(count)]
    radii = [s.param(f"vertex_radius_{i + 1}", 38, 62, "vertex_radius") for i in range(count)]
    t = s.param("thickness", 3, 12, "thickness")
    points = [polar(s, f"vertex_{i + 1}", r, a, "vertex_offset") for i, (r, a) in enumerate(zip(radii, angles))]
    outline = part.sketch_polygon(name="outline", points=points, closed=True, semantic_type="irregular_profile")
    body = part.extrude(name="plate", profile=outline, height=t, semantic_type=s.choice(["extruded_plate", "profile_plate"]))
    dress = s.choice(["none", "fillet", "chamfer"])
    if dress == "fillet":
        body = part.fillet(name="dressed", target=body.edges("|Z"), radius=s.param("corner_radius", 1, 3, "corner_radius", 0.1),
                           semantic_type=s.choice(["corner_round", "edge_fillet"]))
    elif dress == "chamfer":
        body = part.chamfer(name="dressed", target=body.edges("|Z"), distance=s.param("corner_chamfer", 1, 3, "chamfer_distance", 0.1),
                            semantic_type="corner_chamfer")
    shape = s.choice(["circle", "rect", "polygon", "slot"])
    angle = s.choice({"circle": [0], "rect": [0, 30, 45], "polygon": [0, 15, 30], "slot": [0, 45, 90]}[shape])
    turned = given(angle=angle or None)
    if shape == "circle":
        cut = part.sketch_circle(name="cutout_profile", radius=s.param("cutout_radius", 6, 14, "cutout_radius"),
                                 semantic_type="circle_profile")
    elif shape == "rect":
        cut = part.sketch_rectangle(name="cutout_profile", width=s.param("cutout_width", 8, 19, "cutout_width"),
                                    height=s.param("cutout_height", 8, 19, "cutout_height"), **turned, semantic_type="rectangle_profile")
    elif shape == "polygon":
        cut = part.sketch_regular_polygon(name="cutout_profile", sides=s.choice([3, 5, 6]),
                                          diameter=s.param("cutout_diameter", 12, 28, "cutout_diameter"), **turned,
                                          semantic_type="polygon_profile")
    else:
        cut = part.sketch_slot(name="cutout_profile", length=s.param("cutout_length", 4, 12, "cutout_length"),
                               width=s.param("cutout_width", 6, 12, "cutout_width"), **turned, semantic_type="slot_profile")
    body = part.profile_cut_on_face(name="cutout", target=body.top_face(), profile=cut, depth=t,
                                    semantic_type=s.choice(["profile_cutout", "lightening_cut"]))
    inset = s.param("hole_inset", 13, 17, "hole_inset")
    hole_r = s.param("hole_radius", 1.8, 3, "hole_radius", 0.1)
    step = s.choice([1, 2]) if count >= 6 else 1
    for i in range(0, count - (count % 2 if step == 2 else 0), step):
        centre = polar(s, f"hole_{i + 1}", radii[i] - inset, angles[i], "hole_offset")
        circle = part.sketch_circle(name=f"hole_profile_{i + 1}", radius=hole_r, center=centre, semantic_type="hole_profile")
        body = part.profile_cut_on_face(name=f"hole_{i + 1}", target=body.top_face(), profile=circle, depth=t, semantic_type="through_hole")


# level 4 ---------------------------------------------------------------------------------------
@template("ribbed_heatsink_mount", level=4, category="heatsink")
def ribbed_heatsink_mount(s: Sampler, part: Part) -> None:
    """A finned heatsink mount: a drilled base plate with patterned fins or rib fins, a thermal recess and clamp taps."""
    ribs = s.chance(0.4)
    count = s.integer(3, 5) if ribs else s.integer(5, 12)
    fin_t = s.param("fin_thickness", 2, 4, "fin_thickness", 0.1) if ribs else s.param("fin_thickness", 1.2, 3, "fin_thickness", 0.1)
    pitch = s.param("fin_pitch", 8, 16, "fin_spacing") if ribs else s.param("fin_pitch", 5, 10, "fin_spacing")
    side = s.param("side_margin", 3, 8, "edge_margin") if ribs else s.param("side_margin", 2, 6, "edge_margin")
    fin_len = s.param("fin_length", 40, 120, "fin_length")
    fin_h = s.param("fin_height", 10, 35, "fin_height")
    end = s.param("end_zone", 10, 18, "end_margin")
    base_t = s.param("base_thickness", 3, 8, "thickness")
    width = s.derived("width", pitch * (count - 1) + fin_t + side * 2, "overall_width")
    length = s.derived("length", fin_len + end * 2, "overall_length")
    body = part.plate(name="base", width=length, height=width, thickness=base_t, semantic_type=s.choice(["base_plate", "mounting_plate"]))
    if s.chance(0.8):
        body = part.chamfer(name="bevelled", target=body.edges(s.choice(["|Z", "<Z"])),
                            distance=s.param("edge_chamfer", 0.8, 2.5, "chamfer_distance", 0.1), semantic_type="edge_chamfer")
    body = _heatsink_mount_holes(s, part, body, count, fin_len, end, width)  # drilled before the fins rise above the base
    if ribs:
        body = _rib_fins(s, part, body, count, pitch, fin_t, fin_len, fin_h, base_t)
    else:
        fin = part.box(name="fin", length=fin_len, width=fin_t, height=fin_h, semantic_type="fin_blank")
        start_y = s.derived("fin_start_y", pitch * ((count - 1) / 2), "fin_offset")
        fin_z = s.derived("fin_center_z", base_t + fin_h / 2, "fin_offset")  # a box is centred on the origin
        fin = part.translate(name="fin_place", target=fin, offset=[0, -start_y, fin_z], semantic_type="fin_placement")
        fins = part.linear_pattern(name="fins", target=fin, count=count, step=[0, pitch, 0],
                                   semantic_type=s.choice(["fin_array", "linear_array"]))
        body = part.boolean_join(name="finned_base", target=body, tool=fins, semantic_type="fin_union")
        if s.chance(0.35):
            # sunk from the fins' common top plane across every fin
            groove_w = s.param("clip_groove_width", 4, 10, "groove_width")
            body = part.rectangular_pocket(name="clip_groove", target=body.top_face(), length=groove_w, width=width,
                                           depth=s.param("clip_groove_depth", 3, 8, "groove_depth"),
                                           semantic_type=s.choice(["clearance_cut", "clip_groove"]))
    if s.chance(0.7):
        pm = s.param("recess_margin", 3, 6, "recess_margin")
        corner = given(corner_radius=s.param("recess_corner_radius", 1, 4, "corner_radius", 0.1) if s.chance(0.5) else None)
        body = part.rectangular_pocket(name="thermal_recess", target=body.bottom_face(),
                                       length=s.derived("recess_length", fin_len - pm * 2, "pocket_length"),
                                       width=s.derived("recess_width", width - pm * 2, "pocket_width"),
                                       depth=s.param("recess_depth", 0.5, 1.5, "pocket_depth", 0.1), **corner,
                                       semantic_type=s.choice(["thermal_recess", "pocket"]))
    if s.chance(0.5):
        tap_d = s.param("clamp_thread_diameter", 2.5, 4, "thread_major_diameter", 0.1)
        tap_pitch = s.derived("clamp_thread_pitch", tap_d * 0.1667, "thread_pitch")
        tap_depth = s.derived("clamp_thread_depth", base_t * 0.6, "thread_depth")
        x = s.derived("clamp_thread_offset_x", fin_len * 0.3, "thread_offset")
        y = s.derived("clamp_thread_offset_y", width * 0.25, "thread_offset")
        for i, sign in enumerate((1, -1)):  # a diagonal pair
            body = part.threaded_hole_on_face(name=f"clamp_thread_{i + 1}", target=body.bottom_face(), major_diameter=tap_d,
                                              pitch=tap_pitch, depth=tap_depth, offset=[signed(x, sign), signed(y, sign)],
                                              semantic_type="threaded_hole")


def _heatsink_mount_holes(s: Sampler, part: Part, body, count: int, fin_len, end, width):
    """Four corner counterbores or a 2 x n grid of mounting holes in the base's end zones."""
    hole_d = s.param("hole_diameter", 3, 5, "hole_diameter", 0.1)
    edge = s.param("hole_edge_margin", 5, 8, "edge_margin")
    if s.chance(0.6):
        cb_d = s.param("cbore_diameter", 6, 9, "counterbore_diameter")
        cb_depth = s.param("cbore_depth", 1.5, 2.5, "counterbore_depth", 0.1)
        x = s.derived("hole_offset_x", (fin_len + end) / 2, "hole_offset")
        y = s.derived("hole_offset_y", width / 2 - edge, "hole_offset")
        for i, spot in enumerate(corner_points(x, y)):
            body = part.counterbore(name=f"mount_{i + 1}", target=body.top_face(), diameter=hole_d, cbore_diameter=cb_d,
                                    cbore_depth=cb_depth, position=spot, semantic_type="counterbored_hole")
        return body
    rows = 3 if count >= 8 and s.chance(0.5) else 2
    x = s.derived("hole_offset_x", (fin_len + end) / 2, "hole_offset")
    ys = row_offsets(s, "hole_offset_y", s.derived("hole_pitch_y", (width - edge * 2) / (rows - 1), "hole_spacing"), rows, "hole_offset")
    return part.hole_pattern(name="mount_holes", target=body.top_face(), radius=s.derived("hole_radius", hole_d / 2, "hole_radius"),
                             depth="through", positions=[[signed(x, sx), y] for y in ys for sx in (-1, 1)],
                             semantic_type=s.choice(["bolt_grid", "mounting_hole"]))


def _rib_fins(s: Sampler, part: Part, body, count: int, pitch, fin_t, fin_len, fin_h, base_t):
    """Fins as ribs: one XZ profile per fin (a rectangle, or a trapezoid with tapered ends), rib-joined to the base."""
    half = s.derived("fin_half_length", fin_len / 2, "fin_half_length")
    root = s.derived("fin_root_z", base_t / 2, "fin_root_height")  # rooted inside the base
    tip = s.derived("fin_tip_z", base_t + fin_h, "fin_tip_height")
    tip_x = s.derived("fin_tip_half_length", fin_len / 2 - s.param("fin_end_taper", 3, 10, "fin_taper"), "fin_half_length") if s.chance(
        0.6) else half
    corners: list[Point2] = [[-half, root], [half, root], [tip_x, tip], [-tip_x, tip]]  # a rectangle, or tapered at the ends
    for i, y in enumerate(row_offsets(s, "fin_offset", pitch, count, "fin_offset")):
        plane = "XZ" if isinstance(y, int) else part.workplane(name=f"fin_plane_{i + 1}", plane="XZ", offset=signed(y, -1),
                                                               semantic_type="fin_plane")
        sk = part.sketch_polygon(name=f"fin_profile_{i + 1}", plane=plane, points=corners, closed=True, semantic_type="fin_profile")
        body = part.rib(name=f"fin_{i + 1}", target=body, sketch=sk, thickness=fin_t,
                        semantic_type=s.choice(["cooling_fin", "stiffening_rib"]))
    return body


@template("adapter_plate", level=4, category="plate")
def adapter_plate(s: Sampler, part: Part) -> None:
    """An adapter plate between two bolt patterns: register pocket, bore, bolt circle, counterbores and dowel grid."""
    pocket_size = s.param("pocket_size", 50, 90, "pocket_length")
    rim_x = s.param("rim_x", 20, 28, "rim_width")
    rim_y = s.param("rim_y", 20, 32, "rim_width")
    t = s.param("thickness", 8, 16, "thickness")
    length = s.derived("length", pocket_size + rim_x * 2, "overall_length")
    width = s.derived("width", pocket_size + rim_y * 2, "overall_width")
    body = part.plate(name="plate", width=length, height=width, thickness=t, semantic_type=s.choice(["mounting_plate", "base_plate"]))
    if s.chance(0.7):
        body = part.fillet(name="rounded", target=body.edges("|Z"), radius=s.param("corner_radius", 3, 8, "corner_radius"),
                           semantic_type="corner_round")
    if s.chance(0.8):
        body = part.chamfer(name="edge_break", target=body.edges(">Z"), distance=s.param("edge_chamfer", 0.4, 1.5, "chamfer_distance", 0.1),
                            semantic_type="edge_chamfer")
    bc_inset = s.param("bolt_circle_inset", 5, 9, "bolt_circle_inset")
    bolt_d = s.param("bolt_hole_diameter", 3, 5.5, "hole_diameter")
    bore_wall = s.param("bore_wall", 3, 6, "wall_thickness", 0.1)
    bc_r = s.derived("bolt_circle_radius", pocket_size / 2 - bc_inset, "bolt_circle_radius")
    bore_d = s.derived("bore_diameter", pocket_size - bc_inset * 2 - bolt_d - bore_wall * 2, "bore_diameter")
    margin = s.param("corner_margin", 8, 12, "edge_margin")
    cb_d = s.param("cbore_diameter", 8, 11, "counterbore_diameter")
    cb_hole = s.param("cbore_hole_diameter", 4.5, 6.5, "hole_diameter")
    cb_depth = s.param("cbore_depth", 2, 5, "counterbore_depth", 0.1)
    dowel_r = s.param("dowel_radius", 1.5, 3, "dowel_radius", 0.1)
    if s.chance(0.4):
        spigot = s.param("spigot_wall", 1.5, 2.8, "wall_thickness", 0.1)
        spigot_d = s.derived("spigot_diameter", bore_d + spigot * 2, "spigot_diameter")
        body = part.boss(name="spigot", target=body.bottom_face(), diameter=spigot_d,
                         height=s.param("spigot_height", 2, 5, "spigot_height", 0.1),
                         semantic_type=s.choice(["locating_spigot", "round_boss"]))
    count = s.integer(3, 8)
    corner = given(corner_radius=s.param("pocket_corner_radius", 1, 8, "corner_radius") if s.chance(0.7) else None)
    start = s.choice([0, 180 / count, 90 / count])
    turn = {"start_angle": round(start, 4)} if start else {}
    corner_x = s.derived("corner_hole_offset_x", length / 2 - margin, "hole_offset")
    corner_y = s.derived("corner_hole_offset_y", width / 2 - margin, "hole_offset")
    rows = s.integer(1, 2)

    def register(bd):
        return part.rectangular_pocket(name="register_pocket", target=bd.top_face(), length=pocket_size, width=pocket_size,
                                       depth=s.param("pocket_depth", 1, 3, "pocket_depth", 0.1), **corner,
                                       semantic_type=s.choice(["register_pocket", "pocket"]))

    def bore(bd):
        return part.hole(name="bore", target=bd.top_face(), diameter=bore_d, semantic_type="bore")

    def circle(bd):
        return part.bolt_circle(name="bolt_circle", target=bd.top_face(), diameter=bolt_d, count=count, radius=bc_r, **turn,
                                semantic_type=s.choice(["bolt_circle", "flange_bolt_holes"]))

    def corners(bd):
        for i, spot in enumerate(corner_points(corner_x, corner_y)):
            bd = part.counterbore(name=f"corner_screw_{i + 1}", target=bd.top_face(), diameter=cb_hole, cbore_diameter=cb_d,
                                  cbore_depth=cb_depth, position=spot, semantic_type="counterbored_hole")
        return bd

    def dowels(bd):
        if rows == 1:
            spots: list[Point2] = [[-corner_x, 0], [corner_x, 0]]
        else:
            spots = corner_points(corner_x, s.derived("dowel_offset_y", width / 4, "hole_offset"))
        return part.hole_pattern(name="dowel_holes", target=bd.top_face(), radius=dowel_r, depth="through", positions=spots,
                                 semantic_type="dowel_holes")

    steps = [register, bore, circle, corners, dowels] if s.choice(["centre_first", "outer_first"]) == "centre_first" else [
        corners, dowels, register, bore, circle]
    for step in steps:
        body = step(body)
