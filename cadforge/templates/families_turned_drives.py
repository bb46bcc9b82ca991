"""Turned families of level 3 in the FllumaOne dialect: V pulleys, shaft couplings, gear blanks and knobs
(the turned stock, washers, pins, standoffs and hubs are in :mod:`cadforge.templates.families_turned`).

Every dependent dimension is a declared derived parameter with a readable name (no arithmetic in
a call), and parameter ranges are chosen so that any combination inside them keeps walls, webs
and margins positive. Tools are primitives combined with ``boolean_cut`` / ``boolean_join``;
patterns pattern the tool, then the pattern is cut from or joined to the body. Face features
always take their face from the latest body (a face feature modifies the solid its face belongs
to). Turned profiles are ``sketch_polygon`` points (x = radius, y = height) revolved about Z.
The module sorts after ``families_turned`` and before ``families_turned_fittings``, so the
registry's order is the one the families had in a single module.
"""

from __future__ import annotations

from typing import Any

from cadforge.templates import Sampler, template
from cadforge.templates.turned_features import (
    Coord,
    Dims,
    cut_flat,
    keyway_box,
    polar_point,
    ring_groove,
    ring_positions,
    ring_start,
    set_screw_flat,
    side_position,
    v_groove,
)


def _pulley_profile(s: Sampler, d: Dims, x0: Coord, hub_r: Any, inner_r: Any, outer_r: Any, h: Any, z0: Coord, z1: Any,
                    webbed: bool, one_sided: bool) -> list[list[Coord]]:
    """Half-section of a V pulley (x = radius, y = height; the rim, 2h wide, centred on z = 0)."""
    if s.chance(0.6):
        c = s.param("rim_chamfer", 0.4, 1.0, "chamfer_distance", 0.05)
        r_c = d("rim_chamfer_radius", outer_r - c, "chamfer_radius")
        hc = d("rim_chamfer_height", h - c, "chamfer_height")
        rim: list[list[Coord]] = [[r_c, -h], [outer_r, -hc], [outer_r, hc], [r_c, h]]
    else:
        rim = [[outer_r, -h], [outer_r, h]]
    if webbed:
        wh = d("web_half_thickness", s.param("web_thickness", 4, 8, "web_thickness") * 0.5, "half_thickness")
        return [[x0, z0], [hub_r, z0], [hub_r, -wh], [inner_r, -wh], [inner_r, -h]] + rim + [
            [inner_r, h], [inner_r, wh], [hub_r, wh], [hub_r, z1], [x0, z1]]
    if one_sided:
        return [[x0, -h]] + rim + [[hub_r, h], [hub_r, z1], [x0, z1]]
    return [[x0, z0], [hub_r, z0], [hub_r, -h]] + rim + [[hub_r, h], [hub_r, z1], [x0, z1]]


def _pulley_grooves(d: Dims, part: Any, body: Any, n: int, outer_r: Any, gd: Any, gw: Any, pitch: Any) -> Any:
    """1-3 V belt grooves centred on the rim (z = 0, +-pitch/2 or 0 and +-pitch)."""
    heights: list[Coord] = [0]
    if n == 2:
        g = d("groove_offset", pitch * 0.5, "groove_offset")
        heights = [-g, g]
    elif n == 3:
        heights = [-pitch, 0, pitch]
    for i, z in enumerate(heights):
        body = v_groove(d, part, body, outer_r, gd, gw, z, f"belt_groove_{i + 1}")
    return body


@template("v_pulley", level=3, category="pulley")
def v_pulley(s: Sampler, part: Any) -> None:
    """A V-belt pulley turned from a web or disc profile, with 1-3 belt grooves, bore, keyway and set screw."""
    d = Dims(s)
    rb = s.param("bore_radius", 4, 10, "bore_radius")
    hub_r = d("hub_radius", rb + s.param("hub_wall", 5, 10, "wall_thickness"), "hub_radius")
    n = s.choice([1, 1, 2, 3])
    gw = s.param("groove_top_width", 8, 13, "groove_width", 0.05)
    gd = s.param("groove_depth", 6, 10, "groove_depth", 0.05)
    land = s.param("rim_land", 2.5, 5, "rim_land", 0.05)
    pitch: Any = gw
    if n > 1:
        pitch = d("groove_pitch", gw + s.param("groove_land", 2, 5, "groove_land", 0.05), "groove_pitch")
        rim_w = d("rim_width", pitch * (n - 1) + gw + land * 2, "rim_width")
    else:
        rim_w = d("rim_width", gw + land * 2, "rim_width")
    h = d("rim_half_width", rim_w * 0.5, "half_width")
    span = s.param("web_span", 4, 20, "web_span")
    inner_r = d("rim_inner_radius", hub_r + span, "rim_inner_radius")
    outer_r = d("outer_radius", inner_r + s.param("rim_thickness", 3, 6, "rim_thickness") + gd, "outer_radius")
    webbed = s.chance(0.65)
    one_sided = s.chance(0.5)
    if one_sided:
        hub_ext = s.param("hub_extension", 10, 24, "hub_extension")
        z0, z1 = -h, d("hub_top", h + hub_ext, "hub_top_height")
    else:
        hub_ext = s.param("hub_extension", 2, 16, "hub_extension")
        z1 = d("hub_end", h + hub_ext * 0.5, "hub_end_height")
        z0 = -z1
    bored = s.chance(0.5)
    x0 = rb if bored else d("pilot_bore_radius", rb * 0.5, "pilot_bore_radius")
    pts = _pulley_profile(s, d, x0, hub_r, inner_r, outer_r, h, z0, z1, webbed, one_sided)
    profile = part.sketch_polygon(name="profile", points=pts, closed=True, semantic_type="pulley_section")
    body = part.revolve(name="pulley_body", profile=profile, semantic_type=s.choice(["turned_profile", "revolved_solid"]))
    body = _pulley_grooves(d, part, body, n, outer_r, gd, gw, pitch)
    if not bored:
        body = part.hole(name="bore", target=body.bottom_face(), diameter=d("bore_diameter", rb * 2, "bore_diameter"), semantic_type="bore")

    def reach() -> Coord:  # declared where a tool uses it
        return d("tool_reach", rim_w + hub_ext, "tool_offset")

    if webbed and s.chance(0.65):
        count = s.integer(3, 6)
        window = part.cylinder(name="web_window", radius=d("window_radius", span * 0.3, "window_radius"),
                               height=d("window_length", reach() * 3, "tool_length"),
                               origin=[*polar_point(d, "window", d("window_offset", hub_r + span * 0.5, "window_offset"), 180 / count),
                                       -reach()],
                               semantic_type="window_cutter")
        windows = part.circular_pattern(name="window_ring", target=window, count=count, semantic_type="window_array")
        body = part.boolean_cut(name="web_windows", target=body, tool=windows, semantic_type="lightening_windows")
    if one_sided:
        body = set_screw_flat(s, d, part, body, hub_r, rb, d("screw_flat_center", h + hub_ext * 1.15, "flat_center_height"),
                          d("screw_flat_length", hub_ext * 2, "flat_length"), d("set_screw_z", h + hub_ext * 0.575, "set_screw_height"))
    if s.chance(0.8):
        kd = s.param("key_depth", 1.2, 2.5, "key_depth", 0.05)
        kw = s.param("key_width", 2.5, 5, "key_width", 0.05)
        if one_sided:
            keyway_box(d, part, body, kw, rb + kd, d("keyway_center", hub_ext * 0.5, "keyway_center_height"), reach() * 2)
        else:
            keyway_box(d, part, body, kw, rb + kd, z1, z1 * 6)


@template("shaft_coupling", level=3, category="coupling")
def shaft_coupling(s: Sampler, part: Any) -> None:
    """A rigid sleeve coupling: tube with chamfers, optional stepped bore, set screws on flats, keyway, clamp slit."""
    d = Dims(s)
    rb = s.param("bore_radius", 4, 10, "bore_radius")
    outer = d("outer_radius", rb + s.param("wall", 6, 12, "wall_thickness"), "outer_radius")
    length = s.param("length", 20, 60, "overall_length")
    body = part.tube(name="sleeve", outer_radius=outer, inner_radius=rb, height=length,
                     semantic_type=s.choice(["sleeve_body", "tube_body"]))
    if s.chance(0.8):
        body = part.chamfer(name="chamfered", target=body.edges("%CIRCLE"),
                            distance=s.param("edge_chamfer", 0.3, 1.0, "chamfer_distance", 0.05), semantic_type="edge_chamfer")
    step = None

    def half() -> Coord:  # declared where a feature uses it
        return d("half_length", length * 0.5, "half_length")

    if s.chance(0.4):
        step = s.param("bore_step", 1.6, 3, "bore_step", 0.05)
        body = part.hole(name="stepped_bore", target=body.top_face(), diameter=d("step_bore_diameter", (rb + step) * 2, "bore_diameter"),
                         depth=half(), semantic_type="stepped_bore")
    if s.chance(0.5):
        body = ring_groove(d, part, body, rb, s.param("relief_depth", 0.5, 1.2, "groove_depth", 0.05), half(),
                           s.param("relief_width", 2, 5, "groove_width", 0.05), "bore_relief",
                           s.choice(["turned_groove", "seal_groove"]))
    ss = s.param("set_screw_diameter", 2.5, 5, "thread_major_diameter", 0.05)
    fd = s.param("flat_depth", 0.8, 2, "flat_depth", 0.05)
    pitch = d("set_screw_pitch", ss * 0.15, "thread_pitch")
    depth = d("set_screw_depth", outer - fd - rb * 0.5, "thread_depth")
    flat_h = d("flat_length", length * 0.4, "flat_length")
    screw_z = [d("lower_screw_height", length * 0.25, "set_screw_height"), d("upper_screw_height", length * 0.75, "set_screw_height")]
    sides = ["+X", "+Y"] if s.chance(0.5) else ["+X"]
    for k, side in enumerate(sides):  # one flat and one set screw per shaft end, on each side
        for i, z in enumerate(screw_z):
            n = 2 * k + i + 1
            body = cut_flat(d, part, body, outer, fd, z, flat_h, side, f"screw_flat_{n}")
            body = part.threaded_hole_on_face(name=f"set_screw_{n}", target=body.faces(side), major_diameter=ss,
                                              pitch=pitch, depth=depth, offset=side_position(d, "set_screw", z),
                                              semantic_type="set_screw_hole")
    if s.chance(0.6):
        kd = s.param("key_depth", 1.2, 2.5, "key_depth", 0.05)
        reach = rb + kd if step is None else rb + step + kd
        body = keyway_box(d, part, body, s.param("key_width", 2, 4, "key_width", 0.05), reach, half(),
                          d("tool_length", length * 2, "tool_length"), side="-Y")
    if s.chance(0.3):
        slit = part.box(name="slit_tool", length=outer, width=s.param("slit_width", 0.8, 2, "slit_width", 0.05),
                        height=d("tool_length", length * 2, "tool_length"),
                        origin=[-d("slit_offset", (outer + rb) * 0.5, "slit_offset"), 0, half()], semantic_type="slit_cutter")
        part.boolean_cut(name="clamp_slit", target=body, tool=slit, semantic_type="clamp_slit")


def _gear_teeth(s: Sampler, d: Dims, part: Any, outer: Any, t: Any, td: Any, gw: Any, count: int) -> Any:
    """A toothed disc: roller seats cut into a full disc (a sprocket), or trapezoid teeth joined to a root disc."""
    if s.chance(0.7):
        body = part.cylinder(name="disc", radius=outer, height=t, semantic_type="gear_disc")
        if s.chance(0.6):
            body = part.chamfer(name="chamfered_disc", target=body.edges("%CIRCLE"),
                                distance=s.param("edge_chamfer", 0.4, 1.2, "chamfer_distance", 0.05), semantic_type="edge_chamfer")
        gap = part.cylinder(name="tooth_gap", radius=d("gap_radius", gw * 0.5, "gap_radius"), height=d("gap_height", t * 3, "tool_height"),
                            origin=[*polar_point(d, "gap", d("gap_center_radius", outer - td + gw * 0.5, "gap_center_radius"),
                                                 180 / count), -t],
                            semantic_type="gap_cutter")
        gaps = part.circular_pattern(name="gap_ring", target=gap, count=count, semantic_type="tooth_gap_array")
        return part.boolean_cut(name="teeth", target=body, tool=gaps, semantic_type="sprocket_teeth")
    body = part.cylinder(name="disc", radius=d("root_radius", outer - td, "root_radius"), height=t, semantic_type="gear_disc")
    root_in = d("tooth_base_radius", outer - td * 1.5, "tooth_base_radius")
    half_w, tip_w = d("tooth_half_width", gw * 0.5, "tooth_half_width"), d("tooth_tip_half_width", gw * 0.3, "tooth_tip_half_width")
    outline = part.sketch_polygon(name="tooth_profile", points=[[root_in, -half_w], [outer, -tip_w], [outer, tip_w], [root_in, half_w]],
                                  closed=True, semantic_type="tooth_profile")
    tooth = part.extrude(name="tooth", profile=outline, height=t, semantic_type="gear_tooth")
    teeth = part.circular_pattern(name="tooth_ring", target=tooth, count=count, semantic_type="tooth_array")
    return part.boolean_join(name="teeth", target=body, tool=teeth, semantic_type="gear_teeth")


@template("gear_blank", level=3, category="gear")
def gear_blank(s: Sampler, part: Any) -> None:
    """A gear or sprocket blank: disc with roller seats (or added teeth), hub bosses, bore, keyway, windows."""
    d = Dims(s)
    outer = s.param("outside_radius", 30, 70, "outside_radius")
    t = s.param("face_width", 6, 18, "face_width")
    td = s.param("tooth_depth", 2, 5, "tooth_depth", 0.05)
    gw = s.param("tooth_width", 2, 5, "tooth_width", 0.05)
    rb = s.param("bore_radius", 4, 10, "bore_radius")
    body = _gear_teeth(s, d, part, outer, t, td, gw, s.choice([6, 8, 10, 12]))
    inner: Any = None
    hub_h = None
    if s.chance(0.7):
        inner = d("hub_radius", rb + s.param("hub_wall", 5, 10, "wall_thickness"), "hub_radius")
        hub_h = s.param("hub_height", 4, 14, "hub_height")
        hub_d = d("hub_diameter", inner * 2, "hub_diameter")
        body = part.boss(name="hub", target=body.top_face(), diameter=hub_d, height=hub_h, semantic_type="hub_boss")
        if s.chance(0.3):
            body = part.boss(name="rear_hub", target=body.bottom_face(), diameter=hub_d, height=hub_h, semantic_type="hub_boss")
    body = part.hole(name="bore", target=body.bottom_face(), diameter=d("bore_diameter", rb * 2, "bore_diameter"), semantic_type="bore")
    if s.chance(0.5):
        root = outer - td
        inner = inner if inner is not None else d("hub_radius", rb * 1.8, "hub_radius")
        windows = s.integer(4, 6)
        body = part.hole_pattern(name="windows", target=body.bottom_face(),
                                 radius=d("window_radius", (root - inner) * 0.225, "window_radius"),
                                 depth="through",
                                 positions=ring_positions(d, "window_offset",
                                                          d("window_circle_radius", (root + inner) * 0.5, "window_circle_radius"),
                                                          windows, ring_start(s, windows, (0, 180 / windows, 15))),
                                 semantic_type="lightening_holes")
    if s.chance(0.8):
        kd = s.param("key_depth", 1.2, 2.5, "key_depth", 0.05)
        span = d("hub_span", t + hub_h * 2, "overall_height") if hub_h is not None else t
        keyway_box(d, part, body, s.param("key_width", 2.5, 5, "key_width", 0.05), rb + kd,
                   d("keyway_center", t * 0.5, "keyway_center_height"),
                   span * 3)


def _fluted(s: Sampler, d: Dims, part: Any, body: Any, r: Any, h: Any, edge: Any) -> Any:
    """Round flutes around a cylinder grip: one cutter half a pitch off +X, patterned about Z and cut."""
    count = s.integer(6, 14)
    fr = d("flute_radius", r * s.param("flute_ratio", 0.06, 0.12, "flute_ratio", 0.002), "flute_radius")
    flute = part.cylinder(name="flute", radius=fr, height=d("flute_length", (h - edge) * 2, "tool_length"),
                          origin=[*polar_point(d, "flute", d("flute_offset", r + fr * 0.3, "flute_offset"), 180 / count), -h],
                          semantic_type="flute_cutter")
    flutes = part.circular_pattern(name="flute_ring", target=flute, count=count, semantic_type="flute_array")
    return part.boolean_cut(name="fluted", target=body, tool=flutes, semantic_type="fluted_grip")


def _star_grip(s: Sampler, d: Dims, part: Any, r: Any, h: Any) -> Any:
    """A lobed (star) grip: an extruded outline of ``n`` lobes of radius ``r`` and ``n`` valleys between them.

    The 2n corners start at 45/n degrees, which keeps every one of them off the X and Y axes.
    """
    lobes = s.integer(5, 8)
    valley = d("valley_radius", r * (1 - s.param("valley_ratio", 0.1, 0.2, "valley_ratio", 0.005)), "valley_radius")
    outer = ring_positions(d, "lobe_offset", r, lobes, 45 / lobes)
    inner = ring_positions(d, "valley_offset", valley, lobes, 45 / lobes + 180 / lobes)
    points = [p for pair in zip(outer, inner) for p in pair]
    outline = part.sketch_polygon(name="grip_outline", points=points, closed=True, semantic_type="star_profile")
    return part.extrude(name="grip", profile=outline, height=h, semantic_type="star_grip")


def _cylinder_knob(s: Sampler, d: Dims, part: Any) -> None:
    """Fluted cylinder or lobed star knob with optional skirt and finger recess, bored or tapped from below."""
    r = s.param("radius", 10, 30, "knob_radius")
    h = s.param("height", 10, 30, "knob_height")
    star = s.chance(0.5)
    body = _star_grip(s, d, part, r, h) if star else part.cylinder(name="grip", radius=r, height=h, semantic_type="grip_body")
    edge = s.param("top_edge", 0.8, 2.5, "edge_break", 0.05)
    if s.chance(0.6):
        body = part.fillet(name="crown", target=body.edges(">Z"), radius=edge, semantic_type="edge_fillet")
    else:
        body = part.chamfer(name="crown", target=body.edges(">Z"), distance=edge, semantic_type="edge_chamfer")
    if not star:
        body = _fluted(s, d, part, body, r, h, edge)
    if s.chance(0.4):
        skirt = part.cylinder(name="skirt",
                              radius=d("skirt_radius", r + s.param("skirt_overhang", 2, 6, "skirt_overhang", 0.05), "skirt_radius"),
                              height=s.param("skirt_height", 2, 5, "skirt_height", 0.05), semantic_type="skirt_flange")
        body = part.boolean_join(name="skirted", target=body, tool=skirt, semantic_type="skirted_knob")
    if s.chance(0.45):
        sk = part.sketch_on_face(name="recess_outline", target=body.top_face(), profile="circle", width=r, height=r,
                                 semantic_type="recess_outline")
        body = part.extrude_on_face(name="finger_recess", target=body.top_face(), sketch=sk,
                                    depth=s.param("dimple_depth", 0.5, 2, "recess_depth", 0.05), operation="cut",
                                    semantic_type="finger_recess")
    bd = s.param("bore_diameter", 4, 8, "bore_diameter", 0.05)
    depth = d("bore_depth", h * 0.6, "bore_depth")
    if s.chance(0.5):
        part.hole(name="shaft_bore", target=body.bottom_face(), diameter=bd, depth=depth, semantic_type="blind_bore")
    else:
        part.threaded_hole_on_face(name="insert_thread", target=body.bottom_face(), major_diameter=bd,
                                   pitch=d("thread_pitch", bd * 0.15, "thread_pitch"), depth=depth,
                                   semantic_type="threaded_insert_hole")


def _ball_knob(s: Sampler, d: Dims, part: Any) -> None:
    """Ball knob: a ball cut flat underneath with a neck boss, optionally flat-topped and fluted, tapped stem."""
    rb = s.param("ball_radius", 8, 20, "ball_radius")
    rn = d("neck_radius", rb * s.param("neck_ratio", 0.35, 0.55, "neck_ratio", 0.005), "neck_radius")
    nh = s.param("neck_height", 5, 20, "neck_height")
    body = part.sphere(name="ball", radius=rb, semantic_type="ball_knob")
    body = part.split(name="neck_seat", target=body, plane="XY", offset=-d("neck_seat_depth", rb * 0.8, "seat_offset"), keep="positive",
                      semantic_type="seat_flat")
    body = part.boss(name="neck", target=body.bottom_face(), diameter=d("neck_diameter", rn * 2, "neck_diameter"), height=nh,
                     semantic_type="neck_body")
    if s.chance(0.5):
        body = part.chamfer(name="neck_chamfer", target=body.edges("<Z"), distance=d("neck_chamfer", rn * 0.1, "chamfer_distance"),
                            semantic_type="edge_chamfer")
    if s.chance(0.5):
        body = part.split(name="flat_top", target=body, plane="XY",
                          offset=d("flat_top_height", rb - s.param("top_flat", 0.5, 3, "flat_depth", 0.05), "trim_offset"),
                          keep="negative", semantic_type="trimmed_body")
    if s.chance(0.6):
        count = s.integer(5, 10)
        fr = d("flute_radius", rb * s.param("flute_ratio", 0.08, 0.14, "flute_ratio", 0.002), "flute_radius")
        reach = d("flute_reach", nh + rb, "tool_offset")
        flute = part.cylinder(name="flute", radius=fr, height=d("flute_length", reach * 2, "tool_length"),
                              origin=[*polar_point(d, "flute", d("flute_offset", rb + fr * 0.3, "flute_offset"), 180 / count), -reach],
                              semantic_type="flute_cutter")
        flutes = part.circular_pattern(name="flute_ring", target=flute, count=count, semantic_type="flute_array")
        body = part.boolean_cut(name="fluted", target=body, tool=flutes, semantic_type="fluted_ball")
    part.threaded_hole_on_face(name="stem_thread", target=body.bottom_face(), major_diameter=rn,
                               pitch=d("thread_pitch", rn * 0.15, "thread_pitch"), depth=d("stem_depth", nh * 0.8, "thread_depth"),
                               semantic_type="stem_thread")


@template("knob", level=3, category="knob")
def knob(s: Sampler, part: Any) -> None:
    """A control knob: fluted cylinder (optional skirt and finger recess) or fluted ball on a neck, with a bore."""
    d = Dims(s)
    if s.chance(0.7):
        _cylinder_knob(s, d, part)
    else:
        _ball_knob(s, d, part)
