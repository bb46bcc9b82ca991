"""Turned housings of level 4 in the FllumaOne dialect: round bearing housings, manifold caps and flanged
spools (the keyed shafts, flanged bushings, cable glands and spoked pulleys are in
:mod:`cadforge.templates.families_turned_fittings`).

Every dependent dimension is a declared derived parameter with a readable name (no arithmetic in
a call), and parameter ranges are chosen so that any combination inside them keeps walls, webs
and margins positive. Stepped bodies stack ``boss`` features on the previous step's end face
(no placement literals); turned profiles are ``sketch_polygon`` points (x = radius, y = height)
revolved about Z; tools are primitives cut with ``boolean_cut``; patterns pattern the tool.
The module sorts after ``families_turned_fittings``, so the registry's order is the one the
families had in a single module.
"""

from __future__ import annotations

from typing import Any

from cadforge.templates import Sampler, template
from cadforge.templates.turned_features import (
    Coord,
    Dims,
    counterbored_holes,
    cut_flat,
    first_clear_start,
    ring_groove,
    ring_positions,
    side_position,
)


def _housing_profile(s: Sampler, d: Dims, bore_r: Any, body_r: Any, flange_r: Any, tf: Any, top: Any, wall: Any) -> list[list[Coord]]:
    """Half-section of a round bearing housing with its through bore (x = radius, y = height)."""
    if s.chance(0.5):
        sp_h = s.param("spigot_height", 2, 5, "spigot_height", 0.05)
        sp_r = d("spigot_radius", body_r - wall * 0.5, "spigot_radius")
        pts: list[list[Coord]] = [[bore_r, -sp_h], [sp_r, -sp_h], [sp_r, 0], [flange_r, 0]]
    else:
        pts = [[bore_r, 0], [flange_r, 0]]
    if s.chance(0.5):
        c = s.param("flange_chamfer", 0.6, 1.5, "chamfer_distance", 0.05)
        pts += [[flange_r, d("flange_chamfer_height", tf - c, "chamfer_height")],
                [d("flange_chamfer_radius", flange_r - c, "chamfer_radius"), tf]]
    else:
        pts.append([flange_r, tf])
    return pts + [[body_r, tf], [body_r, top], [bore_r, top]]


def _gussets(s: Sampler, d: Dims, part: Any, body: Any, body_r: Any, wall: Any, overhang: Any, tf: Any, body_h: Any, count: int) -> Any:
    """Triangular gussets between flange and body: one extruded both ways from 'XZ', patterned about Z."""
    x_in = d("gusset_root", body_r - wall * 0.3, "gusset_root_radius")
    x_out = d("gusset_tip", body_r + overhang * 0.8, "gusset_tip_radius")
    z_low = d("gusset_base", tf * 0.5, "gusset_base_height")
    pts = [[x_in, z_low], [x_out, z_low], [x_out, tf], [x_in, d("gusset_top", tf + body_h * 0.35, "gusset_top_height")]]
    sk = part.sketch_polygon(name="gusset_profile", plane="XZ", points=pts, closed=True, semantic_type="gusset_profile")
    rib = part.extrude(name="gusset", profile=sk, height=s.param("gusset_thickness", 3, 6, "rib_thickness", 0.05), direction="both",
                       semantic_type="gusset_web")
    ribs = part.circular_pattern(name="gusset_ring", target=rib, count=count, semantic_type="gusset_array")
    return part.boolean_join(name="gussets", target=body, tool=ribs, semantic_type="gusseted_housing")


def _housing_ports(s: Sampler, d: Dims, part: Any, body: Any, body_r: Any, tf: Any, body_h: Any, fr: Any, wall: Any) -> Any:
    """A grease port (and maybe a drain port) tapped into milled flats on the body's side.

    Cut before the gussets, so that the flat is the part's only planar face looking along +-X.
    """
    fd = s.param("flat_depth", 1, 2.5, "flat_depth", 0.05)
    z0 = d("flat_start", tf + body_h * 0.45, "flat_start_height")
    band = d("flat_length", body_h * 0.45 - fr, "flat_length")  # from z0 up to 10% of the body below the fillet
    port_z = d("port_height", z0 + band * 0.5, "port_height")
    port = side_position(d, "port", port_z)
    gd = s.param("grease_port_diameter", 3, 4.5, "thread_major_diameter", 0.05)
    pitch = d("port_pitch", gd * 0.15, "thread_pitch")
    flat = cut_flat(d, part, body, body_r, fd, port_z, band, "+X", "port_flat")
    body = part.threaded_hole_on_face(name="grease_port", target=flat.faces("+X"), major_diameter=gd, pitch=pitch, depth=wall,
                                      offset=port, semantic_type="grease_port")
    if s.chance(0.4):
        flat2 = cut_flat(d, part, body, body_r, fd, port_z, band, "-X", "drain_flat")
        body = part.threaded_hole_on_face(name="drain_port", target=flat2.faces("-X"), major_diameter=gd, pitch=pitch, depth=wall,
                                          offset=port, semantic_type="drain_port")
    return body


def _housing_holes(s: Sampler, d: Dims, part: Any, body: Any, seat_r: Any, wall: Any, bw: Any, body_r: Any, overhang: Any,
                   count: int) -> Any:
    """Cover screw holes around the bearing seat and the flange's through bolt holes."""
    if s.chance(0.6):
        k = s.choice([4, 6])
        body = part.hole_pattern(name="cover_holes", target=body.top_face(), radius=d("cover_hole_radius", wall * 0.1, "hole_radius"),
                                 depth=d("cover_hole_depth", bw * s.param("cover_hole_depth_ratio", 0.3, 0.6, "depth_ratio", 0.005),
                                         "hole_depth"),
                                 positions=ring_positions(d, "cover_offset",
                                                          d("cover_circle_radius", seat_r + wall * 0.5, "bolt_circle_radius"),
                                                          k, first_clear_start(k, (180 / k, 15))), semantic_type="cover_screw_holes")
    bc_r = d("bolt_circle_radius", body_r + overhang * 0.5, "bolt_circle_radius")
    return part.hole_pattern(name="bolt_holes", target=body.bottom_face(), radius=s.param("bolt_radius", 2, 4, "hole_radius", 0.05),
                             depth="through", positions=ring_positions(d, "bolt_offset", bc_r, count,
                                                                       first_clear_start(count, (180 / count, 15))),
                             semantic_type=s.choice(["flange_bolt_holes", "bolt_hole_pattern"]))


@template("bearing_housing_round", level=4, category="housing")
def bearing_housing_round(s: Sampler, part: Any) -> None:
    """A round flanged bearing housing: revolved bored body, bearing seat, circlip groove, bolt holes,
    gussets, seal recess and a grease port on a milled flat."""
    d = Dims(s)
    seat_r = s.param("bearing_radius", 10, 30, "bearing_radius")
    wall = s.param("wall", 5, 10, "wall_thickness")
    body_r = d("body_radius", seat_r + wall, "body_radius")
    overhang = s.param("flange_overhang", 10, 22, "flange_overhang")
    flange_r = d("flange_radius", body_r + overhang, "flange_radius")
    tf = s.param("flange_thickness", 6, 14, "thickness")
    body_h = s.param("body_height", 20, 40, "body_height")
    top = d("overall_height", tf + body_h, "overall_height")
    shoulder = s.param("seat_shoulder", 2, 6, "seat_shoulder", 0.05)
    bore_r = d("shaft_bore_radius", seat_r - shoulder, "bore_radius")
    profile = part.sketch_polygon(name="profile", points=_housing_profile(s, d, bore_r, body_r, flange_r, tf, top, wall),
                                  closed=True, semantic_type="housing_section")
    body = part.revolve(name="housing", profile=profile, semantic_type=s.choice(["revolved_solid", "turned_profile"]))
    fr = d("top_fillet", wall * s.param("top_fillet_ratio", 0.12, 0.25, "fillet_ratio", 0.005), "fillet_radius")
    body = part.fillet(name="rounded", target=body.edges(">Z"), radius=fr, semantic_type=s.choice(["edge_fillet", "blend_fillet"]))
    if s.chance(0.6):
        body = part.chamfer(name="base_chamfered", target=body.edges("<Z"),
                            distance=s.param("base_chamfer", 0.5, 1.5, "chamfer_distance", 0.05),
                            semantic_type="edge_chamfer")
    body = _housing_ports(s, d, part, body, body_r, tf, body_h, fr, wall)
    count = s.choice([3, 4, 6, 8])
    if s.chance(0.65):
        body = _gussets(s, d, part, body, body_r, wall, overhang, tf, body_h, count)
    bw = s.param("bearing_width", 5, 12, "bearing_width", 0.05)
    body = part.hole(name="bearing_seat", target=body.top_face(), diameter=d("seat_diameter", seat_r * 2, "seat_diameter"), depth=bw,
                     semantic_type="bearing_seat")
    if s.chance(0.6):
        body = ring_groove(d, part, body, seat_r, s.param("circlip_depth", 0.5, 1.2, "groove_depth", 0.05),
                           top - s.param("circlip_offset", 1.5, 3, "groove_offset", 0.05), s.param("circlip_width", 0.8, 1.6,
                                                                                                   "groove_width", 0.05),
                           "circlip_groove", "circlip_groove")
    if s.chance(0.5):
        body = part.hole(name="seal_recess", target=body.bottom_face(),
                         diameter=d("seal_recess_diameter", (bore_r + s.param("seal_step", 1.5, 4, "seal_step", 0.05)) * 2,
                                    "recess_diameter"),
                         depth=s.param("seal_depth", 1.5, 3.5, "recess_depth", 0.05), semantic_type="seal_recess")
    _housing_holes(s, d, part, body, seat_r, wall, bw, body_r, overhang, count)


def _cap_blank(s: Sampler, d: Dims, part: Any, body_r: Any, flange_r: Any, tf: Any, bh: Any) -> Any:
    """Flange, body and top boss stacked with ``boss`` features, the body's top edge chamfered."""
    body = part.cylinder(name="flange", radius=flange_r, height=tf, semantic_type="cap_flange")
    body = part.boss(name="cap_body", target=body.top_face(), diameter=d("body_diameter", body_r * 2, "body_diameter"), height=bh,
                     semantic_type="cap_body")
    body = part.chamfer(name="body_chamfer", target=body.edges(">Z"), distance=s.param("body_chamfer", 0.5, 1.5, "chamfer_distance", 0.05),
                        semantic_type="edge_chamfer")
    boss_r = d("boss_radius", body_r - s.param("boss_inset", 4, 10, "boss_inset"), "boss_radius")
    body = part.boss(name="top_boss", target=body.top_face(), diameter=d("boss_diameter", boss_r * 2, "boss_diameter"),
                     height=s.param("boss_height", 3, 8, "boss_height"), semantic_type="port_boss")
    if s.chance(0.5):
        body = part.chamfer(name="boss_chamfered", target=body.edges(">Z"),
                            distance=s.param("boss_chamfer", 0.5, 1.5, "chamfer_distance", 0.05),
                            semantic_type="edge_chamfer")
    return body


@template("turned_manifold_cap", level=4, category="cap")
def turned_manifold_cap(s: Sampler, part: Any) -> None:
    """A turned manifold cap: stacked flange/body/boss trimmed square (intersect) or D-flatted (split), with
    a cavity, corner bolt holes, a tapped top port and tapped side ports on milled flats."""
    d = Dims(s)
    body_r = s.param("body_radius", 18, 35, "body_radius")
    half_side = d("flange_half_side", body_r + s.param("flange_overhang", 11, 22, "flange_overhang"), "flange_half_width")
    flange_r = d("flange_radius", half_side + s.param("corner_overhang", 3, 8, "corner_overhang", 0.05), "flange_radius")
    tf = s.param("flange_thickness", 5, 12, "thickness")
    bh = s.param("body_height", 14, 30, "body_height")
    body = _cap_blank(s, d, part, body_r, flange_r, tf, bh)
    wall = s.param("wall", 4, 8, "wall_thickness", 0.05)
    fd = s.param("flat_depth", 1, 2.5, "flat_depth", 0.05)
    side_d = s.param("side_port_diameter", 4, 8, "thread_major_diameter", 0.05)
    port_z, band = d("side_port_height", tf + bh * 0.4, "port_height"), d("port_flat_length", bh * 0.6, "flat_length")
    ports = s.choice([["+X"], ["+X", "-X"], ["+X", "-X"], ["+X", "+Y"], ["+X", "-X", "+Y"]])
    for i, side in enumerate(ports):
        flat = cut_flat(d, part, body, body_r, fd, port_z, band, side, f"port_flat_{i + 1}")
        body = part.threaded_hole_on_face(name=f"side_port_{i + 1}", target=flat.faces(side), major_diameter=side_d,
                                          pitch=d("side_port_pitch", side_d * 0.12, "thread_pitch"), depth=wall,
                                          offset=side_position(d, "side_port", port_z),
                                          semantic_type="side_port")
    if s.chance(0.55):
        envelope = part.box(name="square_envelope", length=d("flange_width", half_side * 2, "flange_width"),
                            width=d("flange_width", half_side * 2, "flange_width"),
                            height=d("envelope_height", (tf + bh) * 4, "tool_height"),
                            semantic_type="square_envelope")
        body = part.boolean_intersect(name="square_flange", target=body, tool=envelope, semantic_type="square_flange")
    else:
        body = part.split(name="flange_flat", target=body, plane="YZ", offset=half_side, keep="negative", semantic_type="flange_flat")
        if s.chance(0.6):
            body = part.split(name="flange_flats", target=body, plane="YZ", offset=-half_side, keep="positive", semantic_type="flange_flat")
    if s.chance(0.6):
        body = part.chamfer(name="base_chamfered", target=body.edges("<Z"),
                            distance=s.param("base_chamfer", 0.5, 1.2, "chamfer_distance", 0.05),
                            semantic_type="edge_chamfer")
    _cap_holes(s, d, part, body, body_r, half_side, flange_r, tf, bh, wall)


def _cap_holes(s: Sampler, d: Dims, part: Any, body: Any, body_r: Any, half_side: Any, flange_r: Any, tf: Any, bh: Any, wall: Any) -> None:
    """The cap's cavity, corner bolt holes, face seal groove, dowel holes and tapped top port."""
    cavity_d = d("cavity_diameter", (body_r - wall) * 2, "cavity_diameter")
    cavity_h = d("cavity_depth", tf + bh * 0.75, "cavity_depth")
    if s.chance(0.5):
        body = part.hole(name="cavity", target=body.bottom_face(), diameter=cavity_d, depth=cavity_h, semantic_type="cavity")
    else:
        body = part.counterbore(name="cavity", target=body.bottom_face(), diameter=d("sump_diameter", cavity_d * 0.7, "sump_diameter"),
                                cbore_diameter=cavity_d, cbore_depth=cavity_h,
                                depth=d("sump_depth_total", cavity_h + s.param("sump_depth", 1, 4, "sump_depth", 0.05), "cavity_depth"),
                                semantic_type="stepped_cavity")
    bc_r = d("bolt_circle_radius", flange_r - s.param("bolt_inset", 4.5, 8, "bolt_inset", 0.05), "bolt_circle_radius")
    positions = ring_positions(d, "bolt_offset", bc_r, 4, 45)
    if s.chance(0.5):
        body = part.hole_pattern(name="bolt_holes", target=body.bottom_face(), radius=s.param("bolt_radius", 2, 3, "hole_radius", 0.05),
                                 depth="through", positions=positions, semantic_type="flange_bolt_holes")
    else:
        hd = s.param("bolt_diameter", 4, 6, "hole_diameter", 0.05)
        head_d = d("cbore_diameter", hd + s.param("cbore_extra", 1.5, 2.5, "head_clearance", 0.05), "counterbore_diameter")
        cb_depth = d("cbore_depth", tf * s.param("cbore_depth_ratio", 0.25, 0.5, "depth_ratio", 0.005), "counterbore_depth")
        body = counterbored_holes(d, part, body, positions, hd, head_d, cb_depth, "bolt_holes")
    if s.chance(0.5):
        sk = part.sketch_rectangle(name="seal_profile", plane="XZ", width=s.param("seal_groove_width", 1.5, 3, "groove_width", 0.05),
                                   height=d("seal_groove_span", s.param("seal_groove_depth", 1, 2, "groove_depth", 0.05) * 2,
                                            "groove_span"),
                                   center=[body_r, 0], semantic_type="seal_groove_section")
        body = part.groove(name="face_seal_groove", target=body, sketch=sk, semantic_type="face_seal_groove")
    if s.chance(0.5):
        fe = s.params["flange_overhang"]  # the flange's edge width: half_side - body_radius
        y = d("dowel_offset", body_r + fe * 0.5, "dowel_offset")
        body = part.hole_pattern(name="dowel_holes", target=body.bottom_face(), radius=d("dowel_radius", fe * 0.15, "hole_radius"),
                                 depth=d("dowel_depth", tf * s.param("dowel_depth_ratio", 0.4, 0.8, "depth_ratio", 0.005), "hole_depth"),
                                 positions=[[0, y], [0, -y]], semantic_type="dowel_holes")
    port_d = s.param("top_port_diameter", 6, 12, "thread_major_diameter", 0.05)
    top_depth = d("top_port_depth", bh * 0.5 + s.params["boss_height"], "thread_depth")
    part.threaded_hole_on_face(name="top_port", target=body.top_face(), major_diameter=port_d,
                               pitch=d("top_port_pitch", port_d * 0.12, "thread_pitch"), depth=top_depth,
                               semantic_type="top_port")


@template("flanged_spool", level=4, category="pipe_spool")
def flanged_spool(s: Sampler, part: Any) -> None:
    """A flanged pipe spool: half a pipe with a hubbed, drilled flange on its end, mirrored about XY,
    with an optional flanged branch nozzle and a through bore."""
    d = Dims(s)
    r_in = s.param("bore_radius", 8, 30, "bore_radius")
    pw = s.param("pipe_wall", 2.5, 6, "wall_thickness", 0.05)
    rp = d("pipe_radius", r_in + pw, "pipe_radius")
    overhang = s.param("flange_overhang", 16, 32, "flange_overhang")
    tf = s.param("flange_thickness", 6, 14, "thickness")
    half = d("half_length", s.param("pipe_length", 120, 220, "pipe_length") * 0.5, "half_length")
    body = part.cylinder(name="pipe", radius=rp, height=half, semantic_type="pipe_body")
    if s.chance(0.6):
        body = part.boss(name="flange_hub", target=body.top_face(), diameter=d("hub_diameter", (rp + overhang * 0.15) * 2, "hub_diameter"),
                         height=s.param("neck_height", 4, 12, "hub_height"), semantic_type="flange_hub")
    body = part.boss(name="flange", target=body.top_face(), diameter=d("flange_diameter", (rp + overhang) * 2, "flange_diameter"),
                     height=tf,
                     semantic_type="pipe_flange")
    body = part.chamfer(name="flange_chamfered", target=body.edges(">Z"),
                        distance=s.param("flange_chamfer", 0.5, 1.5, "chamfer_distance", 0.05), semantic_type="edge_chamfer")
    count = s.choice([6, 8, 8, 12])
    body = part.hole_pattern(name="drilled_flange", target=body.top_face(), radius=s.param("bolt_radius", 2, 4, "hole_radius", 0.05),
                             depth="through", positions=ring_positions(d, "bolt_offset",
                                                                       d("bolt_circle_radius", rp + overhang * 0.5, "bolt_circle_radius"),
                                                                       count, first_clear_start(count, (180 / count, 15))),
                             semantic_type="flange_bolt_holes")
    if s.chance(0.6):
        body = part.boss(name="raised_face", target=body.top_face(),
                         diameter=d("raised_face_diameter", (rp + overhang * 0.15) * 2, "hub_diameter"),
                         height=s.param("raised_face_height", 1, 3, "raised_face_height", 0.05), semantic_type="raised_face")
    body = part.mirror(name="spool", target=body, axis="Z", plane=None, semantic_type="mirrored_spool")
    branch = s.chance(0.5)
    if branch:
        body = _nozzle(s, d, part, body, rp, pw)
    body = part.hole(name="bore", target=body.bottom_face(), diameter=d("bore_diameter", r_in * 2, "bore_diameter"), semantic_type="bore")
    if branch:
        body = part.hole(name="nozzle_bore", target=body.faces(">X"),
                         diameter=d("nozzle_bore_diameter", r_in - pw, "bore_diameter"),  # (pipe_radius / 2 - wall) * 2
                         depth=d("nozzle_reach", rp + s.params["nozzle_length"], "bore_depth"), semantic_type="nozzle_bore")
    if s.chance(0.4):
        part.rotate(name="laid_along_x", target=body, angle=90, axis="Y", semantic_type="orientation")


def _nozzle(s: Sampler, d: Dims, part: Any, body: Any, rp: Any, pw: Any) -> Any:
    """A branch nozzle along +X from the spool's mid-plane: flanged and drilled, or chamfered."""
    nl = s.param("nozzle_length", 10, 40, "nozzle_length")
    nr = d("nozzle_radius", rp * 0.5, "nozzle_radius")
    nozzle = part.cylinder(name="nozzle", radius=nr, height=d("nozzle_reach", rp + nl, "bore_depth"), axis="X",
                           semantic_type="branch_nozzle")
    if s.chance(0.5):
        nft = s.param("nozzle_flange_thickness", 3, 8, "thickness", 0.05)
        nfo = s.param("nozzle_flange_overhang", 5, 12, "flange_overhang", 0.05)
        nozzle = part.boss(name="nozzle_flange", target=nozzle.faces(">X"),
                           diameter=d("nozzle_flange_diameter", (nr + nfo) * 2, "flange_diameter"),
                           height=nft, semantic_type="nozzle_flange")
        nozzle = part.hole_pattern(name="nozzle_flange_drilled", target=nozzle.faces(">X"),
                                   radius=d("nozzle_bolt_radius", nfo * 0.2, "hole_radius"),
                                   depth=d("nozzle_bolt_depth", nft * 2, "hole_depth"),
                                   positions=ring_positions(d, "nozzle_bolt_offset",
                                                            d("nozzle_bolt_circle", nr + nfo * 0.5, "bolt_circle_radius"), 4, 45),
                                   semantic_type="nozzle_bolt_holes")
    else:
        nozzle = part.chamfer(name="nozzle_chamfered", target=nozzle.edges(">X"),
                              distance=d("nozzle_chamfer", pw * 0.3, "chamfer_distance"),
                              semantic_type="edge_chamfer")
    return part.boolean_join(name="branched", target=body, tool=nozzle, semantic_type="branched_spool")
