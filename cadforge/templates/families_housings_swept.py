"""Families of swept, lofted and shelled parts: brackets, handles, clamps, covers (level 3), enclosures,
housings, manifolds and ducts (level 4).

Registered after :mod:`cadforge.templates.families_housings` (module name order), as when they were one module.
Programs are written in the FllumaOne dialect (see :mod:`cadforge.templates.families_plates`). Geometry
conventions used here (:mod:`cadforge.cad.ops_primitive`, :mod:`cadforge.cad.ops_feature`): a ``plate``
stands on z = 0, a ``box`` is centred on the origin (in Z too); on a side face a position's y is the
global height; on a bottom face the workplane's y runs along -Y.

Features that need a face of one body among several (a bearing seat on the housing's end, not on the
longer base's end) are cut on that body before it is joined to the rest.
"""

from __future__ import annotations

from cadforge.cad.handles import Handle
from cadforge.cad.part import Part
from cadforge.templates import Sampler, template
from cadforge.templates.placement import Coord, Point2, at, corner_points, given, signed
from cadforge.templates.threads import thread_param


# level 3 --------------------------------------------------------------------------------------
@template("lofted_transition_bracket", level=3, category="bracket")
def lofted_transition_bracket(s: Sampler, part: Part) -> None:
    """A drilled flange plate carrying a lofted rectangle-to-round neck with a through bore and optional gussets."""
    a = s.param("neck_length", 28, 60, "neck_length")
    b = s.param("neck_width", 24, 50, "neck_width")
    ear = s.param("flange_margin", 14, 22, "flange_margin")
    t = s.param("flange_thickness", 5, 12, "thickness")
    h = s.param("neck_height", 25, 70, "neck_height")
    r_top = s.param("outlet_radius", 8, 13, "outlet_radius")
    wall = s.param("outlet_wall", 2.5, 5, "wall_thickness")
    body = part.plate(name="flange", width=s.derived("flange_length", a + ear * 2, "overall_length"),
                      height=s.derived("flange_width", b + ear * 2, "overall_width"), thickness=t,
                      semantic_type=s.choice(["base_plate", "mounting_plate"]))
    if s.chance(0.6):
        body = part.fillet(name="rounded_flange", target=body.edges("|Z"), radius=s.param("corner_radius", 2, 8, "corner_radius"),
                           semantic_type="corner_round")
    hole_x = s.derived("hole_offset_x", (a + ear) / 2, "hole_offset")
    if s.choice([2, 2, 3]) == 2:  # drilled before the neck stands on the flange
        hole_y = s.derived("hole_offset_y", (b + ear) / 2, "hole_offset")
        body = part.hole_pattern(name="flange_holes", target=body.top_face(), radius=s.param("hole_radius", 2, 3.25, "hole_radius", 0.05),
                                 depth="through", positions=corner_points(hole_x, hole_y), semantic_type="bolt_hole")
    else:
        body = part.hole_grid(name="flange_holes", target=body.top_face(), diameter=s.param("hole_diameter", 4, 6.5, "hole_diameter"),
                              columns=3, rows=2, column_spacing=hole_x, row_spacing=s.derived("hole_pitch_y", b + ear, "hole_spacing"),
                              semantic_type="bolt_grid")
    low = part.workplane(name="neck_base_plane", plane="XY", offset=s.derived("neck_root_z", t / 2, "plane_offset"),
                         semantic_type="neck_plane")
    high = part.workplane(name="neck_top_plane", plane="XY", offset=s.derived("neck_top_z", t + h, "plane_offset"),
                          semantic_type="neck_plane")
    if s.chance(0.6):
        section = part.sketch_rectangle(name="neck_base", plane=low, width=a, height=b, semantic_type="neck_base_profile")
    else:
        section = part.sketch_rounded_rectangle(name="neck_base", plane=low, width=a, height=b,
                                                corner_radius=s.derived("neck_corner_radius", b * 0.2, "corner_radius"),
                                                semantic_type="neck_base_profile")
    shift: Coord = s.derived("outlet_shift", (a / 2 - r_top) * 0.5, "outlet_offset") if s.chance(0.4) else 0
    centre: Point2 = [shift, 0]
    outlet = part.sketch_circle(name="neck_top", plane=high, radius=r_top, **given(center=centre if shift else None),
                                semantic_type="outlet_profile")
    neck = part.loft(name="neck", profiles=[section, outlet], **given(ruled=True if s.chance(0.4) else None),
                     semantic_type="lofted_transition")
    body = part.boolean_join(name="bracket", target=body, tool=neck, semantic_type="joined_neck")
    if s.chance(0.5):
        body = _transition_gussets(s, part, body, a, ear, t, h, r_top, shift)
    bore_d = s.derived("bore_diameter", (r_top - wall) * 2, "bore_diameter")
    spigot = s.chance(0.6)
    if spigot:
        body = part.boss(name="spigot", target=body.top_face(),
                         diameter=s.derived("spigot_diameter", (r_top - wall * 0.4) * 2, "spigot_diameter"),
                         height=s.param("spigot_height", 3, 10, "spigot_height"), **at(centre), semantic_type="outlet_spigot")
    if s.chance(0.5):
        body = part.hole(name="bore", target=body.top_face(), diameter=bore_d, **at(centre), semantic_type="bore")
    else:
        body = part.counterbore(name="bore", target=body.top_face(), diameter=bore_d,
                                cbore_diameter=s.derived("bore_seat_diameter", (r_top - wall * 0.7) * 2, "counterbore_diameter"),
                                cbore_depth=s.derived("bore_seat_depth", h * 0.2, "counterbore_depth"), **at(centre),
                                semantic_type="bore_seat")
    if spigot and s.chance(0.6):
        part.chamfer(name="outlet_chamfer", target=body.edges(">Z"), distance=s.derived("outlet_chamfer", wall * 0.1, "chamfer_distance"),
                     semantic_type="edge_chamfer")


def _transition_gussets(s: Sampler, part: Part, body: Handle, a, ear, t, h, r_top, shift: Coord) -> Handle:
    """Two triangular gusset webs in the XZ plane, from the neck out over the flange on either side."""
    rib_t = s.param("rib_thickness", 3, 6, "rib_thickness")
    reach = s.param("rib_reach", 0.4, 0.7, "rib_reach_ratio", 0.05)
    root = s.params["neck_root_z"]
    top = s.derived("rib_top_z", t + h * 0.5, "rib_height")
    outer = s.derived("rib_outer_x", a / 2 + ear * reach, "rib_offset")
    if isinstance(shift, (int, float)):
        inner = s.derived("rib_inner_x", r_top * 0.5, "rib_offset")
        sides: list[tuple[Coord, Coord]] = [(inner, outer), (-inner, -outer)]
    else:
        sides = [(s.derived("rib_inner_x_1", shift + r_top * 0.5, "rib_offset"), outer),
                 (s.derived("rib_inner_x_2", shift - r_top * 0.5, "rib_offset"), -outer)]
    for i, (x_in, x_out) in enumerate(sides):
        web = part.sketch_polygon(name=f"rib_profile_{i + 1}", plane="XZ", points=[[x_in, root], [x_out, root], [x_in, top]], closed=True,
                                  semantic_type="gusset_profile")
        body = part.rib(name=f"rib_{i + 1}", target=body, sketch=web, thickness=rib_t, semantic_type="gusset_web")
    return body


@template("swept_pipe_bracket", level=3, category="bracket")
def swept_pipe_bracket(s: Sampler, part: Part) -> None:
    """A drilled mounting plate carrying one or two pipes swept along an arc or a polyline."""
    pipes = s.choice([1, 1, 2])
    length = s.param("plate_length", 70, 130, "overall_length")
    width = s.param("plate_width", 40, 80, "overall_width") if pipes == 1 else s.param("plate_width", 58, 90, "overall_width")
    t = s.param("plate_thickness", 5, 10, "thickness")
    pipe_r = s.param("pipe_radius", 5, 9, "pipe_radius")
    body = part.plate(name="plate", width=length, height=width, thickness=t, semantic_type=s.choice(["mounting_plate", "base_plate"]))
    if s.chance(0.6):
        body = part.fillet(name="rounded_plate", target=body.edges("|Z"), radius=s.param("corner_radius", 3, 8, "corner_radius"),
                           semantic_type="corner_round")
    body = _pipe_bracket_mounts(s, part, body, length, width, t)  # drilled before the pipes rise from the plate
    spacing = s.param("pipe_spacing", 22, 30, "pipe_spacing") if pipes == 2 else None
    plane = "XZ" if spacing is None else part.workplane(name="pipe_plane", plane="XZ",
                                                        offset=s.derived("pipe_offset_y", spacing / 2, "pipe_offset"),
                                                         semantic_type="pipe_plane")
    arc = s.chance(0.5)
    if arc:  # rises from the plate's underside, bending over toward +X
        path = part.path_arc(name="pipe_path", plane=plane, radius=s.param("bend_radius", 25, 50, "bend_radius"),
                             angle=s.param("bend_angle", 50, 130, "bend_angle", 5), semantic_type="arc_path")
    else:  # rises at x = -reach / 2 and runs over to x = +reach / 2 (a drop turns it down again)
        rise = s.param("rise", 25, 60, "rise_height")
        reach = s.param("reach", 30, 70, "reach_length")
        x = s.derived("pipe_run_x", reach / 2, "path_offset")
        root = s.derived("pipe_root_z", t / 2, "path_height")
        top = s.derived("pipe_top_z", t + rise, "path_height")
        points: list[Point2] = [[-x, root], [-x, top], [x, top]]
        if s.chance(0.4):
            points.append([x, s.derived("pipe_end_z", t + rise + s.param("drop", 15, 35, "drop_height"), "path_height")])
        path = part.path_polyline(name="pipe_path", plane=plane, points=points, semantic_type="sweep_path")
    pipe_wall = s.param("pipe_wall", 1.5, 3, "wall_thickness") if s.chance(0.7) else None
    bore = {} if pipe_wall is None else {"inner_radius": s.derived("pipe_bore_radius", pipe_r - pipe_wall, "bore_radius")}
    pipe = part.pipe(name="pipe", path=path, radius=pipe_r, **bore, semantic_type=s.choice(["pipe_run", "swept_tube"]))
    if not arc and s.chance(0.6):
        run, root = s.params["pipe_run_x"], s.params["pipe_root_z"]
        foot = s.derived("gusset_foot_x", pipe_r - pipe_wall / 2 - run if pipe_wall is not None else pipe_r * 0.5 - run, "gusset_offset")
        tip = s.derived("gusset_reach_x", s.params["reach"] * 0.4 - run, "gusset_offset")
        crown = s.derived("gusset_top_z", t + s.params["rise"] * 0.6, "gusset_height")
        web = part.sketch_polygon(name="gusset_profile", plane=plane, points=[[foot, root], [tip, root], [foot, crown]], closed=True,
                                  semantic_type="gusset_profile")
        pipe = part.rib(name="gusseted_pipe", target=pipe, sketch=web, thickness=s.param("gusset_thickness", 2.5, 4.5, "rib_thickness"),
                        semantic_type="gusset_web")
    if spacing is not None:  # its image across the XZ plane
        pipe = part.mirror(name="pipe_pair", target=pipe, axis="Y", semantic_type="pipe_pair")
    part.boolean_join(name="assembly", target=body, tool=pipe, semantic_type=s.choice(["joined_body", "pipe_union"]))


def _pipe_bracket_mounts(s: Sampler, part: Part, body: Handle, length, width, t) -> Handle:
    """Four corner holes or counterbores, or two slots across the plate ends."""
    margin = s.param("edge_margin", 8, 12, "edge_margin")
    hole_d = s.param("hole_diameter", 4, 7, "hole_diameter")
    mount = s.choice(["grid", "counterbore", "slots"])
    y = s.derived("hole_offset_y", width / 2 - margin, "hole_offset")
    if mount == "slots":  # four adjustment slots along X at the corners
        slot_len = s.param("slot_length", 6, 12, "slot_length")
        slot_x = s.derived("slot_offset_x", length / 2 - margin - slot_len / 2, "slot_offset")
        for i, spot in enumerate(corner_points(slot_x, y)):
            body = part.slot_cut(name=f"slot_{i + 1}", target=body.top_face(), length=slot_len, width=hole_d, position=spot,
                                 semantic_type="adjustment_slot")
        return body
    spots = corner_points(s.derived("hole_offset_x", length / 2 - margin, "hole_offset"), y, [(-1, -1), (1, -1), (1, 1), (-1, 1)])
    if mount == "grid":
        return part.hole_pattern(name="mount_holes", target=body.top_face(), radius=s.derived("hole_radius", hole_d / 2, "hole_radius"),
                                 depth="through", positions=spots, semantic_type="mounting_hole")
    cb_d = s.derived("cbore_diameter", hole_d + s.param("cbore_step", 3, 5, "counterbore_step"), "counterbore_diameter")
    cb_depth = s.derived("cbore_depth", t * 0.4, "counterbore_depth")
    for i, spot in enumerate(spots):
        body = part.counterbore(name=f"mount_cbore_{i + 1}", target=body.top_face(), diameter=hole_d, cbore_diameter=cb_d,
                                cbore_depth=cb_depth, position=spot, semantic_type="counterbored_hole")
    return body


@template("swept_handle", level=3, category="handle")
def swept_handle(s: Sampler, part: Part) -> None:
    """A pull handle: a round or flat profile swept along an arch or a U between two tapped feet.

    One half is built from the foot at the origin to the crown (a quarter arc, or a leg bending
    into half the bar), moved so that the crown lies on x = 0, and mirrored into the whole handle.
    """
    arched = s.chance(0.5)
    if arched:
        radius = s.param("arch_radius", 22, 45, "arch_radius")
        path = part.path_arc(name="grip_path", plane="XZ", radius=radius, semantic_type="arc_path")  # a quarter turn
        crown_x = radius
    else:
        crown_x = s.derived("half_span", s.param("span", 60, 120, "overall_length") / 2, "foot_offset")
        path = part.path_bend(name="grip_path", plane="XZ", length_a=s.param("grip_height", 28, 50, "grip_height"), length_b=crown_x,
                              bend_radius=s.param("bend_radius", 10, 20, "bend_radius"), semantic_type="bent_path")
    if s.chance(0.5):
        profile = part.sketch_circle(name="grip_profile", radius=s.param("grip_radius", 4, 7.5, "grip_radius"),
                                     semantic_type="grip_profile")
    else:  # a flat grip, its long side in the handle's plane
        profile = part.sketch_slot(name="grip_profile", length=s.param("grip_length", 4, 10, "grip_length"),
                                   width=s.param("grip_width", 6, 9, "grip_width"), semantic_type="grip_profile")
    transition = s.choice(["round", "right", "transformed"]) if arched else "right"
    grip = part.sweep(name="grip", profile=profile, path=path, **given(transition=None if transition == "round" else transition),
                      semantic_type="swept_grip")
    half = part.boolean_join(name="half_handle", target=grip, tool=_handle_foot(s, part), semantic_type="grip_with_foot")
    half = part.translate(name="half_place", target=half, offset=[-crown_x, 0, 0], semantic_type="half_placement")
    part.mirror(name="handle", target=half, axis="X", semantic_type="mirrored_handle")


def _handle_foot(s: Sampler, part: Part) -> Handle:
    """One foot at the origin (a block or a round foot, dressed), tapped from below; the grip's end sits in it."""
    foot_h = s.param("foot_height", 8, 16, "foot_height")
    if s.chance(0.6):  # a box is centred on the origin: the grip's end sinks half its height in
        foot = part.box(name="foot", length=s.param("foot_length", 18, 28, "foot_length"),
                        width=s.param("foot_width", 22, 32, "foot_width"),
                        height=foot_h, semantic_type="mounting_foot")
        if s.chance(0.6):
            foot = part.fillet(name="rounded_foot", target=foot.edges("|Z"), radius=s.param("foot_corner_radius", 1.5, 4, "corner_radius"),
                               semantic_type="corner_round")
    else:
        sole = part.workplane(name="foot_sole_plane", plane="XY", offset=-s.derived("foot_drop", foot_h / 2, "plane_offset"),
                              semantic_type="foot_plane")
        disc = part.sketch_circle(name="foot_outline", plane=sole, radius=s.param("foot_radius", 12, 17, "foot_radius"),
                                  semantic_type="foot_profile")
        foot = part.extrude(name="foot", profile=disc, height=foot_h, semantic_type="round_foot")
    if s.chance(0.5):
        foot = part.chamfer(name="chamfered_foot", target=foot.edges("<Z"),
                            distance=s.param("foot_chamfer", 0.5, 1.5, "chamfer_distance", 0.1),
                            semantic_type="edge_chamfer")
    tap_d, pitch = thread_param(s, "tap", 4, 8)
    return part.threaded_hole_on_face(name="foot_tap", target=foot.bottom_face(), major_diameter=tap_d, pitch=pitch,
                                      depth=s.derived("tap_depth", foot_h * 0.4, "thread_depth"), semantic_type="threaded_hole")


@template("clamp_block", level=3, category="clamp")
def clamp_block(s: Sampler, part: Part) -> None:
    """A split clamp block: a bored block slit to one face and closed by a counterbored screw into a tapped jaw."""
    bore_d = s.param("bore_diameter", 10, 30, "bore_diameter")
    ligament = s.param("ligament", 12, 20, "ligament_thickness")
    side = s.param("jaw_width", 12, 22, "jaw_width")
    screws = s.choice([1, 1, 2])
    depth_y = s.param("block_depth", 16, 40, "overall_depth") if screws == 1 else s.param("block_depth", 26, 46, "overall_depth")
    height = s.derived("block_height", bore_d + ligament * 2, "overall_height")
    length = s.derived("block_length", bore_d + side * 2, "overall_length")
    body = part.box(name="block", length=length, width=depth_y, height=height, semantic_type=s.choice(["clamp_body", "stock_block"]))
    if s.chance(0.6):
        body = part.chamfer(name="edge_break", target=body.edges(s.choice(["|Y", "|Z"])),
                            distance=s.param("edge_chamfer", 0.5, 2, "chamfer_distance", 0.1), semantic_type="edge_chamfer")
    body = part.hole(name="bore", target=body.back_face() if s.chance(0.5) else body.front_face(), diameter=bore_d,
                     semantic_type="clamp_bore")
    if s.chance(0.6):
        body = part.chamfer(name="bore_edge_break", target=body.edges("%CIRCLE"),
                            distance=s.param("bore_chamfer", 0.5, 1.5, "chamfer_distance", 0.1), semantic_type="lead_in_chamfer")
    body = part.rectangular_pocket(name="split", target=body.top_face(), length=s.param("slit_width", 1, 3, "slit_width"),
                                   width=s.derived("slit_span", depth_y * 1.2, "slit_length"),
                                   depth=s.derived("slit_depth", height / 2, "slit_depth"), semantic_type="clamp_slit")
    screw_d = s.param("screw_diameter", 3, 5.5, "screw_diameter")
    screw_z = s.derived("screw_height", bore_d / 2 + ligament / 2, "screw_height")
    head_right = s.chance(0.5)
    pitch = s.param("screw_pitch", 0.5, 0.9, "thread_pitch", 0.05)
    cb_d = s.derived("screw_cbore_diameter", screw_d * 1.8, "counterbore_diameter")
    cb_depth = s.derived("screw_cbore_depth", side / 2, "counterbore_depth")
    reach = s.derived("screw_depth", length / 2, "hole_depth")
    offsets: list[Coord] = [0] if screws == 1 else [-s.derived("screw_offset", depth_y * 0.25, "screw_offset"), s.params["screw_offset"]]
    for i, dy in enumerate(offsets):  # the two end faces' workplanes run their x along opposite global Y
        head = body.right_face() if head_right else body.left_face()
        body = part.counterbore(name=f"screw_clearance_{i + 1}", target=head, diameter=screw_d, cbore_diameter=cb_d, cbore_depth=cb_depth,
                                depth=reach, position=[dy, screw_z], semantic_type="screw_clearance")
        nut = body.left_face() if head_right else body.right_face()
        body = part.threaded_hole_on_face(name=f"screw_thread_{i + 1}", target=nut, major_diameter=screw_d, pitch=pitch, depth=reach,
                                          offset=[signed(dy, -1), screw_z], semantic_type="threaded_hole")
    if s.chance(0.3):
        mount_x = s.derived("mount_offset_x", length / 2 - side / 2, "hole_offset")
        part.hole_pattern(name="mount_holes", target=body.back_face() if s.chance(0.5) else body.front_face(),
                          radius=s.param("mount_hole_radius", 2, 3.5, "hole_radius", 0.1), depth="through",
                          positions=[[-mount_x, -screw_z], [mount_x, -screw_z]], semantic_type="mounting_hole")
    elif s.chance(0.8):
        mount_d, mount_pitch = thread_param(s, "mount", 4, 7)
        mount_x = s.derived("mount_offset_x", length / 2 - side / 2, "hole_offset")
        depth = s.derived("mount_tap_depth", ligament * 0.6, "thread_depth")
        for i, sx in enumerate((-1, 1)):
            body = part.threaded_hole_on_face(name=f"mount_tap_{i + 1}", target=body.bottom_face(), major_diameter=mount_d,
                                              pitch=mount_pitch,
                                              depth=depth, offset=[signed(mount_x, sx), 0], semantic_type="threaded_hole")


@template("service_cover_box", level=3, category="enclosure")
def service_cover_box(s: Sampler, part: Part) -> None:
    """An open shelled service box with a bolting flange, a rebated lip, corner bosses and holes."""
    length = s.param("length", 60, 140, "overall_length")
    width = s.param("width", 45, 100, "overall_width")
    height = s.param("height", 25, 60, "overall_height")
    wall = s.param("wall", 2, 4, "wall_thickness")
    box = part.box(name="box", length=length, width=width, height=height, semantic_type="enclosure_blank")
    body = part.shell(name="shell", target=box, thickness=wall, faces=box.top_face(),
                      semantic_type=s.choice(["shelled_body", "hollow_box"]))
    boss_d = s.param("boss_diameter", 6, 10, "boss_diameter")
    inset_x = s.derived("boss_offset_x", length / 2 - wall - boss_d * 0.75, "boss_offset")
    inset_y = s.derived("boss_offset_y", width / 2 - wall - boss_d * 0.75, "boss_offset")
    four = s.chance(0.6)
    body = _floor_bosses(s, part, body, boss_d, inset_x, inset_y, height, wall, four)
    flange_w = s.param("flange_width", 8, 16, "flange_width")
    outline = part.sketch_on_face(name="flange_outline", target=body.top_face(), profile="rectangle",
                                  width=s.derived("flange_length", length + flange_w * 2, "flange_length"),
                                  height=s.derived("flange_span", width + flange_w * 2, "flange_width"), semantic_type="flange_sketch")
    flange_t = s.param("flange_thickness", 2.5, 6, "flange_thickness")
    body = part.extrude_on_face(name="flange", target=body.top_face(), sketch=outline, height=flange_t, operation="join",
                                semantic_type="bolting_flange")
    opening = part.sketch_on_face(name="opening_outline", target=body.top_face(), profile="rectangle",
                                  width=s.derived("opening_length", length - wall, "opening_length"),
                                  height=s.derived("opening_width", width - wall, "opening_width"), semantic_type="opening_sketch")
    body = part.extrude_on_face(name="opening", target=body.top_face(), sketch=opening,
                                depth=s.derived("opening_depth", flange_t + s.param("rebate_depth", 0.5, 2, "rebate_depth", 0.1),
                                                "opening_depth"),
                                operation="cut", semantic_type=s.choice(["service_opening", "rebated_opening"]))
    if s.chance(0.7):  # from below: the bottom face's workplane y runs along -Y
        body = part.hole_pattern(name="boss_holes", target=body.bottom_face(),
                                 radius=s.derived("boss_hole_radius", boss_d * 0.225, "hole_radius"),
                                 depth="through",
                                 positions=corner_points(inset_x, inset_y, [(sx, -sy) for sx, sy in CORNER_SETS[0 if four else 1]]),
                                 semantic_type="mounting_hole")
    flange_x = s.derived("flange_hole_offset_x", (length + flange_w) / 2, "hole_offset")
    if s.chance(0.5):
        flange_y = s.derived("flange_hole_offset_y", (width + flange_w) / 2, "hole_offset")
        part.hole_pattern(name="flange_holes", target=body.top_face(), radius=s.param("flange_hole_radius", 1.75, 3, "hole_radius", 0.05),
                          depth="through", positions=corner_points(flange_x, flange_y), semantic_type="bolt_hole")
    else:
        part.hole_grid(name="flange_holes", target=body.top_face(), diameter=s.param("flange_hole_diameter", 3.5, 6, "hole_diameter"),
                       columns=3, rows=2, column_spacing=flange_x,
                       row_spacing=s.derived("flange_hole_pitch_y", width + flange_w, "hole_spacing"),
                       semantic_type="bolt_grid")


CORNER_SETS = ([(-1, -1), (1, -1), (1, 1), (-1, 1)], [(1, 1), (-1, -1)])
"""All four corners, or one diagonal pair."""


def corner_posts(s: Sampler, part: Part, prefix: str, radius, length, x, y, z, four: bool, semantic_type: str) -> Handle:
    """Round posts near a box's corners as one solid: a cylinder moved to ``[x, y, z]``, mirrored twice or turned half a turn.

    ``radius``, ``length`` and ``z`` (the posts' bottom) are references; the posts are ``{prefix}`` features.
    """
    post = part.cylinder(name=prefix, radius=radius, height=length, semantic_type=semantic_type)
    post = part.translate(name=f"{prefix}_place", target=post, offset=[x, y, z], semantic_type=f"{prefix}_placement")
    if four:
        post = part.mirror(name=f"{prefix}_pair", target=post, axis="X", semantic_type=f"{prefix}_pair")
        return part.mirror(name=f"{prefix}_set", target=post, axis="Y", semantic_type=f"corner_{prefix}_set")
    return part.circular_pattern(name=f"{prefix}_set", target=post, count=2, semantic_type=f"diagonal_{prefix}_pair")


def _floor_bosses(s: Sampler, part: Part, body: Handle, boss_d, x, y, height, wall, four: bool) -> Handle:
    """Round bosses standing on the box's inside floor near its corners, rooted in the floor."""
    posts = corner_posts(s, part, "boss", s.derived("boss_radius", boss_d / 2, "boss_radius"),
                         s.derived("boss_length", s.param("boss_height", 3, 10, "boss_height") + wall / 2, "boss_height"), x, y,
                         s.derived("boss_root_z", wall / 2 - height / 2, "boss_offset"), four, s.choice(["standoff_boss", "round_boss"]))
    return part.boolean_join(name="bossed_box", target=body, tool=posts, semantic_type="joined_bosses")
