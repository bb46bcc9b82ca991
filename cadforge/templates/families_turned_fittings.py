"""Turned shafts, bushings, fittings and housings of levels 3-4: keyed shafts, flanged bushings,
cable glands, spoked pulleys, round bearing housings, manifold caps and flanged spools.

Every dependent dimension is an expression of declared parameters, and parameter ranges are chosen
so that any combination inside them keeps walls, webs and margins positive.
"""

from __future__ import annotations

from cadforge.cad.handles import Handle
from cadforge.templates import Sampler, template
from cadforge.templates.placement import Coord, Point2, polar
from cadforge.templates.turned_features import HEX_CORNER, cut_flat, groove_rect, keyway_box, v_groove


@template("keyed_shaft", level=3, category="shaft")
def keyed_shaft(s: Sampler, part) -> None:
    """A stepped shaft of joined cylinders with chamfered ends, keyways, a retaining-ring groove and centre holes."""
    r0 = s.param("collar_radius", 8, 20, "radius")
    r_left = r0 - s.param("left_step", 1, 2.5, "offset", 0.05)
    l_left = s.param("left_length", 16, 50, "length")
    l_col = s.param("collar_length", 5, 25, "length")
    r_right = r0 - s.param("right_step", 1, 2.5, "offset", 0.05)
    l_right = s.param("right_length", 16, 60, "length")
    sections = [(r_left, l_left), (r0, l_col), (r_right, l_right)]
    if s.chance(0.5):
        sections.append((r_right - s.param("end_step", 1, 2.5, "offset", 0.05), s.param("end_length", 12, 30, "length")))
    z: Coord = 0
    starts = []
    body: Handle | None = None
    for i, (r, length) in enumerate(sections):
        starts.append(z)
        cyl = part.cylinder(radius=r, height=length, origin=(0, 0, z),
                            label="shaft_body" if i != 1 else "round_boss_body").named(f"step_{i + 1}")
        body = cyl if body is None else part.join(target=body, tool=cyl, label="joined_body").named(f"shaft_{i + 1}")
        z = z + length
    total = z
    assert body is not None  # there are three or four sections
    ce = s.param("end_chamfer", 0.5, 1.5, "offset", 0.05)
    body = part.chamfer(target=body, edges=body.edges("<Z"), distance=ce, label="lead_in_chamfer").named("chamfer_left")
    body = part.chamfer(target=body, edges=body.edges(">Z"), distance=ce, label="lead_in_chamfer").named("chamfer_right")
    ends = body
    kw = s.param("key_width", 2, 5, "width", 0.05)
    kd = s.param("key_depth", 1, 2.5, "depth", 0.05)
    milled = s.chance(0.6)

    def keyway(body, r, z0, length, side, name):
        if milled:
            wp = part.workplane(plane="YZ" if side == "+X" else "XZ", offset=r).named(f"{name}_plane")
            sk = part.sketch_slot(plane=wp, length=length * 0.4, width=kw, center=(0, z0 + length / 2), angle=90,
                                  label="slot_profile").named(f"{name}_profile")
            return part.face_extrude_cut(target=body, sketch=sk, depth=kd, label="face_cutout").named(name)
        if side == "+X":
            tool = part.box(length=kd * 2, width=kw, height=length * 0.5, origin=(r, 0, z0 + length * 0.25), label="stock_block")
        else:
            tool = part.box(length=kw, width=kd * 2, height=length * 0.5, origin=(0, -r, z0 + length * 0.25), label="stock_block")
        tool.named(f"{name}_tool")
        return part.cut_solid(target=body, tool=tool, label="cut_body").named(name)

    body = keyway(body, r_left, 0, l_left, "+X", "keyway")
    if s.chance(0.4):
        wf = r_left * s.param("wrench_flat_ratio", 0.08, 0.15, "ratio", 0.002)
        for i, side in enumerate(("+Y", "-Y")):
            body = cut_flat(part, body, r_left, wf, -l_left, l_left * 1.2, side, f"wrench_flat_{i + 1}")
    if s.chance(0.4):
        body = keyway(body, r_right, starts[2], l_right, "-Y", "keyway_2")
    r_last, _ = sections[-1]
    if s.chance(0.75):
        sk = groove_rect(part, r_last, s.param("groove_depth", 0.3, 0.9, "depth", 0.05),
                          total - s.param("groove_offset", 3, 6, "offset", 0.05),
                          s.param("groove_width", 0.8, 1.8, "width", 0.05), "groove_profile")
        body = part.groove(target=body, sketch=sk, axis="Z", label="turned_groove").named("ring_groove")
    if s.chance(0.5):
        cd = s.param("centre_drill", 1.5, 3, "diameter", 0.05)
        body = part.countersink(target=body, face=ends.bottom_face(), diameter=cd, csk_diameter=cd * 2.2, csk_angle=60,
                                depth=cd * 2.5).named("centre_hole")
    if s.chance(0.4):
        part.threaded_hole(target=body, face=ends.top_face(), diameter=r_last, pitch=r_last * 0.15,
                           depth=r_last * 1.5).named("end_thread")


@template("bushing_flanged", level=3, category="bushing")
def bushing_flanged(s: Sampler, part) -> None:
    """A flanged bushing turned from one profile, with countersunk or plain flange holes, oil groove and flat."""
    rb = s.param("bore_radius", 3, 14, "radius")
    ro = rb + s.param("wall", 2.5, 8, "wall")
    overhang = s.param("flange_overhang", 12, 22, "offset")
    rf = ro + overhang
    ls = s.param("sleeve_length", 8, 40, "length")
    top = ls + s.param("flange_thickness", 2.5, 8, "thickness")
    c1 = s.param("lead_chamfer", 0.4, 1.2, "offset", 0.05) if s.chance(0.7) else None
    c2 = s.param("flange_chamfer", 0.4, 1.2, "offset", 0.05) if s.chance(0.7) else None
    c3 = s.param("bore_chamfer", 0.4, 1.2, "offset", 0.05) if s.chance(0.6) else None
    pts: list[Point2] = [(rb, 0)]
    pts += [(ro - c1, 0), (ro, c1)] if c1 is not None else [(ro, 0)]
    pts += [(ro, ls), (rf, ls)]
    pts += [(rf, top - c2), (rf - c2, top)] if c2 is not None else [(rf, top)]
    pts += [(rb + c3, top), (rb, top - c3)] if c3 is not None else [(rb, top)]
    profile = part.sketch_polyline(plane="XZ", points=pts, label="polyline_profile").named("profile")
    rev = part.revolve(sketch=profile, angle=360, axis="Z", label=s.choice(["turned_profile", "revolved_body"])).named("bushing")
    body = rev
    flat = s.chance(0.35)
    if flat:
        body = part.split(target=body, plane="YZ", offset=rf - s.param("flat_depth", 1, 3, "depth", 0.05), keep="negative",
                          label="trimmed_body").named("anti_rotation_flat")
    style = s.choice(["countersink", "countersink", "plain", "counterbore"])
    count = s.integer(3, 5) if flat else s.integer(4, 8 if style == "plain" else 6)
    start = 180 / count if flat else s.choice([0, 30, 45])
    bc_r = ro + overhang / 2
    hd = s.param("hole_diameter", 2.5, 5, "diameter", 0.05)
    if style == "plain":
        body = part.bolt_circle(target=body, face=rev.top_face(), diameter=hd, count=count, radius=bc_r, start_angle=start,
                                label="flange_bolt_holes").named("flange_holes")
    else:
        extra = s.param("head_extra", 1.5, 3.5, "diameter", 0.05)
        for i in range(count):
            pos = polar(bc_r, start + 360 * i / count)
            if style == "countersink":
                body = part.countersink(target=body, face=rev.top_face(), diameter=hd, csk_diameter=hd + extra,
                                        csk_angle=s.choice([82, 90]) if i == 0 else 90, position=pos).named(f"flange_hole_{i + 1}")
            else:
                body = part.counterbore(target=body, face=rev.top_face(), diameter=hd, cbore_diameter=hd + extra,
                                        cbore_depth=(top - ls) * 0.5, position=pos).named(f"flange_hole_{i + 1}")
    if s.chance(0.5):
        sk = groove_rect(part, rb, s.param("groove_depth", 0.4, 1.0, "depth", 0.05), ls / 2,
                          s.param("groove_width", 1, 3, "width", 0.05), "groove_profile")
        body = part.groove(target=body, sketch=sk, axis="Z", label="seal_groove").named("oil_groove")
    if s.chance(0.4):
        slot = part.box(length=s.param("oil_slot_depth", 0.3, 0.8, "depth", 0.05) * 2,
                        width=rb * s.param("oil_slot_ratio", 0.2, 0.35, "ratio", 0.005), height=top * 0.8,
                        origin=(rb, 0, top * 0.1), label="stock_block").named("oil_slot")
        part.circular_pattern(target=body, tool=slot, count=s.choice([2, 3, 4]), mode="cut",
                              label="circular_feature_pattern").named("oil_slots")


@template("cable_gland", level=3, category="fitting")
def cable_gland(s: Sampler, part) -> None:
    """A cable gland: hex body (cone-chamfered or edge-chamfered), threaded neck, cap, bore, relief groove, seal ring."""
    rn = s.param("neck_radius", 6, 16, "radius")
    across_flats = (rn + s.param("hex_margin", 5.5, 9, "offset", 0.05)) * 2
    hh = s.param("hex_height", 6, 14, "height")
    nl = s.param("neck_length", 9, 20, "length")
    nw = s.param("neck_wall", 2, 4, "wall", 0.05)
    if s.chance(0.5):
        hexagon = part.prism(sides=6, diameter=across_flats * HEX_CORNER, height=hh, label="hex_body").named("hex")
    else:
        sk = part.sketch_polygon(plane="XY", sides=6, diameter=across_flats * HEX_CORNER, angle=s.choice([0, 30]),
                                 label="polygon_profile").named("hex_profile")
        hexagon = part.extrude(sketch=sk, distance=hh, label="extruded_solid").named("hex")
    body = hexagon
    finish = s.choice(["cone", "cone", "edge", "none"])
    if finish == "cone":
        cone = part.cone(bottom_radius=across_flats * 0.475 + hh * 1.732, top_radius=across_flats * 0.475, height=hh,
                         label="conical_body").named("chamfer_cone")
        body = part.intersect_solid(target=body, tool=cone, label="trimmed_envelope").named("chamfered_hex")
    elif finish == "edge":
        body = part.chamfer(target=body, edges=body.edges(">Z"), distance=hh * 0.08, label="edge_chamfer").named("chamfered_hex")
    neck = part.cylinder(radius=rn, height=nl + hh * 0.5, origin=(0, 0, -nl), label="shaft_body").named("neck")
    body = part.join(target=body, tool=neck, label="merged_feature").named("gland_body")
    if s.chance(0.7):
        hc = s.param("cap_height", 4, 12, "height")
        if s.chance(0.5):
            cap = part.cylinder(radius=across_flats * 0.4, height=hc + hh * 0.2, origin=(0, 0, hh * 0.8),
                                label="round_boss_body").named("cap")
            if s.chance(0.6):
                grip = part.box(length=across_flats * 0.06, width=across_flats * s.param("grip_ratio", 0.04, 0.07, "ratio", 0.001),
                                height=hc, origin=(across_flats * 0.4, 0, hh + hc * 0.25), label="stock_block").named("grip_flute")
                cap = part.circular_pattern(target=cap, tool=grip, count=s.integer(6, 12), mode="cut",
                                            label="circular_feature_pattern").named("gripped_cap")
        else:
            cap = part.cone(bottom_radius=across_flats * 0.4, top_radius=across_flats * 0.3, height=hc + hh * 0.2,
                            origin=(0, 0, hh * 0.8), label="conical_body").named("cap")
        body = part.join(target=body, tool=cap, label="merged_feature").named("capped")
    body = part.hole(target=body, face=neck.bottom_face(), diameter=(rn - nw) * 2, label="bore").named("cable_bore")
    tm = s.param("seal_section", 0.8, 1.8, "radius", 0.05)
    relief = s.chance(0.8)
    gw = s.param("relief_width", 1, 2.5, "width", 0.05) if relief else None
    seal_cut = s.chance(0.5)
    if seal_cut:
        ring = part.torus(major_radius=rn + tm + s.param("seal_gap", 0.5, 1.5, "clearance", 0.05), minor_radius=tm,
                          label="o_ring_body").named("seal_tool")
        body = part.cut_solid(target=body, tool=ring, label="cut_body").named("seal_groove")
        zc = -gw if gw is not None else None
    else:
        ring = part.torus(major_radius=rn + tm * 0.5, minor_radius=tm, origin=(0, 0, -tm * 0.6),
                          label="o_ring_body").named("seal_ring")
        body = part.join(target=body, tool=ring, label="merged_feature").named("sealed")
        zc = -(tm * 2 + gw) if gw is not None else None
    if relief:
        sk = groove_rect(part, rn, s.param("relief_depth", 0.4, 1.2, "depth", 0.05), zc, gw, "relief_profile")
        part.groove(target=body, sketch=sk, axis="Z", label="turned_groove").named("thread_relief")


# L4 -------------------------------------------------------------------------------------------
@template("pulley_spoked", level=4, category="pulley")
def pulley_spoked(s: Sampler, part) -> None:
    """A spoked pulley: chamfered rim and hub joined by patterned box or round spokes, bore, keyway, belt groove."""
    rb = s.param("bore_radius", 5, 12, "radius")
    hw = s.param("hub_wall", 5, 12, "wall")
    hub_r = rb + hw
    width = s.param("rim_width", 16, 40, "width")
    rim_t = s.param("rim_thickness", 4, 9, "thickness")
    inner_r = hub_r + s.param("spoke_length", 25, 70, "length")
    outer_r = inner_r + rim_t
    hub_ext = s.param("hub_extension", 10, 24, "length")
    rim = part.tube(outer_radius=outer_r, inner_radius=inner_r, height=width, label="tube_body").named("rim")
    rim = part.chamfer(target=rim, edges=rim.edges("%CIRCLE"), distance=s.param("rim_chamfer", 0.5, 1.5, "offset", 0.05),
                       label="edge_chamfer").named("rim_chamfered")
    hub_z0 = -hub_ext * 0.25
    hub = part.cylinder(radius=hub_r, height=width + hub_ext, origin=(0, 0, hub_z0), label="round_boss_body").named("hub")
    body = hub
    if s.chance(0.6):
        body = part.chamfer(target=hub, edges=hub.edges("%CIRCLE"), distance=s.param("hub_chamfer", 0.5, 1.5, "offset", 0.05),
                            label="edge_chamfer").named("hub_chamfered")
    sw = s.param("spoke_width", 4, 12, "width")
    x_in = (rb + hub_r) / 2
    x_out = inner_r + rim_t / 2
    if s.chance(0.65):
        st = s.param("spoke_thickness", 4, 12, "thickness")
        spoke = part.box(length=x_out - x_in, width=sw, height=st, origin=((x_in + x_out) / 2, 0, width / 2 - st / 2),
                         label="stock_block").named("spoke")
    else:
        spoke = part.cylinder(radius=sw / 2, height=x_out - x_in, axis="X", origin=(x_in, 0, width / 2),
                              label="shaft_body").named("spoke")
    count = s.choice([4, 5, 6])
    if s.chance(0.4):
        spoke = part.rotate(target=spoke, axis="Z", angle=180 / count, label="rotated_body").named("spoke_clocked")
    body = part.circular_pattern(target=body, tool=spoke, count=count, mode="add", label="spoke_array").named("spokes")
    body = part.join(target=body, tool=rim, label="merged_feature").named("wheel")
    body = part.hole(target=body, face=hub.bottom_face(), diameter=rb * 2, label="bore").named("bore")
    groove = s.choice(["v", "round", "none"])
    if groove == "v":
        gd = s.param("groove_depth", 2, 3.5, "depth", 0.05)
        body = v_groove(part, body, outer_r, gd, width * s.param("groove_ratio", 0.35, 0.6, "ratio", 0.005), width / 2, "belt_groove")
    elif groove == "round":
        sk = part.sketch_circle(plane="XZ", radius=s.param("groove_radius", 1.5, 3, "radius", 0.05), center=(outer_r, width / 2),
                                label="circular_profile").named("groove_profile")
        body = part.groove(target=body, sketch=sk, axis="Z", label="turned_groove").named("belt_groove")
    if s.chance(0.6):
        fd = s.param("flat_depth", 0.8, 2, "depth", 0.05)
        protrusion = hub_ext * 0.75
        flat = cut_flat(part, body, hub_r, fd, width + protrusion * 0.15, protrusion * 2, "+X", "screw_flat")
        ss = s.param("set_screw_diameter", 3, 5, "diameter", 0.05)
        body = part.threaded_hole(target=flat, face=flat.faces("+X"), diameter=ss, pitch=ss * 0.15,
                                  depth=hub_r - fd - rb * 0.5).named("set_screw")
    if s.chance(0.5):
        td = hw * s.param("bush_thread_ratio", 0.3, 0.4, "ratio", 0.005)
        tdepth = hub_ext * s.param("bush_depth_ratio", 0.3, 0.6, "ratio", 0.005)
        k = s.choice([2, 4])
        for i in range(k):
            body = part.threaded_hole(target=body, face=hub.top_face(), diameter=td, pitch=td * 0.15, depth=tdepth,
                                      position=polar(rb + hw / 2, 45 + 360 * i / k)).named(f"bush_thread_{i + 1}")
    if s.chance(0.85):
        kd = s.param("key_depth", 1.5, 3, "depth", 0.05)
        keyway_box(part, body, s.param("key_width", 3, 6, "width", 0.05), rb + kd, hub_z0 - width, (width + hub_ext) * 3)


@template("bearing_housing_round", level=4, category="housing")
def bearing_housing_round(s: Sampler, part) -> None:
    """A round flanged bearing housing: revolved body, bearing-seat counterbore, circlip groove, bolt circle,
    gussets, seal recess and a grease port on a milled flat."""
    seat_r = s.param("bearing_radius", 10, 30, "radius")
    wall = s.param("wall", 5, 10, "wall")
    body_r = seat_r + wall
    overhang = s.param("flange_overhang", 10, 22, "offset")
    flange_r = body_r + overhang
    tf = s.param("flange_thickness", 6, 14, "thickness")
    body_h = s.param("body_height", 20, 40, "height")
    top = tf + body_h
    if s.chance(0.5):
        sp_h = s.param("spigot_height", 2, 5, "height", 0.05)
        sp_r = body_r - wall * 0.5
        pts = [(0, -sp_h), (sp_r, -sp_h), (sp_r, 0), (flange_r, 0)]
    else:
        pts = [(0, 0), (flange_r, 0)]
    if s.chance(0.5):
        c = s.param("flange_chamfer", 0.6, 1.5, "offset", 0.05)
        pts += [(flange_r, tf - c), (flange_r - c, tf)]
    else:
        pts.append((flange_r, tf))
    pts += [(body_r, tf), (body_r, top), (0, top)]
    profile = part.sketch_polyline(plane="XZ", points=pts, label="polyline_profile").named("profile")
    rev = part.revolve(sketch=profile, angle=360, axis="Z", label=s.choice(["revolved_body", "turned_profile"])).named("housing")
    fr = wall * s.param("top_fillet_ratio", 0.12, 0.25, "ratio", 0.005)
    body = part.fillet(target=rev, edges=rev.edges(">Z"), radius=fr, label=s.choice(["edge_fillet", "blend_fillet"])).named("rounded")
    if s.chance(0.6):
        body = part.chamfer(target=body, edges=body.edges("<Z"), distance=s.param("base_chamfer", 0.5, 1.5, "offset", 0.05),
                            label="edge_chamfer").named("base_chamfered")
    count = s.choice([3, 4, 6, 8])
    if s.chance(0.65):
        rib_h = body_h * 0.35
        x_in = body_r - wall * 0.3
        x_out = body_r + overhang * 0.8
        rib_pts = [(x_in, tf * 0.5), (x_out, tf * 0.5), (x_out, tf), (x_in, tf + rib_h)]
        rib_sk = part.sketch_polyline(plane="XZ", points=rib_pts, label="polyline_profile").named("gusset_profile")
        rib = part.extrude(sketch=rib_sk, distance=s.param("gusset_thickness", 3, 6, "thickness", 0.05), direction="both",
                           label="extruded_profile_body").named("gusset")
        rib = part.rotate(target=rib, axis="Z", angle=180 / count, label="rotated_body").named("gusset_clocked")
        body = part.circular_pattern(target=body, tool=rib, count=count, mode="add", label="circular_feature_pattern").named("gussets")
    shoulder = s.param("seat_shoulder", 2, 6, "offset", 0.05)
    bw = s.param("bearing_width", 5, 12, "width", 0.05)
    body = part.counterbore(target=body, face=rev.top_face(), diameter=(seat_r - shoulder) * 2, cbore_diameter=seat_r * 2,
                            cbore_depth=bw, label="counterbored_hole").named("bearing_seat")
    if s.chance(0.6):
        sk = groove_rect(part, seat_r, s.param("circlip_depth", 0.5, 1.2, "depth", 0.05),
                         top - s.param("circlip_offset", 1.5, 3, "offset", 0.05),
                         s.param("circlip_width", 0.8, 1.6, "width", 0.05), "circlip_profile")
        body = part.groove(target=body, sketch=sk, axis="Z", label="seal_groove").named("circlip_groove")
    if s.chance(0.5):
        body = part.hole(target=body, face=rev.bottom_face(),
                         diameter=(seat_r - shoulder + s.param("seal_step", 1.5, 4, "offset", 0.05)) * 2,
                         depth=s.param("seal_depth", 1.5, 3.5, "depth", 0.05), label="blind_hole").named("seal_recess")
    if s.chance(0.6):
        k = s.choice([4, 6])
        body = part.bolt_circle(target=body, face=rev.top_face(), diameter=wall * 0.2, count=k, radius=seat_r + wall / 2,
                                start_angle=180 / k, depth=bw * s.param("cover_hole_depth_ratio", 0.3, 0.6, "ratio", 0.005),
                                label="bolt_circle").named("cover_holes")
    body = part.bolt_circle(target=body, face=rev.bottom_face(), diameter=s.param("bolt_diameter", 4, 8, "diameter", 0.05), count=count,
                            radius=body_r + overhang / 2, label=s.choice(["flange_bolt_holes", "bolt_circle"])).named("bolt_holes")
    fd = s.param("flat_depth", 1, 2.5, "depth", 0.05)
    z0 = tf + body_h * 0.45
    band = top - body_h * 0.1 - fr - z0
    flat = cut_flat(part, body, body_r, fd, z0, band, "+X", "port_flat")
    gd = s.param("grease_port_diameter", 3, 4.5, "diameter", 0.05)
    body = part.threaded_hole(target=flat, face=flat.faces("+X"), diameter=gd, pitch=gd * 0.15, depth=wall).named("grease_port")
    if s.chance(0.4):
        flat2 = cut_flat(part, body, body_r, fd, z0, band, "-X", "drain_flat")
        part.threaded_hole(target=flat2, face=flat2.faces("-X"), diameter=gd, pitch=gd * 0.15, depth=wall).named("drain_port")


@template("turned_manifold_cap", level=4, category="cap")
def turned_manifold_cap(s: Sampler, part) -> None:
    """A turned manifold cap: revolved flange/body/boss trimmed square (intersect) or D-flatted (split), with
    a cavity, corner bolt holes, a tapped top port and tapped side ports on milled flats."""
    body_r = s.param("body_radius", 18, 35, "radius")
    half_side = body_r + s.param("flange_overhang", 11, 22, "offset")
    flange_r = half_side + s.param("corner_overhang", 3, 8, "offset", 0.05)
    tf = s.param("flange_thickness", 5, 12, "thickness")
    bh = s.param("body_height", 14, 30, "height")
    th = s.param("boss_height", 3, 8, "height")
    boss_r = body_r - s.param("boss_inset", 4, 10, "offset")
    c = s.param("body_chamfer", 0.5, 1.5, "offset", 0.05)
    z_body = tf + bh
    pts = [(0, 0), (flange_r, 0), (flange_r, tf), (body_r, tf), (body_r, z_body - c), (body_r - c, z_body),
           (boss_r, z_body), (boss_r, z_body + th), (0, z_body + th)]
    profile = part.sketch_polyline(plane="XZ", points=pts, label="irregular_profile").named("profile")
    rev = part.revolve(sketch=profile, angle=360, axis="Z", label="turned_profile").named("cap_blank")
    body = rev
    if s.chance(0.5):
        body = part.chamfer(target=rev, edges=rev.edges(">Z"), distance=s.param("boss_chamfer", 0.5, 1.5, "offset", 0.05),
                            label="edge_chamfer").named("boss_chamfered")
    wall = s.param("wall", 4, 8, "wall", 0.05)
    fd = s.param("flat_depth", 1, 2.5, "depth", 0.05)
    z0 = tf + bh * 0.1
    ports = s.choice([["+X"], ["+X", "-X"], ["+X", "-X"], ["+X", "+Y"], ["+X", "-X", "+Y"]])
    for i, side in enumerate(ports):
        body = cut_flat(part, body, body_r, fd, z0, bh * 0.6, side, f"port_flat_{i + 1}")
    flats = body
    if s.chance(0.55):
        envelope = part.box(length=half_side * 2, width=half_side * 2, height=(z_body + th) * 2, origin=(0, 0, -(z_body + th) / 2),
                            label="stock_block").named("square_envelope")
        body = part.intersect_solid(target=body, tool=envelope, label="trimmed_envelope").named("square_flange")
    else:
        body = part.split(target=body, plane="YZ", offset=half_side, keep="negative", label="trimmed_body").named("flange_flat")
        if s.chance(0.6):
            body = part.split(target=body, plane="YZ", offset=-half_side, keep="positive", label="trimmed_body").named("flange_flats")
    trimmed = body
    if s.chance(0.6):
        body = part.chamfer(target=body, edges=trimmed.edges("<Z"), distance=s.param("base_chamfer", 0.5, 1.2, "offset", 0.05),
                            label="edge_chamfer").named("base_chamfered")
    cavity_d = (body_r - wall) * 2
    if s.chance(0.5):
        body = part.hole(target=body, face=rev.bottom_face(), diameter=cavity_d, depth=tf + bh * 0.75, label="blind_hole").named("cavity")
    else:
        body = part.counterbore(target=body, face=rev.bottom_face(), diameter=cavity_d * 0.7, cbore_diameter=cavity_d,
                                cbore_depth=tf + bh * 0.75, depth=tf + bh * 0.75 + s.param("sump_depth", 1, 4, "depth", 0.05),
                                label="counterbored_hole").named("cavity")
    hd = s.param("bolt_diameter", 4, 6, "diameter", 0.05)
    bc_r = flange_r - s.param("bolt_inset", 4.5, 8, "offset", 0.05)
    if s.chance(0.5):
        body = part.bolt_circle(target=body, face=rev.bottom_face(), diameter=hd, count=4, radius=bc_r, start_angle=45,
                                label="flange_bolt_holes").named("bolt_holes")
    else:
        flange_top = rev.faces("+Z")  # the flange's annular top face (the largest upward face)
        extra = s.param("cbore_extra", 1.5, 2.5, "diameter", 0.05)
        cb_depth = tf * s.param("cbore_depth_ratio", 0.25, 0.5, "ratio", 0.005)
        for i in range(4):
            body = part.counterbore(target=body, face=flange_top, diameter=hd, cbore_diameter=hd + extra, cbore_depth=cb_depth,
                                    position=polar(bc_r, 45 + 90 * i)).named(f"bolt_hole_{i + 1}")
    if s.chance(0.5):
        sk = part.sketch_rectangle(plane="XZ", width=s.param("seal_groove_width", 1.5, 3, "width", 0.05),
                                   height=s.param("seal_groove_depth", 1, 2, "depth", 0.05) * 2, center=(body_r, 0),
                                   label="rectangular_profile").named("seal_profile")
        body = part.groove(target=body, sketch=sk, axis="Z", label="seal_groove").named("face_seal_groove")
    if s.chance(0.5):
        fe = half_side - body_r
        body = part.hole_pattern(target=body, face=rev.bottom_face(), diameter=fe * 0.3, count=2, spacing=(body_r + fe / 2) * 2,
                                 angle=90, depth=tf * s.param("dowel_depth_ratio", 0.4, 0.8, "ratio", 0.005),
                                 label="hole_row").named("dowel_holes")
    port_d = s.param("top_port_diameter", 6, 12, "diameter", 0.05)
    body = part.threaded_hole(target=body, face=rev.top_face(), diameter=port_d, pitch=port_d * 0.12, depth=th + bh * 0.5).named("top_port")
    side_d = s.param("side_port_diameter", 4, 8, "diameter", 0.05)
    for i, side in enumerate(ports):
        body = part.threaded_hole(target=body, face=flats.faces(side), diameter=side_d, pitch=side_d * 0.12,
                                  depth=wall).named(f"side_port_{i + 1}")


@template("flanged_spool", level=4, category="pipe_spool")
def flanged_spool(s: Sampler, part) -> None:
    """A flanged pipe spool: drilled weld-neck flanges positioned by rotate/translate, a pipe, a branch nozzle."""
    r_in = s.param("bore_radius", 8, 30, "radius")
    pw = s.param("pipe_wall", 2.5, 6, "wall", 0.05)
    rp = r_in + pw
    overhang = s.param("flange_overhang", 16, 32, "offset")
    tf = s.param("flange_thickness", 6, 14, "thickness")
    length = s.param("spool_length", 140, 260, "length")
    flange = part.cylinder(radius=rp + overhang, height=tf, label="round_boss_body").named("flange")
    fl = part.chamfer(target=flange, edges=flange.edges("%CIRCLE"), distance=s.param("flange_chamfer", 0.5, 1.5, "offset", 0.05),
                      label="edge_chamfer").named("flange_chamfered")
    if s.chance(0.6):
        neck = part.cone(bottom_radius=rp + overhang * 0.15, top_radius=rp, height=s.param("neck_height", 4, 12, "height"),
                         origin=(0, 0, tf * 0.5), label="conical_body").named("weld_neck")
        fl = part.join(target=fl, tool=neck, label="merged_feature").named("neck_flange")
    count = s.choice([6, 8, 8, 12])
    fl = part.bolt_circle(target=fl, face=flange.bottom_face(), diameter=s.param("bolt_diameter", 4, 8, "diameter", 0.05), count=count,
                          radius=rp + overhang / 2, depth=tf * 2, label="flange_bolt_holes").named("drilled_flange")
    if s.chance(0.6):
        fl = part.boss(target=fl, face=flange.bottom_face(), diameter=(rp + overhang * 0.15) * 2,
                       height=s.param("raised_face_height", 1, 3, "height", 0.05), label="standoff_boss").named("raised_face")
    flipped = part.rotate(target=fl, axis="X", angle=180, label="rotated_body").named("flange_flipped")
    if s.chance(0.4):
        flipped = part.rotate(target=flipped, axis="Z", angle=180 / count, label="rotated_body").named("flange_clocked")
    far = part.translate(target=flipped, offset=(0, 0, length), label="positioned_body").named("far_flange")
    pipe = part.cylinder(radius=rp, height=length - tf, origin=(0, 0, tf * 0.5), label="shaft_body").named("pipe")
    body = part.join(target=pipe, tool=fl, label="joined_body").named("spool_1")
    body = part.join(target=body, tool=far, label="joined_body").named("spool")
    branch = s.chance(0.5)
    if branch:
        nl = s.param("nozzle_length", 10, 40, "length")
        nozzle = part.cylinder(radius=rp * 0.5, height=rp + nl, axis="X", origin=(0, 0, length / 2),
                               label="shaft_body").named("nozzle")
        if s.chance(0.5):
            nft = s.param("nozzle_flange_thickness", 3, 8, "thickness", 0.05)
            nfo = s.param("nozzle_flange_overhang", 5, 12, "offset", 0.05)
            nflange = part.cylinder(radius=rp * 0.5 + nfo, height=nft, axis="X", origin=(rp + nl - nft, 0, length / 2),
                                    label="round_boss_body").named("nozzle_flange")
            nflange = part.bolt_circle(target=nflange, face=nflange.faces(">X"), diameter=nfo * 0.4, count=4,
                                       radius=rp * 0.5 + nfo / 2, start_angle=45, depth=nft * 2,
                                       label="bolt_circle").named("nozzle_flange_drilled")
            nozzle = part.join(target=nozzle, tool=nflange, label="merged_feature").named("flanged_nozzle")
        else:
            nozzle = part.chamfer(target=nozzle, edges=nozzle.edges(">X"), distance=pw * 0.3,
                                  label="edge_chamfer").named("nozzle_chamfered")
        body = part.join(target=body, tool=nozzle, label="merged_feature").named("branched")
    body = part.hole(target=body, face=body.bottom_face(), diameter=r_in * 2, label="bore").named("bore")
    if branch:
        body = part.hole(target=body, face=nozzle.faces(">X"), diameter=(rp * 0.5 - pw) * 2, depth=rp + nl,
                         label="bore").named("nozzle_bore")
    if s.chance(0.4):
        part.rotate(target=body, axis="Y", angle=90, label="rotated_body").named("laid_along_x")
