"""Starter families of levels 3 and 4: flanges, brackets, enclosures and pipe brackets."""

from __future__ import annotations

from cadforge.templates import Sampler, template


@template("circular_flange", level=3, category="flange")
def circular_flange(s: Sampler, part) -> None:
    """A round flange with a hub, a bore and a bolt circle."""
    radius = s.param("flange_radius", 30, 80, "radius")
    thickness = s.param("flange_thickness", 5, 14, "thickness")
    hub_d = s.param("hub_diameter", 24, 44, "diameter")
    hub_h = s.param("hub_height", 6, 24, "height")
    bore_d = s.param("bore_diameter", 8, 18, "diameter")
    bolt_d = s.param("bolt_diameter", 4, 9, "diameter")
    bolt_inset = s.param("bolt_inset", 8, 14, "offset")
    disc = part.cylinder(radius=radius, height=thickness, label="round_boss_body").named("disc")
    order_hub_first = s.chance(0.5)
    body = disc
    if order_hub_first:
        body = part.boss(target=body, face=disc.top_face(), diameter=hub_d, height=hub_h, label="standoff_boss").named("hub")
    bolts = part.bolt_circle(target=body, face=disc.top_face(), diameter=bolt_d, count=s.integer(3, 8),
                             radius=radius - bolt_inset, start_angle=s.choice([0, 15, 30, 45]),
                             label="flange_bolt_holes").named("bolt_holes")
    body = bolts
    if not order_hub_first:
        body = part.boss(target=body, face=disc.top_face(), diameter=hub_d, height=hub_h, label="standoff_boss").named("hub")
    body = part.hole(target=body, face=disc.bottom_face(), diameter=bore_d, label="bore").named("bore")
    if s.chance(0.6):
        part.chamfer(target=body, edges=body.edges("%CIRCLE"), distance=s.param("edge_chamfer", 0.4, 1.2, "offset", 0.1))


@template("l_bracket", level=3, category="bracket")
def l_bracket(s: Sampler, part) -> None:
    """An L-shaped angle bracket with holes in both legs and an optional gusset."""
    leg_a = s.param("base_length", 40, 100, "length")
    leg_b = s.param("upright_height", 30, 90, "height")
    width = s.param("width", 30, 80, "width")
    t = s.param("thickness", 4, 10, "thickness")
    hole_d = s.param("hole_diameter", 4, 8, "diameter")
    profile = part.sketch_polyline(plane="XZ", points=[(0, 0), (leg_a, 0), (leg_a, t), (t, t), (t, leg_b), (0, leg_b)],
                                   label="irregular_profile").named("profile")
    body = part.extrude(sketch=profile, distance=width, direction="both", label="extruded_profile_body").named("angle")
    angle = body
    if s.chance(0.5):
        body = part.fillet(target=body, edges=body.edges("|Y"), radius=s.param("bend_radius", 0.5, 1.8, "radius", 0.1),
                           label="blend_fillet").named("bend")
    if s.chance(0.5):
        web = part.sketch_polyline(plane="XZ", points=[(t, t), (leg_a * 0.6, t), (t, leg_b * 0.6)], label="polyline_profile")
        body = part.rib(target=body, sketch=web, thickness=t, label="gusset_web").named("gusset")
    count = s.integer(1, 3)
    base_holes = dict(target=body, face=angle.bottom_face(), diameter=hole_d, position=((leg_a + t) / 2, 0))
    if count == 1:
        body = part.hole(**base_holes, label="mounting_hole").named("base_holes")
    else:
        body = part.hole_pattern(**base_holes, count=count, spacing=width / (count + 1), angle=90).named("base_holes")
    part.hole_pattern(target=body, face=angle.faces("<X"), diameter=hole_d, count=2, spacing=width / 2,
                      position=(0, (leg_b + t) / 2 - leg_b / 2)).named("upright_holes")


@template("shelled_enclosure", level=4, category="enclosure")
def shelled_enclosure(s: Sampler, part) -> None:
    """A shelled box enclosure with rounded corners, bosses, vents and a side cutout."""
    length = s.param("length", 60, 140, "length")
    width = s.param("width", 40, 100, "width")
    height = s.param("height", 20, 60, "height")
    wall = s.param("wall", 1.5, 4, "wall")
    corner = s.param("corner_radius", 4, 10, "radius")
    box = part.box(length=length, width=width, height=height, label="base_block").named("housing")
    rounded = part.fillet(target=box, edges=box.edges("|Z"), radius=corner, label="corner_round").named("rounded")
    shelled = part.shell(target=rounded, faces=rounded.bottom_face(), thickness=wall,
                         label="hollowed_enclosure").named("shell")
    body = shelled
    boss_d = s.param("boss_diameter", 6, 10, "diameter")
    boss_h = s.param("boss_height", 2, 6, "height")
    inset = s.param("boss_inset", 12, 18, "offset")
    for i, (sx, sy) in enumerate([(1, 1), (-1, 1), (-1, -1), (1, -1)][: s.choice([2, 4])]):
        body = part.boss(target=body, face=shelled.top_face(), diameter=boss_d, height=boss_h,
                         position=(sx * (length / 2 - inset), sy * (width / 2 - inset))).named(f"boss_{i + 1}")
    if s.chance(0.7):
        vent_d = s.param("vent_diameter", 2, 4, "diameter")
        body = part.hole_grid(target=body, face=shelled.top_face(), diameter=vent_d, columns=s.integer(3, 6), rows=s.integer(2, 3),
                              column_spacing=vent_d * 2, row_spacing=vent_d * 2, label="hole_grid").named("vents")
    wp = part.sketch_on_face(face=shelled.front_face()).named("front_plane")
    cut_w = s.param("port_width", 8, 20, "width")
    cut_h = s.param("port_height", 4, 8, "height")
    port = part.sketch_rounded_rectangle(plane=wp, width=cut_w, height=cut_h, corner_radius=cut_h / 4,
                                         center=(0, -height / 2 + wall + cut_h)).named("port_profile")
    body = part.face_extrude_cut(target=body, sketch=port, depth=wall * 2, label="service_opening").named("port")
    if s.chance(0.5):
        part.chamfer(target=body, edges=body.edges("<Z"), distance=wall / 3, label="edge_chamfer")


@template("pipe_bracket", level=4, category="bracket")
def pipe_bracket(s: Sampler, part) -> None:
    """A base plate carrying a bent swept pipe, with mounting holes and rounded corners."""
    length = s.param("plate_length", 60, 120, "length")
    width = s.param("plate_width", 40, 80, "width")
    t = s.param("plate_thickness", 5, 10, "thickness")
    pipe_r = s.param("pipe_radius", 5, 10, "radius")
    bore = s.param("pipe_wall", 1.5, 3, "wall")
    rise = s.param("rise", 40, 80, "height")
    reach = s.param("reach", 40, 80, "length")
    bend = s.param("bend_radius", 12, 20, "radius")
    hole_d = s.param("hole_diameter", 4, 8, "diameter")
    plate = part.plate(length=length, width=width, thickness=t).named("base_plate")
    body = part.fillet(target=plate, edges=plate.edges("|Z"), radius=s.param("corner_radius", 3, 8, "radius"),
                       label="corner_round").named("rounded")
    plane = part.workplane(plane="XZ", offset=0).named("pipe_plane")
    path = part.path_bend(plane=plane, length_a=rise, length_b=reach, bend_radius=bend).named("pipe_path")
    pipe = part.sweep_tube(path=path, radius=pipe_r, inner_radius=pipe_r - bore, label="pipe_run").named("pipe")
    body = part.join(target=body, tool=pipe).named("assembly")
    holes = s.choice(["grid", "row"])
    margin = s.param("edge_margin", 8, 12, "offset")
    if holes == "grid":
        part.hole_grid(target=body, face=plate.bottom_face(), diameter=hole_d, columns=2, rows=2,
                       column_spacing=length - margin * 2, row_spacing=width - margin * 2, label="bolt_grid").named("mount_holes")
    else:
        part.hole_pattern(target=body, face=plate.bottom_face(), diameter=hole_d, count=2,
                          spacing=length - margin * 2).named("mount_holes")
