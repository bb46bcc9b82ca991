"""Starter families of levels 3 and 4: flanges, angle brackets, enclosures and pipe brackets, in the dialect.

Calls follow the FllumaOne dialect (``name=`` first, ``semantic_type=`` last, no arithmetic inside
a call: derived dimensions are declared parameters with expressions). Geometry: Z up; plates and
boxes centred in X/Y on z = 0; face positions are global coordinates on the face's
projected-origin workplane (on a side face: local x along Z x normal, local y = global Z).
"""

from __future__ import annotations

import math
from typing import Any

from cadforge.templates import Sampler, template
from cadforge.templates.placement import CORNERS, Coord, corner_points, scaled, signed


@template("circular_flange", level=3, category="flange")
def circular_flange(s: Sampler, part: Any) -> None:
    """A round flange with a hub, a bore and a bolt circle."""
    # ranges keep the bolt holes clear of the hub and the rim for any values inside them
    radius = s.param("flange_radius", 38, 80, "flange_radius")
    thickness = s.param("flange_thickness", 5, 14, "flange_thickness")
    hub_d = s.param("hub_diameter", 22, 36, "hub_diameter")
    hub_h = s.param("hub_height", 6, 24, "hub_height")
    bore_d = s.param("bore_diameter", 8, 18, "bore_diameter")
    bolt_d = s.param("bolt_diameter", 4, 9, "bolt_hole_diameter")
    bolt_inset = s.param("bolt_inset", 8, 14, "bolt_inset")
    bolt_r = s.derived("bolt_circle_radius", radius - bolt_inset, "bolt_circle_radius")
    body = part.cylinder(name="disc", radius=radius, height=thickness, semantic_type=s.choice(["flange_disc", "cylindrical_body"]))
    hub_first = s.chance(0.5)
    if hub_first:  # the hub first, standing under the disc, so that the disc's top stays the top face
        body = part.boss(name="hub", target=body.bottom_face(), diameter=hub_d, height=hub_h, semantic_type="hub_boss")
    count = s.integer(3, 8)
    # a bolt_circle (the first hole on +X) or, for counts whose turned points share few coordinate magnitudes, the
    # same circle as explicit hole positions
    if count in (5, 7) or s.chance(0.2):
        body = part.bolt_circle(name="bolt_holes", target=body.top_face(), diameter=bolt_d, count=count, radius=bolt_r,
                                semantic_type="flange_bolt_holes")
    else:
        radius_b = s.derived("bolt_hole_radius", bolt_d * 0.5, "hole_radius")
        body = part.hole_pattern(name="bolt_holes", target=body.top_face(), radius=radius_b, depth="through",
                                 positions=_circle_points(s, "bolt_offset", bolt_r, count), semantic_type="bolt_hole_pattern")
    if not hub_first:
        body = part.boss(name="hub", target=body.top_face(), diameter=hub_d, height=hub_h, semantic_type="hub_boss")
    body = part.hole(name="bore", target=body.bottom_face(), diameter=bore_d, semantic_type="center_bore")
    if s.chance(0.6):
        part.chamfer(name="edge_break", target=body.circular_edges(),
                     distance=s.param("edge_chamfer", 0.4, 1.2, "chamfer_distance", 0.1), semantic_type="edge_chamfer")


def _circle_points(s: Sampler, prefix: str, radius: Any, count: int) -> list[list[Coord]]:
    """``count`` points equally spaced on a circle, turned so that none lies on an axis.

    One derived parameter per distinct coordinate magnitude (``prefix_1 = radius * 0.965926``, ...):
    the points are references, negated by quadrant, never literals.
    """
    start = next(a for a in (180 / count, 90 / count, 15, 10) if all(round((a + 360 * i / count) % 90, 6) not in (0, 90)
                                                                     for i in range(count)))
    magnitudes: dict[float, Coord] = {}

    def coord(value: float) -> Coord:
        m = round(abs(value), 6)
        if m not in magnitudes:
            magnitudes[m] = radius if m == 1 else s.derived(f"{prefix}_{len(magnitudes) + 1}", radius * m, "bolt_circle_offset")
        return signed(magnitudes[m], 1 if value > 0 else -1)

    angles = [math.radians(start + 360 * i / count) for i in range(count)]
    return [[coord(math.cos(a)), coord(math.sin(a))] for a in angles]


@template("l_bracket", level=3, category="bracket")
def l_bracket(s: Sampler, part: Any) -> None:
    """An L-shaped angle bracket with holes in both legs and an optional gusset."""
    leg_a = s.param("base_length", 40, 100, "base_length")
    leg_b = s.param("upright_height", 30, 90, "upright_height")
    width = s.param("width", 30, 80, "overall_width")
    t = s.param("thickness", 4, 10, "thickness")
    hole_d = s.param("hole_diameter", 4, 8, "hole_diameter")
    inner_x: Coord | None = None  # the upright's inner face (declared where it is referenced)
    if s.chance(0.5):  # the L in the XZ plane, its foot centred on the origin, extruded both ways along Y
        inner_x = s.derived("upright_inner_x", t - leg_a * 0.5, "upright_offset")
        half_a = s.derived("half_base_length", leg_a * 0.5, "half_length")
        profile = part.sketch_polygon(name="profile", plane="XZ",
                                      points=[[-half_a, 0], [half_a, 0], [half_a, t], [inner_x, t], [inner_x, leg_b], [-half_a, leg_b]],
                                      closed=True, semantic_type="angle_profile")
        body = part.extrude(name="angle", profile=profile, height=width, direction="both", semantic_type="extruded_angle")
    else:  # a foot plate with the upright raised from its -X end
        foot = part.plate(name="foot", width=leg_a, height=width, thickness=t, semantic_type="base_plate")
        outline = part.sketch_on_face(name="upright_outline", target=foot.top_face(), profile="rectangle", width=t, height=width,
                                      center=[-s.derived("upright_center_x", (leg_a - t) * 0.5, "upright_offset"), 0],
                                      semantic_type="upright_sketch")
        body = part.extrude_on_face(name="angle", target=foot.top_face(), sketch=outline,
                                    height=s.derived("upright_rise", leg_b - t, "upright_rise"), operation="join",
                                    semantic_type="raised_upright")
    if s.chance(0.5):
        body = part.fillet(name="bend", target=body.y_edges(),
                           radius=s.param("bend_radius", 0.5, 1.8, "bend_radius", 0.1), semantic_type="bend_fillet")
    if s.chance(0.5):
        if inner_x is None:
            inner_x = s.derived("upright_inner_x", t - leg_a * 0.5, "upright_offset")
        toe = s.derived("gusset_toe_x", leg_a * 0.1, "gusset_toe")
        top = s.derived("gusset_top_z", leg_b * 0.6, "gusset_height")
        web = part.sketch_polygon(name="gusset_profile", plane="XZ", points=[[inner_x, t], [toe, t], [inner_x, top]],
                                  closed=True, semantic_type="gusset_profile")
        body = part.rib(name="gusset", target=body, sketch=web, thickness=t, semantic_type="gusset_web")
    count = s.integer(1, 3)
    base_x = s.derived("base_hole_x", leg_a * 0.3, "hole_offset")
    ys: list[Coord] = [0]
    if count > 1:  # along Y, from the bottom face (y is -Y there; the rows are symmetric)
        y = scaled(s, "base_hole_y", width, 1 / 6 if count == 2 else 0.25, "hole_offset")
        ys = [y, -y] if count == 2 else [y, 0, -y]
    for i, yy in enumerate(ys):
        body = part.hole(name=f"base_hole_{i + 1}", target=body.bottom_face(), diameter=hole_d, position=[base_x, yy],
                         semantic_type="mounting_hole")
    # on the upright's outer face (left face: x is -Y, y is Z)
    up_z = s.derived("upright_hole_z", (leg_b + t) * 0.5, "hole_height")
    up_y = scaled(s, "upright_hole_y", width, 0.25, "hole_offset")
    for i, sy in enumerate((1, -1)):
        body = part.hole(name=f"upright_hole_{i + 1}", target=body.left_face(), diameter=hole_d, position=[signed(up_y, sy), up_z],
                         semantic_type="mounting_hole")


@template("shelled_enclosure", level=4, category="enclosure")
def shelled_enclosure(s: Sampler, part: Any) -> None:
    """A shelled box enclosure with rounded corners, bosses, vents and a side port."""
    length = s.param("length", 60, 140, "overall_length")
    width = s.param("width", 40, 100, "overall_width")
    height = s.param("height", 20, 60, "overall_height")
    wall = s.param("wall", 1.5, 4, "wall_thickness")
    corner = s.param("corner_radius", 4, 10, "corner_radius")
    box = part.box(name="housing", length=length, width=width, height=height, semantic_type="housing_block")
    rounded = part.fillet(name="rounded", target=box.vertical_edges(), radius=corner, semantic_type="corner_fillet")
    body = part.shell(name="shell", target=rounded, thickness=wall, faces=rounded.bottom_face(), semantic_type="hollowed_enclosure")
    if s.chance(0.7):
        vent_d = s.param("vent_diameter", 2, 4, "vent_diameter")
        pitch = s.derived("vent_pitch", vent_d * 2, "vent_spacing")
        body = part.hole_grid(name="vents", target=body.top_face(), diameter=vent_d, columns=s.integer(3, 6),
                              rows=s.integer(2, 3), column_spacing=pitch, row_spacing=pitch, semantic_type="vent_holes")
    cut_w = s.param("port_width", 8, 20, "port_width")
    cut_h = s.param("port_height", 4, 8, "port_height")
    port_r = s.derived("port_corner_radius", cut_h * 0.25, "corner_radius")
    # a box is centred on the origin (in Z too): the port sits just above the open bottom, the bosses on the top
    port_z = s.derived("port_center_z", wall + cut_h - height * 0.5, "port_height_offset")
    port_x = scaled(s, "port_offset_x", length, s.choice([-0.2, 0.2]), "port_offset")
    wp = part.workplane_on_face(name="front_plane", target=body.front_face(), semantic_type="port_workplane")
    port = part.sketch_rounded_rectangle(name="port_profile", plane=wp, width=cut_w, height=cut_h, corner_radius=port_r,
                                         center=[port_x, port_z], semantic_type="port_profile")
    port_depth = s.derived("port_depth", wall * 2, "cut_depth")
    body = part.extrude_on_face(name="port", target=body.front_face(), sketch=port, depth=port_depth, operation="cut",
                                semantic_type="service_opening")
    boss_r = s.param("boss_radius", 3, 5, "boss_radius", 0.25)
    boss_h = s.param("boss_height", 2, 6, "boss_height")
    inset = s.param("boss_inset", 12, 18, "boss_inset")
    bx = s.derived("boss_offset_x", length * 0.5 - inset, "boss_offset")
    by = s.derived("boss_offset_y", width * 0.5 - inset, "boss_offset")
    boss = part.cylinder(name="boss", radius=boss_r, height=boss_h, semantic_type="boss")
    top = s.derived("half_height", height * 0.5, "half_height")
    boss = part.translate(name="boss_place", target=boss, offset=[bx, by, top], semantic_type="placement")
    boss = part.mirror(name="boss_pair", target=boss, axis="X", plane=None, semantic_type="mirrored_boss")
    if s.chance(0.5):
        boss = part.mirror(name="boss_quad", target=boss, axis="Y", plane=None, semantic_type="mirrored_boss")
    body = part.boolean_join(name="bossed", target=body, tool=boss, semantic_type="joined_boss")
    if s.chance(0.5):
        part.chamfer(name="bottom_break", target=body.bottom_edges(), distance=s.derived("bottom_chamfer", wall * 0.3, "chamfer_distance"),
                     semantic_type="edge_chamfer")


@template("pipe_bracket", level=4, category="bracket")
def pipe_bracket(s: Sampler, part: Any) -> None:
    """A base plate carrying a bent pipe, with mounting holes and rounded corners."""
    length = s.param("plate_length", 60, 120, "overall_length")
    width = s.param("plate_width", 40, 80, "overall_width")
    t = s.param("plate_thickness", 5, 10, "thickness")
    pipe_r = s.param("pipe_radius", 5, 10, "pipe_radius")
    bore = s.param("pipe_wall", 1.5, 3, "wall_thickness")
    rise = s.param("rise", 40, 80, "pipe_rise")
    reach = s.param("reach", 40, 80, "pipe_reach")
    bend = s.param("bend_radius", 12, 20, "bend_radius")
    hole_r = s.param("hole_radius", 2, 4, "hole_radius", 0.1)
    plate = part.plate(name="base_plate", width=length, height=width, thickness=t, semantic_type="base_plate")
    body = part.fillet(name="rounded", target=plate.vertical_edges(), radius=s.param("corner_radius", 3, 8, "corner_radius"),
                       semantic_type="corner_fillet")
    margin = s.param("edge_margin", 8, 12, "edge_margin")
    hx = s.derived("hole_offset_x", length * 0.5 - margin, "hole_offset")
    hy = s.derived("hole_offset_y", width * 0.5 - margin, "hole_offset")
    corners = CORNERS if s.chance(0.5) else [(1, 1), (-1, -1)]
    body = part.hole_pattern(name="mount_holes", target=body.top_face(), radius=hole_r, depth="through",
                             positions=corner_points(hx, hy, corners), semantic_type="mounting_hole")
    path = part.path_bend(name="pipe_path", plane="XZ", length_a=rise, length_b=reach, bend_radius=bend, semantic_type="pipe_path")
    inner = s.derived("pipe_inner_radius", pipe_r - bore, "bore_radius")
    pipe = part.pipe(name="pipe", path=path, radius=pipe_r, inner_radius=inner, semantic_type="pipe_run")
    part.boolean_join(name="assembly", target=body, tool=pipe, semantic_type="joined_pipe")


@template("mirrored_bracket", level=4, category="bracket")
def mirrored_bracket(s: Sampler, part: Any) -> None:
    """A symmetric bracket modelled as one half and mirrored: a clevis with arched ears or a gusseted angle."""
    if s.chance(0.55):
        _clevis_half(s, part)
    else:
        _angle_half(s, part)


def _clevis_half(s: Sampler, part: Any) -> None:
    """A clevis: a drilled base plate, one arched ear (with an outside gusset or pin boss) mirrored across YZ, then pinned."""
    length = s.param("base_length", 110, 200, "overall_length")
    width = s.param("base_width", 44, 80, "overall_width")
    tb = s.param("base_thickness", 5, 10, "base_thickness")
    side = s.param("ear_side_inset", 3, 6, "ear_side_inset")
    he = s.param("ear_height", 32, 55, "ear_height")
    rise = s.param("ear_arc_rise", 11, 15.5, "ear_arc_rise")
    te = s.param("ear_thickness", 5, 10, "ear_thickness")
    outside = s.choice(["flush", "gusset", "boss"])
    inset = s.param("ear_inset", 12, 20, "ear_inset") if outside == "gusset" or s.chance(0.4) else None
    body = part.plate(name="base", width=length, height=width, thickness=tb, semantic_type=s.choice(["base_plate", "mounting_plate"]))
    if s.chance(0.8):
        body = part.fillet(name="base_rounded", target=body.x_edges(), radius=s.param("edge_radius", 0.5, 2, "edge_radius", 0.1),
                           semantic_type="edge_fillet")
    x_out = s.derived("ear_outer_x", length * 0.5 if inset is None else length * 0.5 - inset, "ear_offset")
    x_ear = s.derived("ear_inner_x", x_out - te, "ear_offset")
    # mount holes midway between the middle and each ear
    hole_x = s.derived("mount_hole_x", x_ear * 0.5, "hole_offset")
    hole_y = scaled(s, "mount_hole_y", width, 0.25, "hole_offset")
    hole_d = s.param("mount_hole_diameter", 4.5, 7, "hole_diameter")
    if s.chance(0.5):
        cb_d = s.param("cbore_diameter", 8, 11, "cbore_diameter")
        cb_depth = s.param("cbore_depth", 1.5, 4, "cbore_depth", 0.1)
        for i, position in enumerate(corner_points(hole_x, hole_y)):
            body = part.counterbore(name=f"mount_{i + 1}", target=body.top_face(), diameter=hole_d, cbore_diameter=cb_d,
                                    cbore_depth=cb_depth, position=position, semantic_type="counterbored_hole")
    else:
        body = part.hole_pattern(name="mount_holes", target=body.top_face(),
                                 radius=s.derived("mount_hole_radius", hole_d * 0.5, "hole_radius"), depth="through",
                                 positions=corner_points(hole_x, hole_y), semantic_type="mounting_hole")
    ear_plane = part.workplane(name="ear_plane", plane="YZ", offset=x_ear, semantic_type="ear_plane")
    ear_profile = part.sketch_arc_profile(name="ear_profile", plane=ear_plane, width=s.derived("ear_width", width - side * 2, "ear_width"),
                                          height=he, arc_height=rise, semantic_type="arched_profile")
    ear = part.extrude(name="ear", profile=ear_profile, height=te, semantic_type=s.choice(["extruded_plate", "clevis_ear"]))
    pin_d = s.param("pin_diameter", 6, 11, "pin_diameter")
    if outside == "gusset":
        g = s.param("gusset_size", 6, 10, "gusset_size")
        toe = s.derived("gusset_toe_x", x_out + g, "gusset_toe")
        top = s.derived("gusset_top_z", tb + g, "gusset_height")
        web = part.sketch_polygon(name="gusset_profile", plane="XZ", points=[[x_out, tb], [toe, tb], [x_out, top]], closed=True,
                                  semantic_type="gusset_profile")
        ear = part.rib(name="gusset", target=ear, sketch=web, thickness=s.param("gusset_thickness", 3, 6, "gusset_thickness", 0.1),
                       semantic_type=s.choice(["gusset_web", "stiffening_rib"]))
    elif outside == "boss":
        boss_r = s.derived("boss_radius", pin_d * 0.5 + s.param("boss_wall", 2.5, 4.5, "boss_wall", 0.1), "boss_radius")
        boss = part.cylinder(name="pin_boss", radius=boss_r, height=s.param("boss_height", 2, 5, "boss_height", 0.1), axis="X",
                             semantic_type=s.choice(["pin_boss", "cylindrical_boss"]))
        boss = part.translate(name="boss_place", target=boss, offset=[x_out, 0, he], semantic_type="placement")
        ear = part.boolean_join(name="bossed_ear", target=ear, tool=boss, semantic_type="joined_boss")
    ears = part.mirror(name="ear_pair", target=ear, axis="X", plane=None, semantic_type=s.choice(["mirrored_ear", "symmetric_pair"]))
    body = part.boolean_join(name="clevis", target=body, tool=ears, semantic_type=s.choice(["joined_ears", "clevis_body"]))
    # the pin runs along X through both ears at the arch's springing height (right face: x is +Y, y is Z)
    body = part.hole(name="pin_bore", target=body.right_face(), diameter=pin_d, position=[0, he],
                     semantic_type=s.choice(["pin_bore", "through_hole"]))
    if s.chance(0.5):
        part.slot_cut(name="center_slot", target=body.bottom_face(), length=s.param("center_slot_length", 6, 16, "slot_length"),
                      width=s.param("center_slot_width", 5, 8, "slot_width"), semantic_type=s.choice(["adjustment_slot", "slot"]))


def _angle_half(s: Sampler, part: Any) -> None:
    """The +Y half of a gusseted angle (the L in XZ, extruded to +Y), mirrored across XZ, then slotted and drilled."""
    a = s.param("base_length", 50, 100, "base_length")
    b = s.param("upright_height", 50, 100, "upright_height")
    width = s.param("width", 40, 100, "overall_width")
    t = s.param("thickness", 4, 10, "thickness")
    ha = s.derived("half_base_length", a * 0.5, "half_length")
    ix = s.derived("upright_inner_x", t - a * 0.5, "upright_offset")
    profile = part.sketch_polygon(name="angle_profile", plane="XZ",
                                  points=[[-ha, 0], [ha, 0], [ha, t], [ix, t], [ix, b], [-ha, b]], closed=True,
                                  semantic_type="angle_profile")
    half = part.extrude(name="half_angle", profile=profile, height=s.derived("half_width", width * 0.5, "half_width"), direction="reverse",
                        semantic_type=s.choice(["extruded_profile_body", "extruded_angle"]))
    body = half
    dress = s.choice(["fillet", "fillet", "chamfer", "none"])
    if dress == "fillet":
        body = part.fillet(name="bends", target=body.y_edges(), radius=s.param("bend_radius", 0.5, 1.8, "bend_radius", 0.1),
                           semantic_type=s.choice(["bend_fillet", "edge_fillet"]))
    g = s.param("gusset_size", 12, 22, "gusset_size")
    # the XZ plane's normal is -Y: offset -o lies at y = o
    plane_y = s.derived("gusset_plane_y", width * 0.5 - s.param("gusset_inset", 4, 10, "gusset_inset"), "gusset_offset")
    wp = part.workplane(name="gusset_plane", plane="XZ", offset=-plane_y, semantic_type="gusset_plane")
    web = part.sketch_polygon(name="gusset_profile", plane=wp,
                              points=[[ix, t], [s.derived("gusset_toe_x", t + g - a * 0.5, "gusset_toe"), t],
                                      [ix, s.derived("gusset_top_z", t + g, "gusset_height")]],
                              closed=True, semantic_type="gusset_profile")
    body = part.rib(name="gusset", target=body, sketch=web, thickness=s.param("gusset_thickness", 3, 6, "gusset_thickness", 0.1),
                    semantic_type=s.choice(["gusset_web", "stiffening_rib"]))
    hole_d = s.param("hole_diameter", 4, 8, "hole_diameter")
    off = s.derived("base_hole_x", (t + g) * 0.5, "hole_offset")  # midway between the gusset toe and the free edge
    quarter = s.derived("hole_offset_y", width * 0.25, "hole_offset")  # the middle of the half's width
    up_z = s.derived("upright_hole_z", (b + t + g) * 0.5, "hole_height")
    if s.chance(0.5):  # bottom face: y is -Y
        body = part.counterbore(name="base_hole", target=body.bottom_face(), diameter=hole_d,
                                cbore_diameter=s.param("cbore_diameter", 9, 12, "cbore_diameter"),
                                cbore_depth=s.derived("cbore_depth", t * 0.4, "cbore_depth"), position=[off, -quarter],
                                semantic_type="counterbored_hole")
    else:
        body = part.hole(name="base_hole", target=body.bottom_face(), diameter=hole_d, position=[off, -quarter],
                         semantic_type="mounting_hole")
    body = part.hole(name="upright_hole", target=body.left_face(), diameter=hole_d, position=[-quarter, up_z],
                     semantic_type="mounting_hole")
    body = part.mirror(name="angle", target=body, axis="Y", plane=None, semantic_type=s.choice(["mirrored_half", "symmetric_body"]))
    if s.chance(0.5):
        body = part.slot_cut(name="base_slot", target=body.bottom_face(), length=s.param("slot_length", 4, 8, "slot_length"),
                             width=s.param("slot_width", 4, 7, "slot_width"), position=[off, 0], semantic_type="adjustment_slot")
    if s.chance(0.5):
        body = part.hole(name="upright_center_hole", target=body.left_face(),
                         diameter=s.param("center_hole_diameter", 4, 8, "hole_diameter"), position=[0, up_z],
                         semantic_type="through_hole")
    if dress == "chamfer":
        part.chamfer(name="top_bevel", target=body.top_edges(), distance=s.param("top_chamfer", 0.4, 1.5, "chamfer_distance", 0.1),
                     semantic_type="edge_chamfer")
