"""Turned shafts, bushings and fittings of levels 3-4 in the FllumaOne dialect: keyed shafts, flanged
bushings, cable glands and spoked pulleys (round bearing housings, manifold caps and flanged spools
are in :mod:`cadforge.templates.families_turned_housings`).

Every dependent dimension is a declared derived parameter with a readable name (no arithmetic in
a call), and parameter ranges are chosen so that any combination inside them keeps walls, webs
and margins positive. Stepped bodies stack ``boss`` features on the previous step's end face
(no placement literals); turned profiles are ``sketch_polygon`` points (x = radius, y = height)
revolved about Z; tools are primitives cut with ``boolean_cut``; patterns pattern the tool.
"""

from __future__ import annotations

from typing import Any

from cadforge.templates import Sampler, template
from cadforge.templates.turned_features import (
    HEX_CORNER,
    Coord,
    Dims,
    cut_flat,
    first_clear_start,
    keyway_box,
    polar_point,
    ring_groove,
    ring_positions,
    ring_start,
    set_screw_flat,
    v_groove,
)


def _shaft_keyway(d: Dims, part: Any, body: Any, milled: bool, kw: Any, kd: Any, r: Any, z0: Coord, length: Any,
                  side: str, name: str) -> Any:
    """A keyway on a shaft step of radius ``r`` spanning [z0, z0 + length] on ``side`` ('+X' or '-Y').

    Milled: a keyseat of a ball-end cutter, an ellipsoid centred on the surface (``kd`` deep, ``kw``
    wide, 40% of the step long); else a box cut (``kd`` deep, ``kw`` wide, half the step long).
    """
    at_base = isinstance(z0, (int, float)) and z0 == 0
    zc = d(f"{name}_center", length * 0.5 if at_base else z0 + length * 0.5, "keyway_center_height")
    if milled:
        half_w = d("key_half_width", kw * 0.5, "key_half_width")
        half_l = d(f"{name}_half_length", length * 0.2, "keyway_half_length")
        radii = [kd, half_w, half_l] if side == "+X" else [half_w, kd, half_l]
        origin: list[Coord] = [r, 0, zc] if side == "+X" else [0, -r, zc]
        tool = part.ellipsoid(name=f"{name}_tool", radii=radii, origin=origin, semantic_type="keyseat_cutter")
    else:
        cut_depth = d("key_cut_depth", kd * 2, "key_cut_depth")
        box_len = d(f"{name}_box_length", length * 0.5, "keyway_length")
        if side == "+X":
            tool = part.box(name=f"{name}_tool", length=cut_depth, width=kw, height=box_len, origin=[r, 0, zc],
                            semantic_type="keyway_cutter")
        else:
            tool = part.box(name=f"{name}_tool", length=kw, width=cut_depth, height=box_len, origin=[0, -r, zc],
                            semantic_type="keyway_cutter")
    return part.boolean_cut(name=name, target=body, tool=tool, semantic_type="shaft_keyway")


@template("keyed_shaft", level=3, category="shaft")
def keyed_shaft(s: Sampler, part: Any) -> None:
    """A stepped shaft of stacked turned steps with chamfered ends, keyways, a retaining-ring groove and centre holes."""
    d = Dims(s)
    r0 = s.param("collar_radius", 8, 20, "collar_radius")
    r_left = d("left_radius", r0 - s.param("left_step", 1, 2.5, "step_height", 0.05), "journal_radius")
    l_left = s.param("left_length", 16, 50, "journal_length")
    l_col = s.param("collar_length", 5, 25, "collar_length")
    r_right = d("right_radius", r0 - s.param("right_step", 1, 2.5, "step_height", 0.05), "journal_radius")
    l_right = s.param("right_length", 16, 60, "journal_length")
    sections = [(r0, l_col), (r_right, l_right)]
    if s.chance(0.5):
        sections.append((d("end_radius", r_right - s.param("end_step", 1, 2.5, "step_height", 0.05), "journal_radius"),
                         s.param("end_length", 12, 30, "journal_length")))
    body = part.cylinder(name="step_1", radius=r_left, height=l_left, semantic_type="shaft_journal")
    for i, (r, length) in enumerate(sections, start=2):
        body = part.boss(name=f"step_{i}", target=body.top_face(), diameter=d(f"step_{i}_diameter", r * 2, "step_diameter"),
                         height=length, semantic_type="shaft_collar" if i == 2 else "shaft_step")
    ce = s.param("end_chamfer", 0.5, 1.5, "chamfer_distance", 0.05)
    body = part.chamfer(name="chamfer_left", target=body.edges("<Z"), distance=ce, semantic_type="lead_in_chamfer")
    body = part.chamfer(name="chamfer_right", target=body.edges(">Z"), distance=ce, semantic_type="lead_in_chamfer")
    kw = s.param("key_width", 2, 5, "key_width", 0.05)
    kd = s.param("key_depth", 1, 2.5, "key_depth", 0.05)
    milled = s.chance(0.6)
    body = _shaft_keyway(d, part, body, milled, kw, kd, r_left, 0, l_left, "+X", "keyway")
    if s.chance(0.4):
        wf = d("wrench_flat_depth", r_left * s.param("wrench_flat_ratio", 0.08, 0.15, "flat_ratio", 0.002), "flat_depth")
        for i, side in enumerate(("+Y", "-Y")):
            body = cut_flat(d, part, body, r_left, wf, d("wrench_flat_center", l_left * 0.2, "flat_center_height"),
                            d("wrench_flat_length", l_left * 0.4, "flat_length"), side, f"wrench_flat_{i + 1}")
    if s.chance(0.4):
        body = _shaft_keyway(d, part, body, milled, kw, kd, r_right, d("right_start", l_left + l_col, "step_start_height"), l_right,
                             "-Y", "keyway_2")
    r_last, _ = sections[-1]
    if s.chance(0.75):
        total = d("overall_length", sum((length for _, length in sections), l_left), "overall_length")
        body = ring_groove(d, part, body, r_last, s.param("groove_depth", 0.3, 0.9, "groove_depth", 0.05),
                           total - s.param("groove_offset", 3, 6, "groove_offset", 0.05),
                           s.param("groove_width", 0.8, 1.8, "groove_width", 0.05), "ring_groove", "retaining_ring_groove")
    if s.chance(0.5):
        cd = s.param("centre_drill", 1.5, 3, "drill_diameter", 0.05)
        body = part.countersink(name="centre_hole", target=body.bottom_face(), diameter=cd,
                                csk_diameter=d("centre_csk_diameter", cd * 2.2, "countersink_diameter"), csk_angle=60,
                                depth=d("centre_depth", cd * 2.5, "drill_depth"), semantic_type="centre_hole")
    if s.chance(0.4):
        part.threaded_hole_on_face(name="end_thread", target=body.top_face(), major_diameter=r_last,
                                   pitch=d("end_thread_pitch", r_last * 0.15, "thread_pitch"),
                                   depth=d("end_thread_depth", r_last * 1.5, "thread_depth"),
                                   semantic_type="end_thread")


def _bushing_profile(s: Sampler, d: Dims, rb: Any, ro: Any, rf: Any, ls: Any, top: Any) -> list[list[Coord]]:
    """Half-section of a flanged bushing (x = radius, y = height) with optional chamfers."""
    c1 = s.param("lead_chamfer", 0.4, 1.2, "chamfer_distance", 0.05) if s.chance(0.7) else None
    c2 = s.param("flange_chamfer", 0.4, 1.2, "chamfer_distance", 0.05) if s.chance(0.7) else None
    c3 = s.param("bore_chamfer", 0.4, 1.2, "chamfer_distance", 0.05) if s.chance(0.6) else None
    pts: list[list[Coord]] = [[rb, 0]]
    pts += [[d("lead_chamfer_radius", ro - c1, "chamfer_radius"), 0], [ro, c1]] if c1 is not None else [[ro, 0]]
    pts += [[ro, ls], [rf, ls]]
    if c2 is not None:
        pts += [[rf, d("flange_chamfer_height", top - c2, "chamfer_height")], [d("flange_chamfer_radius", rf - c2, "chamfer_radius"), top]]
    else:
        pts.append([rf, top])
    if c3 is not None:
        pts += [[d("bore_chamfer_radius", rb + c3, "chamfer_radius"), top], [rb, d("bore_chamfer_height", top - c3, "chamfer_height")]]
    else:
        pts.append([rb, top])
    return pts


@template("bushing_flanged", level=3, category="bushing")
def bushing_flanged(s: Sampler, part: Any) -> None:
    """A flanged bushing turned from one profile, with countersunk or plain flange holes, oil groove and flat."""
    d = Dims(s)
    rb = s.param("bore_radius", 3, 14, "bore_radius")
    ro = d("sleeve_radius", rb + s.param("wall", 2.5, 8, "wall_thickness"), "sleeve_radius")
    overhang = s.param("flange_overhang", 12, 22, "flange_overhang")
    rf = d("flange_radius", ro + overhang, "flange_radius")
    ls = s.param("sleeve_length", 8, 40, "sleeve_length")
    tf = s.param("flange_thickness", 2.5, 8, "thickness")
    top = d("overall_height", ls + tf, "overall_height")
    profile = part.sketch_polygon(name="profile", points=_bushing_profile(s, d, rb, ro, rf, ls, top), closed=True,
                                  semantic_type="bushing_section")
    body = part.revolve(name="bushing", profile=profile, semantic_type=s.choice(["turned_profile", "revolved_solid"]))
    flat = s.chance(0.35)
    if flat:
        body = part.split(name="anti_rotation_flat", target=body, plane="YZ",
                          offset=d("flat_offset", rf - s.param("flat_depth", 1, 3, "flat_depth", 0.05), "flat_offset"),
                          keep="negative", semantic_type="anti_rotation_flat")
    style = s.choice(["countersink", "countersink", "plain", "counterbore"])
    count = s.integer(3, 5) if flat else s.integer(4, 8 if style == "plain" else 6)
    start = first_clear_start(count, (180 / count, 40, 27, 20)) if flat else ring_start(s, count, (0, 30, 45, 15))
    bc_r = d("bolt_circle_radius", ro + overhang * 0.5, "bolt_circle_radius")
    positions = ring_positions(d, "hole_offset", bc_r, count, start)
    if style == "plain":
        body = part.hole_pattern(name="flange_holes", target=body.top_face(), radius=s.param("hole_radius", 1.25, 2.5, "hole_radius", 0.05),
                                 depth="through", positions=positions, semantic_type="flange_bolt_holes")
    else:
        hd = s.param("hole_diameter", 2.5, 5, "hole_diameter", 0.05)
        head_d = d("head_diameter", hd + s.param("head_extra", 1.5, 3.5, "head_clearance", 0.05), "head_diameter")
        first_angle = s.choice([82, 90])
        for i, pos in enumerate(positions):
            if style == "countersink":
                angled = {"csk_angle": first_angle} if i == 0 and first_angle != 90 else {}
                body = part.countersink(name=f"flange_hole_{i + 1}", target=body.top_face(), diameter=hd, csk_diameter=head_d,
                                        **angled, position=pos, semantic_type="countersunk_hole")
            else:
                body = part.counterbore(name=f"flange_hole_{i + 1}", target=body.top_face(), diameter=hd, cbore_diameter=head_d,
                                        cbore_depth=d("cbore_depth", tf * 0.5, "counterbore_depth"), position=pos,
                                        semantic_type="counterbored_hole")
    if s.chance(0.5):
        body = ring_groove(d, part, body, rb, s.param("groove_depth", 0.4, 1.0, "groove_depth", 0.05),
                           d("groove_height", ls * 0.5, "groove_height"), s.param("groove_width", 1, 3, "groove_width", 0.05),
                           "oil_groove", "oil_groove")
    if s.chance(0.4):
        slot = part.box(name="oil_slot",
                        length=d("oil_slot_cut", s.param("oil_slot_depth", 0.3, 0.8, "slot_depth", 0.05) * 2, "slot_cut_depth"),
                        width=d("oil_slot_width", rb * s.param("oil_slot_ratio", 0.2, 0.35, "slot_ratio", 0.005), "slot_width"),
                        height=d("oil_slot_length", top * 0.8, "slot_length"),
                        origin=[rb, 0, d("oil_slot_center", top * 0.5, "slot_center_height")],
                        semantic_type="oil_slot_cutter")
        slots = part.circular_pattern(name="oil_slot_ring", target=slot, count=s.choice([2, 3, 4]), semantic_type="oil_slot_array")
        part.boolean_cut(name="oil_slots", target=body, tool=slots, semantic_type="oil_slots")


@template("cable_gland", level=3, category="fitting")
def cable_gland(s: Sampler, part: Any) -> None:
    """A cable gland: hex body (cone-chamfered or edge-chamfered), threaded neck, cap, bore, relief groove, seal ring."""
    d = Dims(s)
    rn = s.param("neck_radius", 6, 16, "neck_radius")
    af = d("across_flats", (rn + s.param("hex_margin", 5.5, 9, "hex_margin", 0.05)) * 2, "across_flats")
    hh = s.param("hex_height", 6, 14, "hex_height")
    nl = s.param("neck_length", 9, 20, "neck_length")
    nw = s.param("neck_wall", 2, 4, "wall_thickness", 0.05)
    if s.chance(0.5):
        body = part.prism(name="hex", sides=6, diameter=d("across_corners", af * HEX_CORNER, "across_corners"), height=hh,
                          semantic_type="hex_body")
    else:
        corners = ring_positions(d, "corner_offset", d("corner_radius", af * (HEX_CORNER * 0.5), "corner_radius"), 6, s.choice([15, 45]))
        sk = part.sketch_polygon(name="hex_profile", points=corners, closed=True, semantic_type="hex_profile")
        body = part.extrude(name="hex", profile=sk, height=hh, semantic_type="hex_body")
    finish = s.choice(["cone", "cone", "edge", "none"])
    if finish == "cone":
        top_r = d("chamfer_cone_top", af * 0.475, "cone_radius")
        cone = part.cone(name="chamfer_cone", bottom_radius=d("chamfer_cone_base", top_r + hh * 1.732, "cone_radius"), top_radius=top_r,
                         height=hh, semantic_type="chamfer_cone")
        body = part.boolean_intersect(name="chamfered_hex", target=body, tool=cone, semantic_type="chamfered_hex")
    elif finish == "edge":
        body = part.chamfer(name="chamfered_hex", target=body.edges(">Z"), distance=d("hex_chamfer", hh * 0.08, "chamfer_distance"),
                            semantic_type="edge_chamfer")
    body = part.boss(name="neck", target=body.bottom_face(), diameter=d("neck_diameter", rn * 2, "neck_diameter"), height=nl,
                     semantic_type="threaded_neck")
    if s.chance(0.7):
        hc = s.param("cap_height", 4, 12, "cap_height")
        body = part.boss(name="cap", target=body.top_face(), diameter=d("cap_diameter", af * 0.8, "cap_diameter"), height=hc,
                         semantic_type="gland_cap")
        if s.chance(0.5):
            if s.chance(0.6):
                count = s.integer(6, 12)
                grip_at = polar_point(d, "grip", d("cap_radius", af * 0.4, "cap_radius"), 180 / count)
                grip = part.cylinder(name="grip_flute",
                                     radius=d("grip_radius", af * s.param("grip_ratio", 0.02, 0.035, "flute_ratio", 0.001), "flute_radius"),
                                     height=hc, origin=[*grip_at,
                                                        d("grip_start", hh + hc * 0.25, "flute_start_height")], semantic_type="grip_cutter")
                grips = part.circular_pattern(name="grip_ring", target=grip, count=count, semantic_type="grip_array")
                body = part.boolean_cut(name="gripped_cap", target=body, tool=grips, semantic_type="gripped_cap")
        else:
            body = part.chamfer(name="domed_cap", target=body.edges(">Z"), distance=d("cap_chamfer", hc * 0.4, "chamfer_distance"),
                                semantic_type="tapered_cap")
    body = part.hole(name="cable_bore", target=body.bottom_face(), diameter=d("cable_bore_diameter", (rn - nw) * 2, "bore_diameter"),
                     semantic_type="cable_bore")
    tm = s.param("seal_section", 0.8, 1.8, "seal_radius", 0.05)
    relief = s.chance(0.8)
    gw = s.param("relief_width", 1, 2.5, "groove_width", 0.05) if relief else None
    zc: Coord | None
    if s.chance(0.5):
        groove_r = d("seal_groove_radius", rn + tm + s.param("seal_gap", 0.5, 1.5, "seal_gap", 0.05), "seal_ring_radius")
        ring = part.torus(name="seal_tool", major_radius=groove_r,
                          minor_radius=tm, semantic_type="seal_cutter")
        body = part.boolean_cut(name="seal_groove", target=body, tool=ring, semantic_type="seal_groove")
        zc = -gw if gw is not None else None
    else:
        ring = part.torus(name="seal_ring", major_radius=d("seal_ring_radius", rn + tm * 0.5, "seal_ring_radius"), minor_radius=tm,
                          semantic_type="o_ring")
        body = part.boolean_join(name="sealed", target=body, tool=ring, semantic_type="sealed_gland")
        zc = -d("relief_height", tm * 2 + gw, "groove_height") if gw is not None else None
    if relief and zc is not None and gw is not None:  # relief declares gw, gw places zc
        ring_groove(d, part, body, rn, s.param("relief_depth", 0.4, 1.2, "groove_depth", 0.05), zc, gw, "thread_relief", "thread_relief")


# L4 -------------------------------------------------------------------------------------------
def _spokes(s: Sampler, d: Dims, part: Any, rb: Any, hub_r: Any, inner_r: Any, rim_t: Any, width: Any) -> Any:
    """The spoke array, patterned about Z: tapered spokes extruded flush with the wheel's bottom face,
    box spokes on the rim's mid-plane, or round spokes (maybe clocked half a pitch)."""
    sw = s.param("spoke_width", 4, 12, "spoke_width")
    x_in = d("spoke_root", (rb + hub_r) * 0.5, "spoke_root_radius")
    x_out = d("spoke_tip", inner_r + rim_t * 0.5, "spoke_tip_radius")
    count = s.choice([4, 5, 6])
    kind = s.choice(["tapered", "tapered", "tapered", "box", "round", "round"])
    if kind == "tapered":
        root_w = d("spoke_half_width", sw * 0.5, "spoke_half_width")
        tip_w = d("spoke_tip_half_width", sw * 0.35, "spoke_half_width")
        outline = part.sketch_polygon(name="spoke_outline", points=[[x_in, -root_w], [x_out, -tip_w], [x_out, tip_w], [x_in, root_w]],
                                      closed=True, semantic_type="spoke_profile")
        spoke = part.extrude(name="spoke", profile=outline, height=s.param("spoke_thickness", 4, 12, "spoke_thickness"),
                             semantic_type="tapered_spoke")
    elif kind == "box":
        spoke = part.box(name="spoke", length=d("spoke_span", x_out - x_in, "spoke_length"), width=sw,
                         height=s.param("spoke_thickness", 4, 12, "spoke_thickness"),
                         origin=[d("spoke_center", (x_in + x_out) * 0.5, "spoke_center_radius"), 0,
                                 d("rim_mid_height", width * 0.5, "spoke_height")],
                         semantic_type="box_spoke")
    else:
        spoke = part.cylinder(name="spoke", radius=d("spoke_radius", sw * 0.5, "spoke_radius"),
                              height=d("spoke_span", x_out - x_in, "spoke_length"),
                              axis="X", origin=[x_in, 0, d("rim_mid_height", width * 0.5, "spoke_height")], semantic_type="round_spoke")
        if s.chance(0.4):
            spoke = part.rotate(name="spoke_clocked", target=spoke, angle=180 / count, semantic_type="spoke_clocking")
    return part.circular_pattern(name="spoke_ring", target=spoke, count=count, semantic_type="spoke_array")


@template("pulley_spoked", level=4, category="pulley")
def pulley_spoked(s: Sampler, part: Any) -> None:
    """A spoked pulley: chamfered rim and hub joined by patterned tapered, box or round spokes, bore, keyway, belt groove."""
    d = Dims(s)
    rb = s.param("bore_radius", 5, 12, "bore_radius")
    hw = s.param("hub_wall", 5, 12, "wall_thickness")
    hub_r = d("hub_radius", rb + hw, "hub_radius")
    width = s.param("rim_width", 16, 40, "rim_width")
    rim_t = s.param("rim_thickness", 4, 9, "rim_thickness")
    inner_r = d("rim_inner_radius", hub_r + s.param("spoke_length", 25, 70, "spoke_length"), "rim_inner_radius")
    outer_r = d("outer_radius", inner_r + rim_t, "outer_radius")
    hub_ext = s.param("hub_extension", 10, 24, "hub_extension")
    rim = part.tube(name="rim", outer_radius=outer_r, inner_radius=inner_r, height=width, semantic_type="pulley_rim")
    rim = part.chamfer(name="rim_chamfered", target=rim.edges("%CIRCLE"),
                       distance=s.param("rim_chamfer", 0.5, 1.5, "chamfer_distance", 0.05),
                       semantic_type="edge_chamfer")
    hub_len = d("hub_length", width + hub_ext, "hub_length")
    body = part.cylinder(name="hub", radius=hub_r, height=hub_len, semantic_type="pulley_hub")
    if s.chance(0.6):
        body = part.chamfer(name="hub_chamfered", target=body.edges("%CIRCLE"),
                            distance=s.param("hub_chamfer", 0.5, 1.5, "chamfer_distance", 0.05), semantic_type="edge_chamfer")
    if s.chance(0.6):  # on the bare hub, where the flat is the only planar face looking along +X
        body = set_screw_flat(s, d, part, body, hub_r, rb, width + hub_ext * 1.15, d("flat_length", hub_ext * 2, "flat_length"),
                              width + hub_ext * 0.575)
    spokes = _spokes(s, d, part, rb, hub_r, inner_r, rim_t, width)
    body = part.boolean_join(name="spoked_hub", target=body, tool=spokes, semantic_type="spoked_hub")
    body = part.boolean_join(name="wheel", target=body, tool=rim, semantic_type="wheel_union")
    body = part.hole(name="bore", target=body.bottom_face(), diameter=d("bore_diameter", rb * 2, "bore_diameter"), semantic_type="bore")
    groove = s.choice(["v", "round", "none"])
    if groove == "v":
        gd = s.param("groove_depth", 2, 3.5, "groove_depth", 0.05)
        gw = d("groove_top_width", width * s.param("groove_ratio", 0.35, 0.6, "groove_ratio", 0.005), "groove_width")
        body = v_groove(d, part, body, outer_r, gd, gw, d("rim_mid_height", width * 0.5, "spoke_height"), "belt_groove")
    elif groove == "round":
        sk = part.sketch_circle(name="groove_profile", plane="XZ", radius=s.param("groove_radius", 1.5, 3, "groove_radius", 0.05),
                                center=[outer_r, d("rim_mid_height", width * 0.5, "spoke_height")], semantic_type="round_belt_section")
        body = part.groove(name="belt_groove", target=body, sketch=sk, semantic_type="round_belt_groove")
    if s.chance(0.5):
        td = d("bush_thread_diameter", hw * s.param("bush_thread_ratio", 0.3, 0.4, "thread_ratio", 0.005), "thread_major_diameter")
        tdepth = d("bush_thread_depth", hub_ext * s.param("bush_depth_ratio", 0.3, 0.6, "depth_ratio", 0.005), "thread_depth")
        k = s.choice([2, 4])
        for i, pos in enumerate(ring_positions(d, "bush_offset", d("bush_circle_radius", rb + hw * 0.5, "bolt_circle_radius"), k, 45)):
            body = part.threaded_hole_on_face(name=f"bush_thread_{i + 1}", target=body.top_face(), major_diameter=td,
                                              pitch=d("bush_thread_pitch", td * 0.15, "thread_pitch"), depth=tdepth, offset=pos,
                                              semantic_type="taper_bush_thread")
    if s.chance(0.85):
        kd = s.param("key_depth", 1.5, 3, "key_depth", 0.05)
        keyway_box(d, part, body, s.param("key_width", 3, 6, "key_width", 0.05), rb + kd,
                   d("keyway_center", hub_len * 0.5, "keyway_center_height"),
                   hub_len * 3)
