"""Turned (revolved) families of levels 1-3: turned stock, washers, dowel pins, standoffs, hubs,
V pulleys, shaft couplings, gear blanks and knobs.

Every dependent dimension is an expression of declared parameters, and parameter ranges are chosen
so that any combination inside them keeps walls, webs and margins positive.
"""

from __future__ import annotations

from cadforge.templates import Sampler, template
from cadforge.templates.placement import Coord, Point2, polar
from cadforge.templates.turned_features import HEX_CORNER, OCT_CORNER, cut_flat, groove_rect, keyway_box, v_groove


# L1 -------------------------------------------------------------------------------------------
@template("turned_primitive", level=1, category="stock")
def turned_primitive(s: Sampler, part) -> None:
    """A single turned primitive (cylinder, cone, sphere or torus), maybe with one edge break or trim."""
    kind = s.choice(["cylinder", "cylinder", "cone", "cone", "sphere", "torus"])
    if kind == "cylinder":
        radius = s.param("radius", 4, 50, "radius", 0.05)
        length = s.param("length", 5, 150, "length", 0.05)
        body = part.cylinder(radius=radius, height=length, axis=s.choice(["Z", "X", "Y"]),
                             label=s.choice(["cylindrical_stock", "shaft_body", "round_boss_body"])).named("blank")
        finish = s.choice(["none", "chamfer", "chamfer", "fillet"])
        if finish != "none":
            edge = s.param("edge_break", 0.2, 2.0, "offset", 0.05)
            if finish == "chamfer":
                part.chamfer(target=body, edges=body.edges("%CIRCLE"), distance=edge,
                             label=s.choice(["edge_chamfer", "lead_in_chamfer"])).named("broken_edges")
            else:
                part.fillet(target=body, edges=body.edges("%CIRCLE"), radius=edge, label="edge_fillet").named("rounded")
    elif kind == "cone":
        bottom = s.param("bottom_radius", 6, 50, "radius", 0.05)
        pointed = s.chance(0.3)
        top = 0 if pointed else s.param("top_radius", 1, 5, "radius", 0.05)
        height = s.param("height", 5, 100, "height", 0.05)
        body = part.cone(bottom_radius=bottom, top_radius=top, height=height,
                         label=s.choice(["conical_body", "tapered_tip"])).named("cone")
        if s.chance(0.6):
            part.chamfer(target=body, edges=body.edges("<Z"), distance=s.param("base_chamfer", 0.2, 1.5, "offset", 0.05),
                         label="edge_chamfer").named("chamfered")
    elif kind == "sphere":
        radius = s.param("radius", 4, 50, "radius", 0.05)
        body = part.sphere(radius=radius, label=s.choice(["spherical_body", "ball_knob"])).named("ball")
        trim = s.choice(["none", "flat", "flat", "half"])
        if trim == "flat":
            flat = s.param("flat_depth", 0.5, 3.5, "depth", 0.05)
            part.split(target=body, plane="XY", offset=flat - radius, keep="positive", label="trimmed_body").named("flat_ball")
        elif trim == "half":
            part.split(target=body, plane=s.choice(["XY", "YZ"]), offset=0, keep=s.choice(["positive", "negative"]),
                       label="split_half").named("dome")
    else:
        major = s.param("major_radius", 10, 60, "radius", 0.05)
        minor = s.param("minor_radius", 1.5, 8, "radius", 0.05)
        body = part.torus(major_radius=major, minor_radius=minor, label=s.choice(["toroidal_ring", "o_ring_body"])).named("ring")
        if s.chance(0.4):
            part.split(target=body, plane=s.choice(["XY", "XZ"]), offset=0, keep=s.choice(["positive", "negative"]),
                       label="split_half").named("half_ring")


# L2 -------------------------------------------------------------------------------------------
@template("plain_washer", level=2, category="washer")
def plain_washer(s: Sampler, part) -> None:
    """A flat, split-lock or tooth-lock washer: a turned ring with optional chamfers, slit or teeth."""
    ri = s.param("inner_radius", 2, 20, "radius", 0.05)
    width = s.param("ring_width", 3, 20, "width", 0.05)
    t = s.param("thickness", 0.8, 5, "thickness", 0.05)
    ro = ri + width
    if s.chance(0.5):
        section = part.sketch_rectangle(plane="XZ", width=width, height=t, center=(ri + width / 2, t / 2),
                                        label="rectangular_profile").named("section")
        body = part.revolve(sketch=section, angle=360, axis="Z", label=s.choice(["turned_profile", "revolved_body"])).named("washer")
    else:
        body = part.tube(outer_radius=ro, inner_radius=ri, height=t, label="spacer_body").named("washer")
    if s.chance(0.6):
        body = part.chamfer(target=body, edges=body.edges(s.choice([">Z", "%CIRCLE"])),
                            distance=s.param("edge_chamfer", 0.1, 0.38, "offset", 0.01), label="edge_chamfer").named("chamfered")
    style = s.choice(["external_teeth", "external_teeth", "internal_teeth", "split", "split", "plain"])
    if style in ("external_teeth", "internal_teeth"):
        depth = s.param("tooth_depth", 0.5, 1.8, "depth", 0.05)
        count = s.integer(8, 14)
        if style == "external_teeth":
            notch_w = ro * s.param("notch_ratio", 0.08, 0.14, "ratio", 0.002)
            centre = ro
        else:
            notch_w = ri * s.param("notch_ratio", 0.12, 0.2, "ratio", 0.002)
            centre = ri
        notch = part.box(length=depth * 2, width=notch_w, height=t * 3, origin=(centre, 0, -t),
                         label="stock_block").named("notch")
        part.circular_pattern(target=body, tool=notch, count=count, mode="cut",
                              label="circular_feature_pattern").named("teeth")
    elif style == "split":
        slit_w = s.param("slit_width", 0.4, 1.5, "width", 0.05)
        slit = part.box(length=width * 2 + ri, width=slit_w, height=t * 3, origin=(ro, 0, -t),
                        label="stock_block").named("slit_tool")
        part.cut_solid(target=body, tool=slit, label="clearance_cut").named("split_ring")


@template("dowel_pin", level=2, category="pin")
def dowel_pin(s: Sampler, part) -> None:
    """A dowel or clevis pin: chamfered or rounded ends, optional head, flutes, ring grooves and tapped end."""
    r = s.param("radius", 1.5, 8, "radius", 0.05)
    length = s.param("length", 16, 90, "length", 0.1)
    ratio = s.param("edge_ratio", 0.08, 0.25, "ratio", 0.005)
    pin = part.cylinder(radius=r, height=length, label="shaft_body").named("pin")
    headed = s.chance(0.3)
    edges = pin.edges(">Z") if headed else pin.edges("%CIRCLE")
    if s.chance(0.6):
        body = part.chamfer(target=pin, edges=edges, distance=r * ratio, label="lead_in_chamfer").named("ends")
    else:
        body = part.fillet(target=pin, edges=edges, radius=r * ratio, label="edge_fillet").named("ends")
    ends = body
    if headed:
        head_h = s.param("head_height", 1.2, 5, "height", 0.05)
        head = part.cylinder(radius=r + s.param("head_overhang", 0.8, 4, "offset", 0.05), height=head_h,
                             origin=(0, 0, -head_h), label="round_boss_body").named("head")
        head = part.chamfer(target=head, edges=head.edges("<Z"), distance=head_h * 0.2, label="edge_chamfer").named("head_chamfer")
        body = part.join(target=body, tool=head, label="merged_feature").named("headed_pin")
    elif s.chance(0.35):
        flute = part.box(length=r * s.param("flute_depth_ratio", 0.1, 0.25, "ratio", 0.005) * 2,
                         width=r * s.param("flute_width_ratio", 0.25, 0.45, "ratio", 0.005),
                         height=length * 2, origin=(r, 0, -length / 2), label="stock_block").named("flute")
        body = part.circular_pattern(target=body, tool=flute, count=3, mode="cut",
                                     label="circular_feature_pattern").named("grooved_pin")
    grooves = s.choice([0, 1, 1, 2])
    if grooves:
        g_depth = s.param("groove_depth", 0.15, 0.5, "depth", 0.01)
        g_width = s.param("groove_width", 0.5, 1.5, "width", 0.05)
        offset = s.param("groove_offset", 3, 6, "offset", 0.05)
        for i, z in enumerate([length - offset, offset][:grooves]):
            sk = groove_rect(part, r, g_depth, z, g_width, f"groove_profile_{i + 1}")
            body = part.groove(target=body, sketch=sk, axis="Z", label="turned_groove").named(f"ring_groove_{i + 1}")
    if s.chance(0.4):
        part.threaded_hole(target=body, face=ends.top_face(), diameter=r * 0.9, pitch=r * 0.15,
                           depth=s.param("tap_depth", 3, 10, "depth", 0.05)).named("extraction_thread")


@template("round_standoff", level=2, category="standoff")
def round_standoff(s: Sampler, part) -> None:
    """A hex, octagonal or round standoff with tapped ends (or a male stud) and chamfered ends."""
    d = s.param("thread_diameter", 2.5, 6, "diameter", 0.05)
    wall = s.param("wall", 1.5, 4, "wall", 0.05)
    length = s.param("length", 18, 50, "length", 0.1)
    shape = s.choice(["hex", "hex", "polygon", "round"])
    across_flats = d + wall * 2
    if shape == "hex":
        body = part.prism(sides=6, diameter=across_flats * HEX_CORNER, height=length,
                          label=s.choice(["hex_body", "polygonal_prism"])).named("standoff")
    elif shape == "polygon":
        sides = s.choice([6, 8])
        profile = part.sketch_polygon(plane="XY", sides=sides, diameter=across_flats * (HEX_CORNER if sides == 6 else OCT_CORNER),
                                      angle=s.choice([0, 30 if sides == 6 else 22.5]), label="polygon_profile").named("section")
        body = part.extrude(sketch=profile, distance=length, label="extruded_profile_body").named("standoff")
    else:
        body = part.cylinder(radius=across_flats / 2, height=length, label="round_boss_body").named("standoff")
    if s.chance(0.75):
        chamfer = s.param("end_chamfer", 0.3, 0.8, "offset", 0.05)
        body = part.chamfer(target=body, edges=body.edges(">Z"), distance=chamfer, label="edge_chamfer").named("top_chamfer")
        body = part.chamfer(target=body, edges=body.edges("<Z"), distance=chamfer, label="edge_chamfer").named("bottom_chamfer")
    ends = body
    ending = s.choice(["female", "female", "male", "through"])
    if ending == "through":
        part.threaded_hole(target=body, face=ends.top_face(), diameter=d, pitch=d * 0.15).named("through_thread")
        return
    depth = s.param("thread_depth", 3, 8, "depth", 0.05)
    body = part.threaded_hole(target=body, face=ends.top_face(), diameter=d, pitch=d * 0.15, depth=depth).named("top_thread")
    if ending == "female":
        part.threaded_hole(target=body, face=ends.bottom_face(), diameter=d, pitch=d * 0.15, depth=depth).named("bottom_thread")
    else:
        stud_len = s.param("stud_length", 4, 12, "length", 0.05)
        stud = part.cylinder(radius=d / 2, height=stud_len, origin=(0, 0, -stud_len), label="shaft_body").named("stud")
        stud = part.chamfer(target=stud, edges=stud.edges("<Z"), distance=d * 0.1, label="lead_in_chamfer").named("stud_chamfer")
        part.join(target=body, tool=stud, label="merged_feature").named("male_female")


# L3 -------------------------------------------------------------------------------------------
@template("revolved_hub", level=3, category="hub")
def revolved_hub(s: Sampler, part) -> None:
    """A flanged hub turned from a stepped profile, with a bore, a keyway and flange bolt holes."""
    rb = s.param("bore_radius", 5, 14, "radius")
    hub_r = rb + s.param("hub_wall", 6, 14, "wall")
    overhang = s.param("flange_overhang", 14, 26, "offset")
    flange_r = hub_r + overhang
    tf = s.param("flange_thickness", 5, 12, "thickness")
    top = tf + s.param("hub_length", 8, 30, "length")
    bored = s.chance(0.5)
    x0: Coord = rb if bored else 0
    pilot = s.chance(0.4)
    chamfered = s.chance(0.6)
    c = s.param("edge_chamfer", 0.5, 1.2, "offset", 0.05) if chamfered else None
    bc = s.param("bore_chamfer", 0.4, 1.0, "offset", 0.05) if bored and s.chance(0.6) else None
    bottom: Coord
    pts: list[Point2]
    if pilot:
        ph = s.param("pilot_height", 2, 5, "height")
        pilot_r = hub_r + s.param("pilot_step", 2, 6, "offset")
        bottom = -ph
        pts = [(x0, -ph), (pilot_r, -ph), (pilot_r, 0)]
    else:
        bottom = 0
        pts = [(x0, 0)]
    if bc is not None:
        pts = [(rb, bottom + bc), (rb + bc, bottom)] + pts[1:]
    pts.append((flange_r, 0))
    pts += [(flange_r, tf - c), (flange_r - c, tf)] if c is not None else [(flange_r, tf)]
    pts.append((hub_r, tf))
    pts += [(hub_r, top - c), (hub_r - c, top)] if c is not None else [(hub_r, top)]
    pts += [(rb + bc, top), (rb, top - bc)] if bc is not None else [(x0, top)]
    profile = part.sketch_polyline(plane="XZ", points=pts, label=s.choice(["polyline_profile", "irregular_profile"])).named("profile")
    rev = part.revolve(sketch=profile, angle=360, axis="Z", label=s.choice(["turned_profile", "revolved_body"])).named("hub_body")
    body = rev
    if not bored:
        body = part.hole(target=body, face=rev.bottom_face(), diameter=rb * 2, label="bore").named("bore")
    if s.chance(0.85):
        flange_face = rev.faces("+Z")  # the flange's annular top face (the largest upward face)
        bc_r = hub_r + overhang / 2
        hd = s.param("bolt_diameter", 3, 6, "diameter", 0.05)
        style = s.choice(["plain", "counterbore", "countersink"])
        start = s.choice([0, 15, 30, 45])
        if style == "plain":
            body = part.bolt_circle(target=body, face=flange_face, diameter=hd, count=s.integer(3, 8), radius=bc_r,
                                    start_angle=start, label=s.choice(["bolt_circle", "flange_bolt_holes"])).named("bolt_holes")
        else:
            count = s.integer(4, 6)
            extra = s.param("head_extra", 1.5, 3, "diameter", 0.05)
            cb_depth = s.param("cbore_depth", 1.5, 3.5, "depth", 0.05) if style == "counterbore" else None
            for i in range(count):
                pos = polar(bc_r, start + 360 * i / count)
                if style == "counterbore":
                    body = part.counterbore(target=body, face=flange_face, diameter=hd, cbore_diameter=hd + extra,
                                            cbore_depth=cb_depth, position=pos).named(f"bolt_hole_{i + 1}")
                else:
                    body = part.countersink(target=body, face=flange_face, diameter=hd, csk_diameter=hd + extra,
                                            csk_angle=90, position=pos).named(f"bolt_hole_{i + 1}")
    if s.chance(0.6):
        fd = s.param("flat_depth", 0.8, 2, "depth", 0.05)
        flat = cut_flat(part, body, hub_r, fd, top - (top - tf) * 0.8, top, "+X", "screw_flat")
        ss = s.param("set_screw_diameter", 3, 5, "diameter", 0.05)
        body = part.threaded_hole(target=flat, face=flat.faces("+X"), diameter=ss, pitch=ss * 0.15,
                                  depth=hub_r - fd - rb * 0.5).named("set_screw")
    if s.chance(0.8):
        kw = s.param("key_width", 3, 6, "width", 0.05)
        kd = s.param("key_depth", 1.5, 3.5, "depth", 0.05)
        if s.chance(0.5):
            keyway_box(part, body, kw, rb + kd, -top, top * 3)
        else:
            part.slot_cut(target=body, face=rev.top_face(), length=kd, width=kw, position=(0, rb), angle=90,
                          label="slot_cutout").named("keyway")


@template("v_pulley", level=3, category="pulley")
def v_pulley(s: Sampler, part) -> None:
    """A V-belt pulley turned from a web or disc profile, with 1-3 belt grooves, bore, keyway and set screw."""
    rb = s.param("bore_radius", 4, 10, "radius")
    hub_r = rb + s.param("hub_wall", 5, 10, "wall")
    n = s.choice([1, 1, 2, 3])
    gw = s.param("groove_top_width", 8, 13, "width", 0.05)
    gd = s.param("groove_depth", 6, 10, "depth", 0.05)
    land = s.param("rim_land", 2.5, 5, "width", 0.05)
    pitch: Coord = gw
    rim_w = gw + land * 2
    if n > 1:
        pitch = gw + s.param("groove_land", 2, 5, "width", 0.05)
        rim_w = pitch * (n - 1) + gw + land * 2
    span = s.param("web_span", 4, 20, "length")
    rim_t = s.param("rim_thickness", 3, 6, "thickness")
    inner_r = hub_r + span
    outer_r = inner_r + rim_t + gd
    webbed = s.chance(0.65)
    one_sided = s.chance(0.5)
    z0: Coord
    if one_sided:
        hub_ext = s.param("hub_extension", 10, 24, "length")
        z0, z1 = 0, rim_w + hub_ext
    else:
        hub_ext = s.param("hub_extension", 2, 16, "length")
        z0, z1 = -hub_ext / 2, rim_w + hub_ext / 2
    bored = s.chance(0.5)
    x0 = rb if bored else 0
    if s.chance(0.6):
        c = s.param("rim_chamfer", 0.4, 1.0, "offset", 0.05)
        rim = [(outer_r - c, 0), (outer_r, c), (outer_r, rim_w - c), (outer_r - c, rim_w)]
    else:
        rim = [(outer_r, 0), (outer_r, rim_w)]
    if webbed:
        wt = s.param("web_thickness", 4, 8, "thickness")
        zw0, zw1 = rim_w / 2 - wt / 2, rim_w / 2 + wt / 2
        pts = [(x0, z0), (hub_r, z0), (hub_r, zw0), (inner_r, zw0), (inner_r, 0)] + rim + [
               (inner_r, rim_w), (inner_r, zw1), (hub_r, zw1), (hub_r, z1), (x0, z1)]
    elif one_sided:
        pts = [(x0, 0)] + rim + [(hub_r, rim_w), (hub_r, z1), (x0, z1)]
    else:
        pts = [(x0, z0), (hub_r, z0), (hub_r, 0)] + rim + [(hub_r, rim_w), (hub_r, z1), (x0, z1)]
    profile = part.sketch_polyline(plane="XZ", points=pts, label="polyline_profile").named("profile")
    rev = part.revolve(sketch=profile, angle=360, axis="Z", label=s.choice(["turned_profile", "revolved_body"])).named("pulley_body")
    body = rev
    for i in range(n):
        body = v_groove(part, body, outer_r, gd, gw, land + gw / 2 + pitch * i, f"belt_groove_{i + 1}")
    if not bored:
        body = part.hole(target=body, face=rev.bottom_face(), diameter=rb * 2, label="bore").named("bore")
    if webbed and s.chance(0.65):
        length = (rim_w + hub_ext) * 3
        window = part.cylinder(radius=span * 0.3, height=length, origin=(hub_r + span / 2, 0, -(rim_w + hub_ext)),
                               label="cylindrical_stock").named("web_window")
        body = part.circular_pattern(target=body, tool=window, count=s.integer(3, 6), mode="cut",
                                     label="circular_feature_pattern").named("web_windows")
    if one_sided:
        fd = s.param("flat_depth", 0.8, 2, "depth", 0.05)
        flat = cut_flat(part, body, hub_r, fd, rim_w + hub_ext * 0.15, hub_ext * 2, "+X", "screw_flat")
        ss = s.param("set_screw_diameter", 3, 5, "diameter", 0.05)
        body = part.threaded_hole(target=flat, face=flat.faces("+X"), diameter=ss, pitch=ss * 0.15,
                                  depth=hub_r - fd - rb * 0.5).named("set_screw")
    if s.chance(0.8):
        kd = s.param("key_depth", 1.2, 2.5, "depth", 0.05)
        keyway_box(part, body, s.param("key_width", 2.5, 5, "width", 0.05), rb + kd, z0 - rim_w, (z1 - z0) + rim_w * 2)


@template("shaft_coupling", level=3, category="coupling")
def shaft_coupling(s: Sampler, part) -> None:
    """A rigid sleeve coupling: tube with chamfers, optional stepped bore, set screws on flats, keyway, clamp slit."""
    rb = s.param("bore_radius", 4, 10, "radius")
    outer = rb + s.param("wall", 6, 12, "wall")
    length = s.param("length", 20, 60, "length")
    tube = part.tube(outer_radius=outer, inner_radius=rb, height=length,
                     label=s.choice(["sleeve_body", "tube_body"])).named("sleeve")
    body = tube
    if s.chance(0.8):
        body = part.chamfer(target=body, edges=tube.edges("%CIRCLE"), distance=s.param("edge_chamfer", 0.3, 1.0, "offset", 0.05),
                            label="edge_chamfer").named("chamfered")
    step = None
    if s.chance(0.4):
        step = s.param("bore_step", 1.6, 3, "offset", 0.05)
        body = part.hole(target=body, face=tube.top_face(), diameter=(rb + step) * 2, depth=length / 2,
                         label="bore").named("stepped_bore")
    if s.chance(0.5):
        sk = groove_rect(part, rb, s.param("relief_depth", 0.5, 1.2, "depth", 0.05), length / 2,
                          s.param("relief_width", 2, 5, "width", 0.05), "relief_profile")
        body = part.groove(target=body, sketch=sk, axis="Z", label=s.choice(["turned_groove", "seal_groove"])).named("bore_relief")
    ss = s.param("set_screw_diameter", 2.5, 5, "diameter", 0.05)
    fd = s.param("flat_depth", 0.8, 2, "depth", 0.05)
    depth = outer - fd - rb * 0.5
    flat = cut_flat(part, body, outer, fd, length * 0.1, length * 0.8, "+X", "screw_flat")
    body = flat
    for i, y in enumerate([length / 4, -length / 4]):
        body = part.threaded_hole(target=body, face=flat.faces("+X"), diameter=ss, pitch=ss * 0.15, depth=depth,
                                  position=(0, y)).named(f"set_screw_{i + 1}")
    if s.chance(0.5):
        flat2 = cut_flat(part, body, outer, fd, length * 0.1, length * 0.8, "+Y", "screw_flat_2")
        body = flat2
        for i, y in enumerate([length / 4, -length / 4]):
            body = part.threaded_hole(target=body, face=flat2.faces("+Y"), diameter=ss, pitch=ss * 0.15, depth=depth,
                                      position=(0, y)).named(f"set_screw_{i + 3}")
    if s.chance(0.6):
        kd = s.param("key_depth", 1.2, 2.5, "depth", 0.05)
        reach = rb + kd if step is None else rb + step + kd
        body = keyway_box(part, body, s.param("key_width", 2, 4, "width", 0.05), reach, -length / 2, length * 2,
                           side="-Y")
    if s.chance(0.3):
        slit = part.box(length=outer, width=s.param("slit_width", 0.8, 2, "width", 0.05), height=length * 2,
                        origin=(-(outer + rb) / 2, 0, -length / 2), label="stock_block").named("slit_tool")
        part.cut_solid(target=body, tool=slit, label="clearance_cut").named("clamp_slit")


@template("gear_blank", level=3, category="gear")
def gear_blank(s: Sampler, part) -> None:
    """A gear or sprocket blank: disc with tooth-like gaps (or added teeth), hub bosses, bore, keyway, windows."""
    outer = s.param("outside_radius", 30, 70, "radius")
    t = s.param("face_width", 6, 18, "thickness")
    td = s.param("tooth_depth", 2, 5, "depth", 0.05)
    gw = s.param("tooth_width", 2, 5, "width", 0.05)
    rb = s.param("bore_radius", 4, 10, "radius")
    count = s.choice([6, 8, 10, 12])
    if s.chance(0.7):
        disc = part.cylinder(radius=outer, height=t, label="round_boss_body").named("disc")
        body = disc
        if s.chance(0.6):
            body = part.chamfer(target=disc, edges=disc.edges("%CIRCLE"), distance=s.param("edge_chamfer", 0.4, 1.2, "offset", 0.05),
                                label="edge_chamfer").named("chamfered_disc")
        gap = part.box(length=td * 2, width=gw, height=t * 3, origin=(outer, 0, -t), label="stock_block").named("tooth_gap")
        body = part.circular_pattern(target=body, tool=gap, count=count, mode="cut", label="circular_feature_pattern").named("teeth")
    else:
        disc = part.cylinder(radius=outer - td, height=t, label="round_boss_body").named("disc")
        tooth = part.box(length=td * 1.5, width=gw, height=t, origin=(outer - td * 0.75, 0, 0), label="stock_block").named("tooth")
        body = part.circular_pattern(target=disc, tool=tooth, count=count, mode="add", label="circular_feature_pattern").named("teeth")
    inner = rb * 1.8
    hub_h = None
    if s.chance(0.7):
        inner = rb + s.param("hub_wall", 5, 10, "wall")
        hub_h = s.param("hub_height", 4, 14, "height")
        body = part.boss(target=body, face=disc.top_face(), diameter=inner * 2, height=hub_h, label="standoff_boss").named("hub")
        if s.chance(0.3):
            body = part.boss(target=body, face=disc.bottom_face(), diameter=inner * 2, height=hub_h,
                             label="standoff_boss").named("rear_hub")
    bored = part.hole(target=body, face=body.bottom_face(), diameter=rb * 2, label="bore").named("bore")
    body = bored
    if s.chance(0.5):
        root = outer - td
        body = part.bolt_circle(target=body, face=disc.bottom_face(), diameter=(root - inner) * 0.45, count=s.integer(4, 6),
                                radius=(root + inner) / 2, start_angle=s.choice([0, 30]), label="bolt_circle").named("windows")
    if s.chance(0.8):
        kd = s.param("key_depth", 1.2, 2.5, "depth", 0.05)
        span = t + hub_h * 2 if hub_h is not None else t
        keyway_box(part, body, s.param("key_width", 2.5, 5, "width", 0.05), rb + kd, -span, span * 3)


@template("knob", level=3, category="knob")
def knob(s: Sampler, part) -> None:
    """A control knob: fluted cylinder (optional skirt and finger dimple) or fluted ball on a neck, with a bore."""
    if s.chance(0.7):
        r = s.param("radius", 10, 30, "radius")
        h = s.param("height", 10, 30, "height")
        body = part.cylinder(radius=r, height=h, label="round_boss_body").named("grip")
        edge = s.param("top_edge", 0.8, 2.5, "radius", 0.05)
        if s.chance(0.6):
            top = part.fillet(target=body, edges=body.edges(">Z"), radius=edge, label="edge_fillet").named("crown")
        else:
            top = part.chamfer(target=body, edges=body.edges(">Z"), distance=edge, label="edge_chamfer").named("crown")
        if s.chance(0.5):
            fr = r * s.param("flute_ratio", 0.06, 0.12, "ratio", 0.002)
            flute = part.cylinder(radius=fr, height=(h - edge) * 2, origin=(r + fr * 0.3, 0, -h),
                                  label="cylindrical_stock").named("flute")
        else:
            flute = part.box(length=r * s.param("flute_depth_ratio", 0.04, 0.08, "ratio", 0.002) * 2,
                             width=r * s.param("flute_width_ratio", 0.08, 0.16, "ratio", 0.002), height=(h - edge) * 2,
                             origin=(r, 0, -h), label="stock_block").named("flute")
        grip = part.circular_pattern(target=top, tool=flute, count=s.integer(6, 14), mode="cut",
                                     label="circular_feature_pattern").named("fluted")
        if s.chance(0.4):
            sh = s.param("skirt_height", 2, 5, "height", 0.05)
            skirt = part.cylinder(radius=r + s.param("skirt_overhang", 2, 6, "offset", 0.05), height=sh,
                                  label="round_boss_body").named("skirt")
            grip = part.join(target=grip, tool=skirt, label="merged_feature").named("skirted")
        if s.chance(0.45):
            dd = s.param("dimple_depth", 0.5, 2, "depth", 0.05)
            ball = part.sphere(radius=r, origin=(0, 0, h + r - dd), label="spherical_body").named("dimple_tool")
            grip = part.cut_solid(target=grip, tool=ball, label="cut_body").named("finger_dimple")
        bd = s.param("bore_diameter", 4, 8, "diameter", 0.05)
        if s.chance(0.5):
            part.hole(target=grip, face=body.bottom_face(), diameter=bd, depth=h * 0.6, label="blind_hole").named("shaft_bore")
        else:
            part.threaded_hole(target=grip, face=body.bottom_face(), diameter=bd, pitch=bd * 0.15, depth=h * 0.6).named("insert_thread")
    else:
        rb = s.param("ball_radius", 8, 20, "radius")
        rn = rb * s.param("neck_ratio", 0.35, 0.55, "ratio", 0.005)
        nh = s.param("neck_height", 5, 20, "height")
        neck = part.cylinder(radius=rn, height=nh + rb * 0.5, label="shaft_body").named("neck")
        base = neck
        if s.chance(0.5):
            base = part.chamfer(target=neck, edges=neck.edges("<Z"), distance=rn * 0.1, label="edge_chamfer").named("neck_chamfer")
        ball = part.sphere(radius=rb, origin=(0, 0, nh + rb * 0.8), label="ball_knob").named("ball")
        body = part.join(target=base, tool=ball, label="merged_feature").named("ball_knob")
        if s.chance(0.5):
            body = part.split(target=body, plane="XY", offset=nh + rb * 1.8 - s.param("top_flat", 0.5, 3, "depth", 0.05),
                              keep="negative", label="trimmed_body").named("flat_top")
        if s.chance(0.6):
            fr = rb * s.param("flute_ratio", 0.08, 0.14, "ratio", 0.002)
            flute = part.cylinder(radius=fr, height=(nh + rb * 2) * 2, origin=(rb + fr * 0.3, 0, 0),
                                  label="cylindrical_stock").named("flute")
            body = part.circular_pattern(target=body, tool=flute, count=s.integer(5, 10), mode="cut",
                                         label="circular_feature_pattern").named("fluted")
        part.threaded_hole(target=body, face=neck.bottom_face(), diameter=rn, pitch=rn * 0.15, depth=nh * 0.8).named("stem_thread")
