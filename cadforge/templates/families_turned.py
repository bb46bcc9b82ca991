"""Turned (revolved) families of levels 1-3 in the FllumaOne dialect: turned stock, washers, dowel
pins, standoffs and hubs (V pulleys, shaft couplings, gear blanks and knobs are in
:mod:`cadforge.templates.families_turned_drives`).

Every dependent dimension is a declared derived parameter with a readable name (no arithmetic in
a call), and parameter ranges are chosen so that any combination inside them keeps walls, webs
and margins positive. Tools are primitives combined with ``boolean_cut`` / ``boolean_join``;
patterns pattern the tool, then the pattern is cut from or joined to the body. Face features
always take their face from the latest body (a face feature modifies the solid its face belongs
to). Turned profiles are ``sketch_polygon`` points (x = radius, y = height) revolved about Z.
"""

from __future__ import annotations

from typing import Any

from cadforge.templates import Sampler, template
from cadforge.templates.turned_features import (
    HEX_CORNER,
    OCT_CORNER,
    Coord,
    Dims,
    counterbored_holes,
    keyway_box,
    polar_point,
    ring_groove,
    ring_positions,
    ring_start,
    set_screw_flat,
)


# L1 -------------------------------------------------------------------------------------------
@template("turned_primitive", level=1, category="stock")
def turned_primitive(s: Sampler, part: Any) -> None:
    """A single turned primitive (cylinder, cone, sphere or torus), maybe with one edge break or trim."""
    d = Dims(s)
    kind = s.choice(["cylinder", "cylinder", "cone", "cone", "sphere", "torus"])
    if kind == "cylinder":
        radius = s.param("radius", 4, 50, "stock_radius", 0.05)
        length = s.param("length", 5, 150, "stock_length", 0.05)
        axis = s.choice(["Z", "X", "Y"])
        placed = {} if axis == "Z" else {"axis": axis}
        body = part.cylinder(name="blank", radius=radius, height=length, **placed,
                             semantic_type=s.choice(["cylindrical_stock", "shaft_body", "round_bar"]))
        finish = s.choice(["none", "chamfer", "chamfer", "fillet"])
        if finish != "none":
            edge = s.param("edge_break", 0.2, 2.0, "edge_break", 0.05)
            if finish == "chamfer":
                part.chamfer(name="broken_edges", target=body.edges("%CIRCLE"), distance=edge,
                             semantic_type=s.choice(["edge_chamfer", "lead_in_chamfer"]))
            else:
                part.fillet(name="rounded", target=body.edges("%CIRCLE"), radius=edge, semantic_type="edge_fillet")
    elif kind == "cone":
        bottom = s.param("bottom_radius", 6, 50, "base_radius", 0.05)
        pointed = s.chance(0.3)
        top: Coord = 0 if pointed else s.param("top_radius", 1, 5, "tip_radius", 0.05)
        height = s.param("height", 5, 100, "overall_height", 0.05)
        body = part.cone(name="cone", bottom_radius=bottom, top_radius=top, height=height,
                         semantic_type=s.choice(["conical_body", "tapered_tip"]))
        if s.chance(0.6):
            part.chamfer(name="chamfered", target=body.edges("<Z"),
                         distance=s.param("base_chamfer", 0.2, 1.5, "chamfer_distance", 0.05), semantic_type="edge_chamfer")
    elif kind == "sphere":
        radius = s.param("radius", 4, 50, "sphere_radius", 0.05)
        body = part.sphere(name="ball", radius=radius, semantic_type=s.choice(["spherical_body", "ball_knob"]))
        trim = s.choice(["none", "flat", "flat", "half"])
        if trim == "flat":
            flat = s.param("flat_depth", 0.5, 3.5, "flat_depth", 0.05)
            cut_at = d("flat_offset", radius - flat, "trim_offset")
            part.split(name="flat_ball", target=body, plane="XY", offset=-cut_at, keep="positive", semantic_type="trimmed_body")
        elif trim == "half":
            part.split(name="dome", target=body, plane=s.choice(["XY", "YZ"]), keep=s.choice(["positive", "negative"]),
                       semantic_type="split_half")
    else:
        major = s.param("major_radius", 10, 60, "torus_major_radius", 0.05)
        minor = s.param("minor_radius", 1.5, 8, "torus_minor_radius", 0.05)
        body = part.torus(name="ring", major_radius=major, minor_radius=minor,
                          semantic_type=s.choice(["toroidal_ring", "o_ring_body"]))
        if s.chance(0.4):
            part.split(name="half_ring", target=body, plane=s.choice(["XY", "XZ"]), keep=s.choice(["positive", "negative"]),
                       semantic_type="split_half")


# L2 -------------------------------------------------------------------------------------------
@template("plain_washer", level=2, category="washer")
def plain_washer(s: Sampler, part: Any) -> None:
    """A flat, split-lock or tooth-lock washer: a turned ring with optional chamfers, slit or teeth."""
    d = Dims(s)
    ri = s.param("inner_radius", 2, 20, "inner_radius", 0.05)
    width = s.param("ring_width", 3, 20, "ring_width", 0.05)
    t = s.param("thickness", 0.8, 5, "thickness", 0.05)
    ro = d("outer_radius", ri + width, "outer_radius")
    if s.chance(0.5):  # a section centred on z = 0
        th = d("half_thickness", t * 0.5, "half_thickness")
        section = part.sketch_polygon(name="section", points=[[ri, -th], [ro, -th], [ro, th], [ri, th]], closed=True,
                                      semantic_type="washer_section")
        body = part.revolve(name="washer", profile=section, semantic_type=s.choice(["turned_profile", "revolved_solid"]))
    else:
        body = part.tube(name="washer", outer_radius=ro, inner_radius=ri, height=t, semantic_type="spacer_body")
    if s.chance(0.6):
        body = part.chamfer(name="chamfered", target=body.edges(s.choice([">Z", "%CIRCLE"])),
                            distance=s.param("edge_chamfer", 0.1, 0.38, "chamfer_distance", 0.01), semantic_type="edge_chamfer")
    style = s.choice(["external_teeth", "external_teeth", "internal_teeth", "split", "split", "plain"])
    if style in ("external_teeth", "internal_teeth"):
        count = s.integer(8, 14)
        if style == "external_teeth":
            notch_r = d("notch_radius", ro * s.param("notch_ratio", 0.04, 0.07, "notch_ratio", 0.001), "notch_radius")
            centre = ro
        else:
            notch_r = d("notch_radius", ri * s.param("notch_ratio", 0.06, 0.1, "notch_ratio", 0.001), "notch_radius")
            centre = ri
        notch = part.cylinder(name="notch", radius=notch_r, height=d("tool_height", t * 3, "tool_height"),
                              origin=[*polar_point(d, "notch", centre, 180 / count), -t], semantic_type="tooth_notch")
        ring = part.circular_pattern(name="notch_ring", target=notch, count=count, semantic_type="notch_array")
        part.boolean_cut(name="teeth", target=body, tool=ring, semantic_type="lock_teeth")
    elif style == "split":
        slit_w = s.param("slit_width", 0.4, 1.5, "slit_width", 0.05)
        slit = part.box(name="slit_tool", length=d("slit_length", width * 2 + ri, "slit_length"), width=slit_w,
                        height=d("tool_height", t * 3, "tool_height"), origin=[ro, 0, t], semantic_type="slit_cutter")
        part.boolean_cut(name="split_ring", target=body, tool=slit, semantic_type="split_slit")


@template("dowel_pin", level=2, category="pin")
def dowel_pin(s: Sampler, part: Any) -> None:
    """A dowel or clevis pin: chamfered or rounded ends, optional head, flutes, ring grooves and tapped end."""
    d = Dims(s)
    r = s.param("radius", 1.5, 8, "pin_radius", 0.05)
    length = s.param("length", 16, 90, "pin_length", 0.1)
    edge = d("edge_break", r * s.param("edge_ratio", 0.08, 0.25, "edge_break_ratio", 0.005), "edge_break")
    pin = part.cylinder(name="pin", radius=r, height=length, semantic_type="pin_body")
    headed = s.chance(0.3)
    edges = pin.edges(">Z") if headed else pin.edges("%CIRCLE")
    if s.chance(0.6):
        body = part.chamfer(name="ends", target=edges, distance=edge, semantic_type="lead_in_chamfer")
    else:
        body = part.fillet(name="ends", target=edges, radius=edge, semantic_type="edge_fillet")
    if headed:
        head_h = s.param("head_height", 1.2, 5, "head_height", 0.05)
        head_d = d("head_diameter", (r + s.param("head_overhang", 0.8, 4, "head_overhang", 0.05)) * 2, "head_diameter")
        body = part.boss(name="head", target=body.bottom_face(), diameter=head_d, height=head_h, semantic_type="pin_head")
        body = part.chamfer(name="head_chamfer", target=body.edges("<Z"), distance=d("head_chamfer", head_h * 0.2, "chamfer_distance"),
                            semantic_type="edge_chamfer")
    elif s.chance(0.35):
        fr = d("flute_radius", r * s.param("flute_ratio", 0.1, 0.25, "flute_ratio", 0.005), "flute_radius")
        flute = part.cylinder(name="flute", radius=fr, height=d("flute_length", length * 2, "flute_length"),
                              origin=[*polar_point(d, "flute", r, 60), -d("flute_start", length * 0.5, "flute_offset")],
                              semantic_type="flute_cutter")
        ring = part.circular_pattern(name="flute_ring", target=flute, count=3, semantic_type="flute_array")
        body = part.boolean_cut(name="grooved_pin", target=body, tool=ring, semantic_type="fluted_pin")
    grooves = s.choice([0, 1, 1, 2])
    if grooves:
        g_depth = s.param("groove_depth", 0.15, 0.5, "groove_depth", 0.01)
        g_width = s.param("groove_width", 0.5, 1.5, "groove_width", 0.05)
        offset = s.param("groove_offset", 3, 6, "groove_offset", 0.05)
        heights = [d("upper_groove_height", length - offset, "groove_height"), offset][:grooves]
        for i, z in enumerate(heights):
            body = ring_groove(d, part, body, r, g_depth, z, g_width, f"ring_groove_{i + 1}", "retaining_groove")
    if s.chance(0.4):
        part.threaded_hole_on_face(name="extraction_thread", target=body.top_face(),
                                   major_diameter=d("tap_diameter", r * 0.9, "thread_major_diameter"),
                                   pitch=d("tap_pitch", r * 0.15, "thread_pitch"),
                                   depth=s.param("tap_depth", 3, 10, "thread_depth", 0.05),
                                   semantic_type="extraction_thread")


@template("round_standoff", level=2, category="standoff")
def round_standoff(s: Sampler, part: Any) -> None:
    """A hex, octagonal or round standoff with tapped ends (or a male stud) and chamfered ends."""
    d = Dims(s)
    dia = s.param("thread_diameter", 2.5, 6, "thread_major_diameter", 0.05)
    wall = s.param("wall", 1.5, 4, "wall_thickness", 0.05)
    length = s.param("length", 18, 50, "overall_length", 0.1)
    shape = s.choice(["hex", "hex", "polygon", "round"])
    across_flats = d("across_flats", dia + wall * 2, "across_flats")
    if shape == "hex":
        body = part.prism(name="standoff", sides=6, diameter=d("across_corners", across_flats * HEX_CORNER, "across_corners"),
                          height=length, semantic_type=s.choice(["hex_body", "polygonal_prism"]))
    elif shape == "polygon":
        sides = s.choice([6, 8])
        corner_r = d("corner_radius", across_flats * ((HEX_CORNER if sides == 6 else OCT_CORNER) * 0.5), "corner_radius")
        corners = ring_positions(d, "corner_offset", corner_r, sides, 45 if sides == 6 else s.choice([22.5, 67.5]))
        profile = part.sketch_polygon(name="section", points=corners, closed=True, semantic_type="polygon_profile")
        body = part.extrude(name="standoff", profile=profile, height=length, semantic_type="polygonal_standoff")
    else:
        body = part.cylinder(name="standoff", radius=d("body_radius", across_flats * 0.5, "body_radius"), height=length,
                             semantic_type="round_standoff_body")
    if s.chance(0.75):
        chamfer = s.param("end_chamfer", 0.3, 0.8, "chamfer_distance", 0.05)
        body = part.chamfer(name="top_chamfer", target=body.edges(">Z"), distance=chamfer, semantic_type="edge_chamfer")
        body = part.chamfer(name="bottom_chamfer", target=body.edges("<Z"), distance=chamfer, semantic_type="edge_chamfer")
    pitch = d("thread_pitch", dia * 0.15, "thread_pitch")
    ending = s.choice(["female", "female", "male", "through"])
    if ending == "through":
        part.threaded_hole_on_face(name="through_thread", target=body.top_face(), major_diameter=dia, pitch=pitch,
                                   depth=d("through_depth", length * 1.2, "thread_depth"),
                                   semantic_type="through_thread")
        return
    depth = s.param("thread_depth", 3, 8, "thread_depth", 0.05)
    body = part.threaded_hole_on_face(name="top_thread", target=body.top_face(), major_diameter=dia, pitch=pitch, depth=depth,
                                      semantic_type="female_thread")
    if ending == "female":
        part.threaded_hole_on_face(name="bottom_thread", target=body.bottom_face(), major_diameter=dia, pitch=pitch, depth=depth,
                                   semantic_type="female_thread")
    else:
        stud = part.boss(name="stud", target=body.bottom_face(), diameter=dia,
                         height=s.param("stud_length", 4, 12, "stud_length", 0.05), semantic_type="male_stud")
        part.chamfer(name="stud_chamfer", target=stud.edges("<Z"), distance=d("stud_chamfer", dia * 0.1, "chamfer_distance"),
                     semantic_type="lead_in_chamfer")


# L3 -------------------------------------------------------------------------------------------
def _hub_profile(s: Sampler, d: Dims, rb: Any, hub_r: Any, flange_r: Any, fh: Any, top: Any,
                 bored: bool) -> tuple[list[list[Coord]], bool]:
    """The half-section of a flanged hub (x = radius, y = height; the flange's mid-plane on z = 0) and
    whether it has a pilot spigot under the flange.

    An unbored hub is turned on a pilot bore of half the bore radius (the bore is drilled after).
    """
    x0 = rb if bored else d("pilot_bore_radius", rb * 0.5, "pilot_bore_radius")
    pilot = s.chance(0.4)
    c = s.param("edge_chamfer", 0.5, 1.2, "chamfer_distance", 0.05) if s.chance(0.6) else None
    bc = s.param("bore_chamfer", 0.4, 1.0, "chamfer_distance", 0.05) if bored and s.chance(0.6) else None
    pts: list[list[Coord]]
    if pilot:
        bottom = d("pilot_bottom", fh + s.param("pilot_height", 2, 5, "pilot_height"), "pilot_bottom_depth")
        pilot_r = d("pilot_radius", hub_r + s.param("pilot_step", 2, 6, "pilot_step"), "pilot_radius")
        pts = [[x0, -bottom], [pilot_r, -bottom], [pilot_r, -fh]]
    else:
        bottom = fh
        pts = [[x0, -fh]]
    if bc is not None:
        pts = [[rb, -d("bore_chamfer_depth", bottom - bc, "chamfer_height")],
               [d("bore_chamfer_radius", rb + bc, "chamfer_radius"), -bottom]] + pts[1:]
    pts.append([flange_r, -fh])
    if c is not None:
        pts += [[flange_r, d("flange_chamfer_height", fh - c, "chamfer_height")],
                [d("flange_chamfer_radius", flange_r - c, "chamfer_radius"), fh]]
    else:
        pts.append([flange_r, fh])
    pts.append([hub_r, fh])
    if c is not None:
        pts += [[hub_r, d("hub_chamfer_height", top - c, "chamfer_height")], [d("hub_chamfer_radius", hub_r - c, "chamfer_radius"), top]]
    else:
        pts.append([hub_r, top])
    if bc is not None:
        pts += [[d("bore_chamfer_radius", rb + bc, "chamfer_radius"), top], [rb, d("top_bore_chamfer_height", top - bc, "chamfer_height")]]
    else:
        pts.append([x0, top])
    return pts, pilot


def _flange_holes(s: Sampler, d: Dims, part: Any, body: Any, hub_r: Any, overhang: Any, pilot: bool) -> Any:
    """Plain (hole_pattern), counterbored or countersunk bolt holes drilled from the bottom face.

    The bottom face is the flange's underside, or the pilot spigot's end when there is one: then the
    holes are plain through holes (a counterbore measured from the spigot would not reach the flange).
    """
    bc_r = d("bolt_circle_radius", hub_r + overhang * 0.5, "bolt_circle_radius")
    style = s.choice(["plain", "counterbore", "countersink"])
    if style == "plain" or pilot:
        count = s.integer(3, 8)
        return part.hole_pattern(name="bolt_holes", target=body.bottom_face(),
                                 radius=s.param("bolt_radius", 1.5, 3, "hole_radius", 0.05), depth="through",
                                 positions=ring_positions(d, "bolt_offset", bc_r, count, ring_start(s, count)),
                                 semantic_type=s.choice(["bolt_hole_pattern", "flange_bolt_holes"]))
    hd = s.param("bolt_diameter", 3, 6, "hole_diameter", 0.05)
    count = s.integer(4, 6)
    start = ring_start(s, count)
    head_d = d("head_diameter", hd + s.param("head_extra", 1.5, 3, "head_clearance", 0.05), "head_diameter")
    positions = ring_positions(d, "bolt_offset", bc_r, count, start)
    if style == "counterbore":
        return counterbored_holes(d, part, body, positions, hd, head_d, s.param("cbore_depth", 1.5, 3.5, "counterbore_depth", 0.05),
                                  "bolt_holes")
    for i, pos in enumerate(positions):
        body = part.countersink(name=f"bolt_hole_{i + 1}", target=body.bottom_face(), diameter=hd, csk_diameter=head_d,
                                position=pos, semantic_type="countersunk_bolt_hole")
    return body


@template("revolved_hub", level=3, category="hub")
def revolved_hub(s: Sampler, part: Any) -> None:
    """A flanged hub turned from a stepped profile, with a bore, a keyway and flange bolt holes."""
    d = Dims(s)
    rb = s.param("bore_radius", 5, 14, "bore_radius")
    hub_r = d("hub_radius", rb + s.param("hub_wall", 6, 14, "wall_thickness"), "hub_radius")
    overhang = s.param("flange_overhang", 14, 26, "flange_overhang")
    flange_r = d("flange_radius", hub_r + overhang, "flange_radius")
    fh = d("flange_half_thickness", s.param("flange_thickness", 5, 12, "thickness") * 0.5, "half_thickness")
    hub_len = s.param("hub_length", 8, 30, "hub_length")
    top = d("hub_top", fh + hub_len, "hub_top_height")
    bored = s.chance(0.5)
    pts, pilot = _hub_profile(s, d, rb, hub_r, flange_r, fh, top, bored)
    profile = part.sketch_polygon(name="profile", points=pts, closed=True, semantic_type=s.choice(["revolve_profile", "hub_section"]))
    body = part.revolve(name="hub_body", profile=profile, semantic_type=s.choice(["turned_profile", "revolved_solid"]))
    if not bored:
        body = part.hole(name="bore", target=body.bottom_face(), diameter=d("bore_diameter", rb * 2, "bore_diameter"), semantic_type="bore")
    if s.chance(0.85):
        body = _flange_holes(s, d, part, body, hub_r, overhang, pilot)
    if s.chance(0.6):
        body = set_screw_flat(s, d, part, body, hub_r, rb, d("screw_flat_center", fh + hub_len * 0.7, "flat_center_height"), hub_len,
                          d("set_screw_z", fh + hub_len * 0.6, "set_screw_height"))
    if s.chance(0.8):
        kw = s.param("key_width", 3, 6, "key_width", 0.05)
        kd = s.param("key_depth", 1.5, 3.5, "key_depth", 0.05)
        if s.chance(0.5):
            keyway_box(d, part, body, kw, rb + kd, d("keyway_center", hub_len * 0.5, "keyway_center_height"), top * 3)
        else:
            part.slot_cut(name="keyway", target=body.top_face(), length=kd, width=kw, position=[rb, 0], semantic_type="keyway_slot")
