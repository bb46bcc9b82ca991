"""Families of swept, lofted and shelled parts: brackets, handles, clamps, covers (level 3), enclosures,
housings, manifolds and ducts (level 4).

Registered after :mod:`cadforge.templates.families_housings` (module name order), as when they were one module.
"""

from __future__ import annotations

from cadforge.templates import Sampler, template
from cadforge.templates.placement import Coord, Point2
from cadforge.templates.threads import thread_param


# level 3 --------------------------------------------------------------------------------------
@template("lofted_transition_bracket", level=3, category="bracket")
def lofted_transition_bracket(s: Sampler, part) -> None:
    """A flange plate carrying a lofted rectangle-to-round neck with a through bore and bolt holes."""
    a = s.param("neck_length", 28, 60, "length")
    b = s.param("neck_width", 24, 50, "width")
    ear = s.param("flange_margin", 14, 22, "offset")
    t = s.param("flange_thickness", 5, 12, "thickness")
    h = s.param("neck_height", 25, 70, "height")
    r_top = s.param("outlet_radius", 8, 13, "radius")
    wall = s.param("outlet_wall", 2.5, 5, "wall")
    plate = part.plate(length=a + ear * 2, width=b + ear * 2, thickness=t,
                       label=s.choice(["base_plate", "mounting_plate"])).named("flange")
    body = plate
    if s.chance(0.6):
        body = part.fillet(target=plate, edges=plate.edges("|Z"), radius=s.param("corner_radius", 2, 8, "radius"),
                           label="corner_round").named("rounded_flange")
    low = part.workplane(plane="XY", offset=t * 0.5).named("neck_base_plane")
    high = part.workplane(plane="XY", offset=t + h).named("neck_top_plane")
    if s.chance(0.6):
        section = part.sketch_rectangle(plane=low, width=a, height=b).named("neck_base")
    else:
        section = part.sketch_rounded_rectangle(plane=low, width=a, height=b, corner_radius=b * 0.2).named("neck_base")
    shift = (a / 2 - r_top) * 0.5 if s.chance(0.4) else 0
    outlet = part.sketch_circle(plane=high, radius=r_top, center=(shift, 0)).named("neck_top")
    neck = part.loft(sections=[section, outlet], ruled=s.chance(0.4), label="lofted_transition").named("neck")
    body = part.join(target=body, tool=neck).named("bracket")
    if s.chance(0.5):
        rib_t = s.param("rib_thickness", 3, 6, "thickness")
        reach = s.param("rib_reach", 0.4, 0.7, "ratio", 0.05)
        web = part.sketch_polyline(plane="XZ", points=[
            (shift + r_top * 0.5, t * 0.5), (a / 2 + ear * reach, t * 0.5), (shift + r_top * 0.5, t + h * 0.5)],
            label="polyline_profile").named("rib_profile_1")
        body = part.rib(target=body, sketch=web, thickness=rib_t, label="gusset_web").named("rib_1")
        web = part.sketch_polyline(plane="XZ", points=[
            (shift - r_top * 0.5, t * 0.5), (0 - a / 2 - ear * reach, t * 0.5), (shift - r_top * 0.5, t + h * 0.5)],
            label="polyline_profile").named("rib_profile_2")
        body = part.rib(target=body, sketch=web, thickness=rib_t, label="gusset_web").named("rib_2")
    bore_d = (r_top - wall) * 2
    spigot = s.chance(0.6)
    top = neck
    if spigot:
        top = part.boss(target=body, face=neck.top_face(), diameter=(r_top - wall * 0.4) * 2,
                        height=s.param("spigot_height", 3, 10, "height"), label="cylindrical_boss").named("spigot")
        body = top
    if s.chance(0.5):
        body = part.hole(target=body, face=top.top_face(), diameter=bore_d, label="bore").named("bore")
    else:
        body = part.counterbore(target=body, face=top.top_face(), diameter=bore_d, cbore_diameter=(r_top - wall * 0.7) * 2,
                                cbore_depth=h * 0.2).named("bore")
    if spigot and s.chance(0.6):
        body = part.chamfer(target=body, edges=body.edges(">Z"), distance=wall * 0.1, label="edge_chamfer").named("outlet_chamfer")
    hole_d = s.param("hole_diameter", 4, 6.5, "diameter")
    columns = s.choice([2, 2, 3])
    part.hole_grid(target=body, face=plate.top_face(), diameter=hole_d, columns=columns, rows=2,
                   column_spacing=(a + ear) / (columns - 1), row_spacing=b + ear, label="bolt_grid").named("flange_holes")


@template("swept_pipe_bracket", level=3, category="bracket")
def swept_pipe_bracket(s: Sampler, part) -> None:
    """A mounting plate carrying one or two swept pipes along an arc or a polyline, with bolt holes."""
    pipes = s.choice([1, 1, 2])
    length = s.param("plate_length", 70, 130, "length")
    width = s.param("plate_width", 40, 80, "width") if pipes == 1 else s.param("plate_width", 58, 90, "width")
    t = s.param("plate_thickness", 5, 10, "thickness")
    pipe_r = s.param("pipe_radius", 5, 9, "radius")
    plate = part.plate(length=length, width=width, thickness=t, label=s.choice(["mounting_plate", "base_plate"])).named("plate")
    body = plate
    if s.chance(0.6):
        body = part.fillet(target=plate, edges=plate.edges("|Z"), radius=s.param("corner_radius", 3, 8, "radius"),
                           label="corner_round").named("rounded_plate")
    spacing = s.param("pipe_spacing", 22, 30, "spacing") if pipes == 2 else None
    plane = part.workplane(plane="XZ", offset=spacing / 2 if spacing is not None else 0).named("pipe_plane")
    if s.chance(0.5):
        path = part.path_arc(plane=plane, radius=s.param("bend_radius", 25, 50, "radius"),
                             angle=s.choice([60, 75, 90, 120])).named("pipe_path")
        lift = True
    else:
        rise = s.param("rise", 25, 60, "height")
        reach = s.param("reach", 30, 70, "length")
        points = [(0, t * 0.5), (0, t + rise), (reach, t + rise)]
        if s.chance(0.4):
            points.append((reach, t + rise + s.param("drop", 15, 35, "height")))
        path = part.path_polyline(plane=plane, points=points).named("pipe_path")
        lift = False
    pipe_wall = s.param("pipe_wall", 1.5, 3, "wall") if s.chance(0.7) else None
    inner = pipe_r - pipe_wall if pipe_wall is not None else None
    pipe = part.sweep_tube(path=path, radius=pipe_r, inner_radius=inner,
                           label=s.choice(["pipe_run", "swept_tube"])).named("pipe")
    if not lift and s.chance(0.6):
        foot_x = pipe_r - pipe_wall * 0.5 if pipe_wall is not None else pipe_r * 0.5
        web = part.sketch_polyline(plane=plane, points=[(foot_x, t * 0.5), (reach * 0.4, t * 0.5), (foot_x, t + rise * 0.6)],
                                   label="polyline_profile").named("gusset_profile")
        pipe = part.rib(target=pipe, sketch=web, thickness=s.param("gusset_thickness", 2.5, 4.5, "thickness"),
                        label="gusset_web").named("gusseted_pipe")
    if lift:
        pipe = part.translate(target=pipe, offset=(0, 0, t * 0.5)).named("seated_pipe")
    if pipes == 2:
        body = part.linear_pattern(target=body, tool=pipe, count=2, spacing=spacing, direction="Y",
                                   label="linear_feature_pattern").named("pipe_pair")
    else:
        body = part.join(target=body, tool=pipe, label=s.choice(["joined_body", "merged_feature"])).named("assembly")
    margin = s.param("edge_margin", 8, 12, "offset")
    hole_d = s.param("hole_diameter", 4, 7, "diameter")
    mount = s.choice(["grid", "counterbore", "slots"])
    if mount == "grid":
        part.hole_grid(target=body, face=plate.top_face(), diameter=hole_d, columns=2, rows=2,
                       column_spacing=length - margin * 2, row_spacing=width - margin * 2, label="bolt_grid").named("mount_holes")
    elif mount == "counterbore":
        cb_d = hole_d + s.param("cbore_step", 3, 5, "clearance")
        for i, (sx, sy) in enumerate([(-1, -1), (1, -1), (1, 1), (-1, 1)]):
            body = part.counterbore(target=body, face=plate.top_face(), diameter=hole_d, cbore_diameter=cb_d,
                                    cbore_depth=t * 0.4, position=(sx * (length / 2 - margin), sy * (width / 2 - margin))
                                    ).named(f"mount_cbore_{i + 1}")
    else:
        for i, sx in enumerate((-1, 1)):
            body = part.slot_cut(target=body, face=plate.top_face(), length=width - margin * 2 - hole_d * 2, width=hole_d,
                                 position=(sx * (length / 2 - margin), 0), angle=90, label="adjustment_slot").named(f"slot_{i + 1}")


@template("swept_handle", level=3, category="handle")
def swept_handle(s: Sampler, part) -> None:
    """A pull handle: a round or flat profile swept along an arch or a U path between two tapped feet."""
    arched = s.chance(0.5)
    if arched:
        radius = s.param("arch_radius", 22, 45, "radius")
        span = radius * 2
        path = part.path_arc(plane="XZ", radius=radius, angle=180, label="arc_path").named("grip_path")
    else:
        span = s.param("span", 60, 120, "length")
        grip_h = s.param("grip_height", 28, 50, "height")
        path = part.path_polyline(plane="XZ", points=[(0, 0), (0, grip_h), (span, grip_h), (span, 0)]).named("grip_path")
    if s.chance(0.5):
        profile = part.sketch_circle(plane="XY", radius=s.param("grip_radius", 4, 7.5, "radius")).named("grip_profile")
    else:
        profile = part.sketch_slot(plane="XY", length=s.param("grip_length", 4, 10, "length"),
                                   width=s.param("grip_width", 6, 9, "width"), angle=90).named("grip_profile")
    grip = part.sweep(sketch=profile, path=path, transition=s.choice(["round", "right", "transformed"]) if arched else "right",
                      label="swept_profile_body").named("grip")
    foot_h = s.param("foot_height", 8, 16, "height")
    if s.chance(0.6):
        foot = part.box(length=s.param("foot_length", 18, 28, "length"), width=s.param("foot_width", 22, 32, "width"),
                        height=foot_h * 1.3, origin=(0, 0, 0 - foot_h), label="mounting_block").named("foot")
        if s.chance(0.6):
            foot = part.fillet(target=foot, edges=foot.edges("|Z"), radius=s.param("foot_corner_radius", 1.5, 4, "radius"),
                               label="corner_round").named("rounded_foot")
        if s.chance(0.5):
            foot = part.chamfer(target=foot, edges=foot.edges("<Z"), distance=s.param("foot_chamfer", 0.5, 1.5, "offset", 0.1),
                                label="edge_chamfer").named("chamfered_foot")
    else:
        foot = part.cylinder(radius=s.param("foot_radius", 12, 17, "radius"), height=foot_h * 1.3,
                             origin=(0, 0, 0 - foot_h), label="round_boss_body").named("foot")
        if s.chance(0.6):
            foot = part.chamfer(target=foot, edges=foot.edges("<Z"), distance=s.param("foot_chamfer", 0.5, 1.5, "offset", 0.1),
                                label="edge_chamfer").named("chamfered_foot")
    body = part.linear_pattern(target=grip, tool=foot, count=2, spacing=span, direction="X",
                               label="linear_feature_pattern").named("handle")
    tap_d, pitch = thread_param(s, "tap", 4, 8)
    for i, x in enumerate((0, span)):
        body = part.threaded_hole(target=body, face=foot.bottom_face(), diameter=tap_d, pitch=pitch, depth=foot_h * 0.75,
                                  position=(x, 0)).named(f"foot_tap_{i + 1}")


@template("clamp_block", level=3, category="clamp")
def clamp_block(s: Sampler, part) -> None:
    """A split clamp block: a bored block slit to one face and closed by a counterbored screw into a tapped jaw."""
    bore_d = s.param("bore_diameter", 10, 30, "diameter")
    ligament = s.param("ligament", 12, 20, "thickness")
    side = s.param("jaw_width", 12, 22, "width")
    screws = s.choice([1, 1, 2])
    depth_y = s.param("block_depth", 16, 40, "depth") if screws == 1 else s.param("block_depth", 26, 46, "depth")
    height = s.derived("block_height", bore_d + ligament * 2, "height")
    length = s.derived("block_length", bore_d + side * 2, "length")
    block = part.box(length=length, width=depth_y, height=height, label=s.choice(["mounting_block", "stock_block"])).named("block")
    body = block
    if s.chance(0.6):
        body = part.chamfer(target=block, edges=block.edges(s.choice(["|Y", "|Z"])),
                            distance=s.param("edge_chamfer", 0.5, 2, "offset", 0.1), label="edge_chamfer").named("edge_break")
    body = part.hole(target=body, face=block.faces(s.choice(["<Y", ">Y"])), diameter=bore_d, label="bore",
                     role="primary_feature").named("bore")
    if s.chance(0.6):
        body = part.chamfer(target=body, edges=body.edges("%CIRCLE"), distance=s.param("bore_chamfer", 0.5, 1.5, "offset", 0.1),
                            label="lead_in_chamfer").named("bore_edge_break")
    gap = s.param("slit_width", 1, 3, "width")
    slit = part.box(length=gap, width=depth_y * 1.2, height=bore_d * 0.5 + ligament * 1.5, origin=(0, 0, height / 2),
                    label="stock_block", role="construction").named("slit_tool")
    body = part.cut_solid(target=body, tool=slit, label=s.choice(["cut_body", "clearance_cut"])).named("split")
    screw_d = s.param("screw_diameter", 3, 5.5, "diameter")
    screw_z = bore_d / 2 + ligament / 2
    head = s.choice([">X", "<X"])
    nut = "<X" if head == ">X" else ">X"
    pitch = s.param("screw_pitch", 0.5, 0.9, "spacing", 0.05)
    offsets: list[Coord] = [0] if screws == 1 else [0 - depth_y * 0.25, depth_y * 0.25]
    for i, dy in enumerate(offsets):
        body = part.counterbore(target=body, face=block.faces(head), diameter=screw_d, cbore_diameter=screw_d * 1.8,
                                cbore_depth=side * 0.5, depth=length / 2, position=(dy, screw_z)).named(f"screw_clearance_{i + 1}")
        body = part.threaded_hole(target=body, face=block.faces(nut), diameter=screw_d, pitch=pitch, depth=length / 2,
                                  position=(0 - dy, screw_z)).named(f"screw_thread_{i + 1}")
    if s.chance(0.3):
        part.hole_pattern(target=body, face=block.faces(s.choice(["<Y", ">Y"])),
                          diameter=s.param("mount_hole_diameter", 4, 7, "diameter"), count=2, spacing=bore_d + side,
                          position=(0, 0 - bore_d / 2 - ligament / 2), label="hole_row").named("mount_holes")
    elif s.chance(0.8):
        mount_d, mount_pitch = thread_param(s, "mount", 4, 7)
        for i, sx in enumerate((-1, 1)):
            body = part.threaded_hole(target=body, face=block.bottom_face(), diameter=mount_d, pitch=mount_pitch,
                                      depth=ligament * 0.6, position=(sx * (bore_d / 2 + side / 2), 0)).named(f"mount_tap_{i + 1}")


@template("service_cover_box", level=3, category="enclosure")
def service_cover_box(s: Sampler, part) -> None:
    """An open shelled service box with a bolting flange, a rebated lip, corner bosses and holes."""
    length = s.param("length", 60, 140, "length")
    width = s.param("width", 45, 100, "width")
    height = s.param("height", 25, 60, "height")
    wall = s.param("wall", 2, 4, "wall")
    box = part.box(length=length, width=width, height=height, label="base_block").named("box")
    shelled = part.shell(target=box, faces=box.top_face(), thickness=wall,
                         label=s.choice(["shelled_body", "hollowed_enclosure"])).named("shell")
    flange_w = s.param("flange_width", 8, 16, "width")
    flange_t = s.param("flange_thickness", 2.5, 6, "thickness")
    rim = part.sketch_on_face(face=shelled.top_face()).named("rim_plane")
    outline = part.sketch_rectangle(plane=rim, width=length + flange_w * 2, height=width + flange_w * 2).named("flange_outline")
    flange = part.face_extrude_add(target=shelled, sketch=outline, distance=flange_t, label="face_pad").named("flange")
    top = part.sketch_on_face(face=flange.top_face()).named("flange_plane")
    opening = part.sketch_rectangle(plane=top, width=length - wall, height=width - wall).named("opening_outline")
    body = part.face_extrude_cut(target=flange, sketch=opening, depth=flange_t + s.param("rebate_depth", 0.5, 2, "depth", 0.1),
                                 label=s.choice(["service_opening", "window_cutout"])).named("opening")
    boss_d = s.param("boss_diameter", 6, 10, "diameter")
    boss_h = s.param("boss_height", 3, 10, "height")
    inset = wall + boss_d * 0.75
    corners = [(-1, -1), (1, -1), (1, 1), (-1, 1)] if s.chance(0.6) else [(-1, -1), (1, 1)]
    for i, (sx, sy) in enumerate(corners):
        body = part.boss(target=body, face=shelled.faces("<Z[1]"), diameter=boss_d, height=boss_h,
                         position=(sx * (length / 2 - inset), sy * (width / 2 - inset)),
                         label=s.choice(["standoff_boss", "cylindrical_boss"])).named(f"boss_{i + 1}")
    if s.chance(0.7):
        for i, (sx, sy) in enumerate(corners):
            body = part.hole(target=body, face=box.bottom_face(), diameter=boss_d * 0.45,
                             position=(sx * (length / 2 - inset), 0 - sy * (width / 2 - inset)),
                             label="mounting_hole").named(f"boss_hole_{i + 1}")
    columns = s.choice([2, 3])
    part.hole_grid(target=body, face=flange.top_face(), diameter=s.param("flange_hole_diameter", 3.5, 6, "diameter"),
                   columns=columns, rows=2, column_spacing=(length + flange_w) / (columns - 1), row_spacing=width + flange_w,
                   label="bolt_grid").named("flange_holes")


# level 4 --------------------------------------------------------------------------------------
@template("shelled_enclosure_bossed", level=4, category="enclosure")
def shelled_enclosure_bossed(s: Sampler, part) -> None:
    """A rounded shelled enclosure with feet, a row of internal standoffs, side vents and a cable port."""
    length = s.param("length", 80, 150, "length")
    width = s.param("width", 50, 100, "width")
    height = s.param("height", 30, 60, "height")
    wall = s.param("wall", 1.8, 3.5, "wall")
    corner = s.param("corner_radius", 5, 12, "radius")
    box = part.box(length=length, width=width, height=height, label=s.choice(["base_block", "stock_block"])).named("housing")
    rounded = part.fillet(target=box, edges=box.edges("|Z"), radius=corner, label="corner_round").named("rounded")
    shelled = part.shell(target=rounded, faces=rounded.top_face(), thickness=wall,
                         label=s.choice(["hollowed_enclosure", "shelled_body"])).named("shell")
    body = shelled
    foot_d = s.param("foot_diameter", 8, 14, "diameter")
    foot_h = s.param("foot_height", 2, 5, "height")
    foot_inset = s.param("foot_inset", 10, 16, "offset")
    feet = [(1, 1), (-1, 1), (-1, -1), (1, -1)] if s.chance(0.7) else [(1, 1), (-1, -1)]
    for i, (sx, sy) in enumerate(feet):
        body = part.boss(target=body, face=rounded.bottom_face(), diameter=foot_d, height=foot_h,
                         position=(sx * (length / 2 - foot_inset), sy * (width / 2 - foot_inset)),
                         label=s.choice(["standoff_boss", "cylindrical_boss"])).named(f"foot_{i + 1}")
    standoff_d = s.param("standoff_diameter", 5, 9, "diameter")
    standoff_h = s.param("standoff_height", 4, 12, "height")
    count = s.integer(2, 4)
    pitch = s.derived("standoff_pitch", (length - wall * 2 - corner * 2 - standoff_d * 2) / (count - 1), "spacing")
    row_y = width / 2 - wall - standoff_d * 1.5
    post = part.cylinder(radius=standoff_d / 2, height=standoff_h + wall * 0.5,
                         origin=(0 - pitch * (count - 1) / 2, row_y, wall * 0.5), label="round_boss_body",
                         role="construction").named("standoff")
    body = part.linear_pattern(target=body, tool=post, count=count, spacing=pitch, direction="X",
                               label="linear_feature_pattern").named("standoffs")
    if s.chance(0.5):
        body = part.hole(target=body, face=rounded.bottom_face(), diameter=standoff_d * 0.45, depth=wall + standoff_h * 0.8,
                         position=(0 - pitch * (count - 1) / 2, 0 - row_y), label="blind_hole").named("standoff_bore")
    vent_d = s.param("vent_diameter", 2, 4, "diameter")
    columns = s.integer(3, 6)
    rows = s.integer(2, 3)
    body = part.hole_grid(target=body, face=box.faces(s.choice([">Y", "<Y"])), diameter=vent_d, columns=columns, rows=rows,
                          column_spacing=vent_d * 2, row_spacing=vent_d * 2, depth=wall * 2,
                          label=s.choice(["hole_grid", "hole_grid", "bolt_grid"])).named("vents")
    port_face = part.sketch_on_face(face=box.faces(s.choice([">X", "<X"]))).named("port_plane")
    port_z = 0 - height / 2 + wall + s.param("port_elevation", 8, 14, "offset")
    if s.chance(0.5):
        port = part.sketch_circle(plane=port_face, radius=s.param("port_radius", 3, 7, "radius"),
                                  center=(0, port_z)).named("port_profile")
    else:
        port_h = s.param("port_height", 5, 10, "height")
        port = part.sketch_rounded_rectangle(plane=port_face, width=s.param("port_width", 10, 24, "width"), height=port_h,
                                             corner_radius=port_h * 0.3, center=(0, port_z)).named("port_profile")
    body = part.face_extrude_cut(target=body, sketch=port, depth=wall * 2,
                                 label=s.choice(["service_opening", "face_cutout"])).named("cable_port")
    part.chamfer(target=body, edges=body.edges(">Z"), distance=wall * 0.3, label="edge_chamfer").named("rim_chamfer")


@template("bearing_pillow_housing", level=4, category="housing")
def bearing_pillow_housing(s: Sampler, part) -> None:
    """A bearing pillow housing: slotted base, ribbed cylindrical housing, bearing seat and a grease port."""
    base_len = s.param("base_length", 55, 95, "length")
    ear = s.param("ear_width", 16, 26, "width")
    radius = s.param("housing_radius", 16, 30, "radius")
    t = s.param("base_thickness", 8, 16, "thickness")
    housing_len = s.param("housing_length", 30, 50, "length")
    wall = s.param("housing_wall", 3.5, 6, "wall")
    base_w = s.derived("base_width", (radius + ear) * 2, "width")
    centre_z = s.derived("shaft_height", t * 0.5 + radius, "height")
    base = part.plate(length=base_len, width=base_w, thickness=t, label="base_plate").named("base")
    body = base
    if s.chance(0.6):
        body = part.fillet(target=base, edges=base.edges("|Z"), radius=s.param("base_corner_radius", 2, 6, "radius"),
                           label="corner_round").named("rounded_base")
    if s.chance(0.5):
        body = part.chamfer(target=body, edges=body.edges(">Z"), distance=s.param("base_chamfer", 0.5, 1.5, "offset", 0.1),
                            label="edge_chamfer").named("chamfered_base")
    housing = part.cylinder(radius=radius, height=housing_len, axis="X", origin=(0 - housing_len / 2, 0, centre_z),
                            label=s.choice(["round_boss_body", "cylindrical_stock"]), role="primary_feature").named("housing")
    body = part.join(target=body, tool=housing, label="merged_feature").named("housing_on_base")
    rib_t = s.param("rib_thickness", 3, 7, "thickness")
    rib_len = s.param("rib_length", 6, 14, "length")
    end_ribs = s.chance(0.5)
    web = [(0 - radius - rib_len, t * 0.5), (radius + rib_len, t * 0.5), (radius * 0.7, centre_z), (0 - radius * 0.7, centre_z)]
    planes = [0 - housing_len / 2 + rib_t / 2, housing_len / 2 - rib_t / 2] if end_ribs else [0]
    for i, x in enumerate(planes):
        plane = part.workplane(plane="YZ", offset=x).named(f"rib_plane_{i + 1}")
        sketch = part.sketch_polyline(plane=plane, points=web, label="polyline_profile").named(f"rib_profile_{i + 1}")
        body = part.rib(target=body, sketch=sketch, thickness=rib_t,
                        label=s.choice(["gusset_web", "stiffening_rib"])).named(f"rib_{i + 1}")
    pad_h = s.param("grease_pad_height", 2, 5, "height")
    pad_plane = part.workplane(plane="XY", offset=t * 0.5 + radius * 2 + pad_h).named("grease_pad_plane")
    pad_outline = part.sketch_circle(plane=pad_plane, radius=s.param("grease_pad_radius", 5, 8, "radius")).named("grease_pad_outline")
    pad = part.extrude(sketch=pad_outline, distance=pad_h + radius * 0.4, direction="reverse",
                       label="extruded_solid").named("grease_pad")
    body = part.join(target=body, tool=pad, label="joined_body").named("with_pad")
    seat_r = radius - wall
    shoulder = s.param("seat_shoulder", 2, 4.5, "offset")
    seat_side = s.choice([">X", "<X"])
    seat_depth = housing_len * s.choice([0.3, 0.35, 0.4])
    body = part.counterbore(target=body, face=housing.faces(seat_side), diameter=(seat_r - shoulder) * 2,
                            cbore_diameter=seat_r * 2, cbore_depth=seat_depth, label="counterbored_hole",
                            role="primary_feature").named("bearing_seat")
    if s.chance(0.5):
        body = part.counterbore(target=body, face=housing.faces("<X" if seat_side == ">X" else ">X"),
                                diameter=(seat_r - shoulder) * 1.8, cbore_diameter=seat_r * 2, cbore_depth=seat_depth,
                                label="counterbored_hole").named("second_seat")
    grease_d, grease_pitch = thread_param(s, "grease_port", 4, 6)
    body = part.threaded_hole(target=body, face=pad.top_face(), diameter=grease_d, pitch=grease_pitch,
                              depth=pad_h + wall + shoulder + (seat_r - shoulder) * 0.3).named("grease_port")
    slot_w = s.param("slot_width", 5, 8, "width")
    y = radius + ear / 2
    spots: list[Point2]
    if end_ribs:
        spots = [(0, 0 - y), (0, y)]
    else:
        spots = [(base_len * 0.3, 0 - y), (0 - base_len * 0.3, y)] if s.chance(0.5) else [
            (base_len * 0.3, 0 - y), (0 - base_len * 0.3, 0 - y), (0 - base_len * 0.3, y), (base_len * 0.3, y)]
    for i, spot in enumerate(spots):
        body = part.slot_cut(target=body, face=base.top_face(), length=ear - slot_w - 6, width=slot_w, position=spot,
                             angle=90, label="adjustment_slot").named(f"slot_{i + 1}")


@template("hydraulic_manifold", level=4, category="manifold")
def hydraulic_manifold(s: Sampler, part) -> None:
    """A hydraulic manifold: crossed galleries, ported faces, a valve cavity pocket and mounting counterbores."""
    length = s.param("length", 90, 150, "length")
    width = s.param("width", 60, 95, "width")
    height = s.param("height", 40, 75, "height")
    block = part.box(length=length, width=width, height=height, label="mounting_block").named("block")
    body = part.chamfer(target=block, edges=block.edges(s.choice(["|Z", ">Z", "|X", "|Y"])),
                        distance=s.param("edge_chamfer", 0.8, 3, "offset", 0.1), label="edge_chamfer").named("edge_break")
    main_d = s.param("main_gallery_diameter", 9, 14, "diameter")
    cross_d = s.param("cross_gallery_diameter", 5, 7.5, "diameter")
    main_in = s.choice(["<X", ">X"])
    body = part.counterbore(target=body, face=block.faces(main_in), diameter=main_d,
                            cbore_diameter=main_d + s.param("main_seat_step", 4, 8, "clearance"),
                            cbore_depth=s.param("main_seat_depth", 2, 6, "depth"), role="primary_feature").named("main_gallery")
    end_d, end_pitch = thread_param(s, "main_plug", 4, 6)
    body = part.threaded_hole(target=body, face=block.faces(">X" if main_in == "<X" else "<X"), diameter=main_d + end_d,
                              pitch=end_pitch, depth=length * 0.12).named("main_plug_port")
    cross_x = length * 0.25
    cross_in = s.choice([">Y", "<Y"])
    sign = -1 if cross_in == ">Y" else 1
    body = part.counterbore(target=body, face=block.faces(cross_in), diameter=cross_d,
                            cbore_diameter=cross_d + s.param("cross_seat_step", 3, 6, "clearance"),
                            cbore_depth=s.param("cross_seat_depth", 2, 5, "depth"), position=(sign * cross_x, 0),
                            role="primary_feature").named("cross_gallery")
    plug_d, plug_pitch = thread_param(s, "cross_plug", 3, 5)
    body = part.threaded_hole(target=body, face=block.faces("<Y" if cross_in == ">Y" else ">Y"), diameter=cross_d + plug_d,
                              pitch=plug_pitch, depth=width * 0.15, position=(0 - sign * cross_x, 0)).named("cross_plug_port")
    pocket_len = s.param("cavity_length", 15, 30, "length")
    pocket_w = s.param("cavity_width", 14, 22, "width")
    pocket_depth = s.param("cavity_depth", 4, 10, "depth")
    body = part.pocket(target=body, face=block.top_face(), length=pocket_len, width=pocket_w, depth=pocket_depth,
                       corner_radius=s.param("cavity_corner_radius", 1, 5, "radius"), position=(0 - length / 4, 0),
                       label=s.choice(["recess", "rect_pocket"])).named("valve_cavity")
    valve_d, valve_pitch = thread_param(s, "valve_port", 4, 6)
    body = part.threaded_hole(target=body, face=block.top_face(), diameter=valve_d, pitch=valve_pitch,
                              depth=height / 2 + main_d * 0.25, position=(0 - length / 4, 0)).named("valve_port")
    gauge_d, gauge_pitch = thread_param(s, "gauge_port", 4, 6)
    body = part.threaded_hole(target=body, face=block.top_face(), diameter=gauge_d, pitch=gauge_pitch,
                              depth=height / 2 + cross_d * 0.25, position=(cross_x, width * 0.25)).named("gauge_port")
    side_d = s.param("side_port_diameter", 4, 7, "diameter")
    side = s.choice(["<Y", ">Y"])
    body = part.counterbore(target=body, face=block.faces(side), diameter=side_d,
                            cbore_diameter=side_d + s.param("side_seat_step", 3, 6, "clearance"),
                            cbore_depth=s.param("side_seat_depth", 2, 5, "depth"), depth=width / 2,
                            position=(0, 0)).named("side_port")
    margin = s.param("mount_margin", 8, 11, "offset")
    mount_d = s.param("mount_hole_diameter", 4.5, 7, "diameter")
    if s.chance(0.5):
        part.hole_grid(target=body, face=block.top_face(), diameter=mount_d, columns=2, rows=2,
                       column_spacing=length - margin * 2, row_spacing=width - margin * 2, label="bolt_grid").named("mount_holes")
    else:
        for i, (sx, sy) in enumerate([(-1, -1), (1, -1), (1, 1), (-1, 1)]):
            body = part.counterbore(target=body, face=block.top_face(), diameter=mount_d, cbore_diameter=mount_d * 1.6,
                                    cbore_depth=height * 0.12,
                                    position=(sx * (length / 2 - margin), sy * (width / 2 - margin))).named(f"mount_cbore_{i + 1}")


@template("lofted_duct_adapter", level=4, category="duct")
def lofted_duct_adapter(s: Sampler, part) -> None:
    """A rectangle-to-round lofted duct adapter (thin-walled or bored through) with a bolted flange at each end."""
    thin = s.chance(0.7)
    a = s.param("inlet_length", 40, 90, "length")
    b = s.param("inlet_width", 30, 60, "width") if thin else s.param("inlet_width", 34, 60, "width")
    r = s.param("outlet_radius", 12, 24, "radius") if thin else s.param("outlet_radius", 12, 15, "radius")
    h = s.param("duct_length", 50, 110, "length")
    wall = s.param("wall", 1.5, 3, "wall")
    low = part.workplane(plane="XY", offset=0).named("inlet_plane")
    high = part.workplane(plane="XY", offset=h).named("outlet_plane")
    rounded = not thin and s.chance(0.5)
    if rounded:
        inlet = part.sketch_rounded_rectangle(plane=low, width=a, height=b, corner_radius=b * 0.15).named("inlet_section")
    else:
        inlet = part.sketch_rectangle(plane=low, width=a, height=b).named("inlet_section")
    outlet = part.sketch_circle(plane=high, radius=r).named("outlet_section")
    ruled = s.chance(0.3)
    envelope = part.loft(sections=[inlet, outlet], ruled=ruled,
                         label=s.choice(["lofted_transition", "lofted_body"])).named("envelope")
    if thin:
        inner_in = part.sketch_rectangle(plane=low, width=a - wall * 2, height=b - wall * 2).named("passage_inlet")
        inner_out = part.sketch_circle(plane=high, radius=r - wall).named("passage_outlet")
        passage = part.loft(sections=[inner_in, inner_out], ruled=ruled, label="lofted_body",
                            role="construction").named("passage")
        duct = part.cut_solid(target=envelope, tool=passage, label="cut_body").named("duct")
        opening_l, opening_w, lip_r = a - wall * 3, b - wall * 3, r - wall * 1.5
    else:
        bore = part.sketch_circle(plane=low, radius=r - wall).named("passage_outline")
        duct = part.profile_cut(target=envelope, sketch=bore, label="profile_cutout").named("duct")
        opening_l, opening_w, lip_r = (r - wall) * 2, (r - wall) * 2, r - wall
    f1 = s.param("inlet_flange_width", 10, 18, "width")
    t1 = s.param("inlet_flange_thickness", 3, 7, "thickness")
    flange1 = part.plate(length=a + f1 * 2, width=b + f1 * 2, thickness=t1, origin=(0, 0, 0 - t1),
                         label="mounting_plate", role="secondary_feature").named("inlet_flange")
    plate1 = flange1
    if s.chance(0.5):
        flange1 = part.fillet(target=flange1, edges=flange1.edges("|Z"), radius=s.param("flange_corner_radius", 2, 6, "radius"),
                              label="corner_round").named("rounded_inlet_flange")
    hole_d = s.param("inlet_hole_diameter", 4, 6.5, "diameter")
    columns = s.choice([2, 3])
    flange1 = part.hole_grid(target=flange1, face=plate1.bottom_face(), diameter=hole_d, columns=columns, rows=2,
                             column_spacing=(a + f1) / (columns - 1), row_spacing=b + f1, label="bolt_grid").named("inlet_holes")
    under = part.sketch_on_face(face=plate1.bottom_face()).named("inlet_flange_face")
    if thin:
        opening = part.sketch_rectangle(plane=under, width=opening_l, height=opening_w).named("inlet_opening")
    else:
        opening = part.sketch_circle(plane=under, radius=lip_r).named("inlet_opening")
    flange1 = part.face_extrude_cut(target=flange1, sketch=opening, label="face_cutout").named("inlet_bore")
    f2 = s.param("outlet_flange_width", 8, 14, "width")
    t2 = s.param("outlet_flange_thickness", 3, 7, "thickness")
    flange2 = part.tube(outer_radius=r + f2, inner_radius=lip_r, height=t2, origin=(0, 0, h),
                        label="sleeve_body", role="secondary_feature").named("outlet_flange")
    ring = flange2
    flange2 = part.bolt_circle(target=flange2, face=ring.top_face(), diameter=s.param("outlet_hole_diameter", 3.5, 5.5, "diameter"),
                               count=s.integer(4, 8), radius=r + f2 / 2, start_angle=s.choice([0, 22.5, 45]),
                               label="flange_bolt_holes").named("outlet_holes")
    flanges = part.join(target=flange1, tool=flange2, label="merged_feature", role="construction").named("flange_pair")
    part.join(target=duct, tool=flanges, label=s.choice(["joined_body", "merged_feature"])).named("adapter")
