"""Level-4 shelled, ribbed, ported and lofted housings: enclosures, bearing housings, hydraulic manifolds, duct adapters.

Split from :mod:`cadforge.templates.families_housings_swept` (module size); registered right after it (module
name order). Dialect and geometry conventions as there: a ``plate`` stands on z = 0, a ``box`` is centred
on the origin (in Z too); on a side face a position's y is the global height; on a bottom face the
workplane's y runs along -Y.
"""

from __future__ import annotations

from cadforge.cad.handles import Handle
from cadforge.cad.part import Part
from cadforge.templates import Sampler, template
from cadforge.templates.families_housings_swept import corner_posts
from cadforge.templates.placement import Point2, corner_points, given, row_offsets, signed
from cadforge.templates.threads import thread_param


@template("shelled_enclosure_bossed", level=4, category="enclosure")
def shelled_enclosure_bossed(s: Sampler, part: Part) -> None:
    """A rounded shelled enclosure with feet, a row of internal standoffs, side vents and a cable port."""
    length = s.param("length", 80, 150, "overall_length")
    width = s.param("width", 50, 100, "overall_width")
    height = s.param("height", 30, 60, "overall_height")
    wall = s.param("wall", 1.8, 3.5, "wall_thickness")
    corner = s.param("corner_radius", 5, 12, "corner_radius")
    box = part.box(name="housing", length=length, width=width, height=height, semantic_type=s.choice(["enclosure_blank", "stock_block"]))
    rounded = part.fillet(name="rounded", target=box.edges("|Z"), radius=corner, semantic_type="corner_round")
    body = part.shell(name="shell", target=rounded, thickness=wall, faces=rounded.top_face(),
                      semantic_type=s.choice(["hollow_enclosure", "shelled_body"]))
    foot_d = s.param("foot_diameter", 8, 14, "foot_diameter")
    foot_h = s.param("foot_height", 2, 5, "foot_height")
    foot_inset = s.param("foot_inset", 10, 16, "foot_inset")
    feet = corner_posts(s, part, "foot", s.derived("foot_radius", foot_d / 2, "foot_radius"),
                        s.derived("foot_length", foot_h + wall / 2, "foot_height"),  # rooted in the floor
                        s.derived("foot_offset_x", length / 2 - foot_inset, "foot_offset"),
                        s.derived("foot_offset_y", width / 2 - foot_inset, "foot_offset"),
                        -s.derived("foot_drop", height / 2 + foot_h, "foot_offset"), s.chance(0.7),
                        s.choice(["mounting_foot", "standoff_boss"]))
    body = part.boolean_join(name="with_feet", target=body, tool=feet, semantic_type="joined_feet")
    body = _standoff_row(s, part, body, length, width, height, wall, corner)
    vent_r = s.param("vent_radius", 1, 2, "vent_radius", 0.05)
    vent_pitch = s.derived("vent_pitch", vent_r * 4, "vent_spacing")
    columns, rows = s.choice([4, 6]), s.choice([2, 2, 3])  # even counts keep the vents off the centre lines (no literal 0)
    xs = row_offsets(s, "vent_offset_x", vent_pitch, columns, "vent_offset")
    zs = row_offsets(s, "vent_offset_z", vent_pitch, rows, "vent_offset")  # about the side face's mid-height (z = 0)
    body = part.hole_pattern(name="vents", target=body.back_face() if s.chance(0.5) else body.front_face(), radius=vent_r,
                             depth=s.derived("vent_depth", wall * 2, "vent_depth"), positions=[[x, z] for z in zs for x in xs],
                             semantic_type=s.choice(["vent_hole", "vent_grid"]))
    port_face = body.right_face() if s.chance(0.5) else body.left_face()
    port_z = s.derived("port_height", wall + s.param("port_elevation", 8, 14, "port_elevation") - height / 2, "port_offset")
    if s.chance(0.5):
        port_d = s.param("port_diameter", 6, 14, "port_diameter")
        port = part.sketch_on_face(name="port_profile", target=port_face, profile="circle", width=port_d, height=port_d, center=[0, port_z],
                                   semantic_type="port_sketch")
    else:
        plane = part.workplane_on_face(name="port_plane", target=port_face, semantic_type="port_workplane")
        port_h = s.param("port_height_size", 5, 10, "port_height")
        port = part.sketch_rounded_rectangle(name="port_profile", plane=plane, width=s.param("port_width", 10, 24, "port_width"),
                                             height=port_h,
                                             corner_radius=s.derived("port_corner_radius", port_h * 0.3, "corner_radius"),
                                             center=[0, port_z],
                                             semantic_type="port_profile")
    body = part.extrude_on_face(name="cable_port", target=port_face, sketch=port, depth=s.derived("port_depth", wall * 2, "port_depth"),
                                operation="cut", semantic_type=s.choice(["service_opening", "cable_port"]))
    part.chamfer(name="rim_chamfer", target=body.edges(">Z"), distance=s.derived("rim_chamfer", wall * 0.3, "chamfer_distance"),
                 semantic_type="edge_chamfer")


def _standoff_row(s: Sampler, part: Part, body: Handle, length, width, height, wall, corner) -> Handle:
    """A row of round standoffs on the inside floor along one long wall (the first one maybe bored from below)."""
    standoff_d = s.param("standoff_diameter", 5, 9, "standoff_diameter")
    standoff_h = s.param("standoff_height", 4, 12, "standoff_height")
    count = s.integer(2, 4)
    pitch = s.derived("standoff_pitch", (length - wall * 2 - corner * 2 - standoff_d * 2) / (count - 1), "standoff_spacing")
    start_x = s.derived("standoff_start_x", pitch * ((count - 1) / 2), "standoff_offset")
    row_y = s.derived("standoff_row_y", width / 2 - wall - standoff_d * 1.5, "standoff_offset")
    post = part.cylinder(name="standoff", radius=s.derived("standoff_radius", standoff_d / 2, "standoff_radius"),
                         height=s.derived("standoff_length", standoff_h + wall / 2, "standoff_height"), semantic_type="standoff_post")
    post = part.translate(name="standoff_place", target=post,
                          offset=[-start_x, row_y, s.derived("standoff_root_z", wall / 2 - height / 2, "standoff_offset")],
                          semantic_type="standoff_placement")
    if count == 2:  # a pair: the post and its image across the YZ plane
        posts = part.mirror(name="standoffs", target=post, axis="X", semantic_type="standoff_pair")
    else:
        posts = part.linear_pattern(name="standoffs", target=post, count=count, step=[pitch, 0, 0], semantic_type="standoff_array")
    body = part.boolean_join(name="with_standoffs", target=body, tool=posts, semantic_type="joined_standoffs")
    if s.chance(0.5):  # the bottom face's workplane y runs along -Y
        body = part.hole(name="standoff_bore", target=body.bottom_face(),
                         diameter=s.derived("standoff_bore_diameter", standoff_d * 0.45, "hole_diameter"),
                         depth=s.derived("standoff_bore_depth", wall + standoff_h * 0.8, "hole_depth"), position=[-start_x, -row_y],
                         semantic_type="blind_hole")
    return body


@template("bearing_pillow_housing", level=4, category="housing")
def bearing_pillow_housing(s: Sampler, part: Part) -> None:
    """A bearing pillow housing: slotted base, ribbed cylindrical housing, bearing seats and a grease port.

    The shaft runs along Y. The housing (cylinder, ribs, grease pad) is seated and ported on its own,
    then joined to the base, whose ends reach farther out than the housing's.
    """
    base_len = s.param("base_length", 55, 95, "overall_length")
    ear = s.param("ear_width", 16, 26, "ear_width")
    radius = s.param("housing_radius", 16, 30, "housing_radius")
    t = s.param("base_thickness", 8, 16, "thickness")
    housing_len = s.param("housing_length", 30, 50, "housing_length")
    wall = s.param("housing_wall", 3.5, 6, "wall_thickness")
    base_w = s.derived("base_width", (radius + ear) * 2, "overall_width")
    centre_z = s.derived("shaft_height", t / 2 + radius, "shaft_height")
    base = part.plate(name="base", width=base_w, height=base_len, thickness=t, semantic_type="base_plate")
    if s.chance(0.6):
        base = part.fillet(name="rounded_base", target=base.edges("|Z"), radius=s.param("base_corner_radius", 2, 6, "corner_radius"),
                           semantic_type="corner_round")
    if s.chance(0.5):
        base = part.chamfer(name="chamfered_base", target=base.edges(">Z"),
                            distance=s.param("base_chamfer", 0.5, 1.5, "chamfer_distance", 0.1),
                            semantic_type="edge_chamfer")
    end_ribs = s.chance(0.5)
    base = _housing_slots(s, part, base, base_len, ear, radius, end_ribs)
    housing = part.cylinder(name="housing", radius=radius, height=housing_len, axis="Y",
                            semantic_type=s.choice(["housing_boss", "bearing_housing"]))
    housing = part.translate(name="housing_place", target=housing,
                             offset=[0, -s.derived("housing_start_y", housing_len / 2, "housing_offset"), centre_z],
                             semantic_type="housing_placement")
    housing = _housing_ribs(s, part, housing, radius, t, housing_len, centre_z, end_ribs)
    pad_h = s.param("grease_pad_height", 2, 5, "pad_height")
    pad_plane = part.workplane(name="grease_pad_plane", plane="XY",
                               offset=s.derived("grease_pad_top", t / 2 + radius * 2 + pad_h, "pad_offset"),
                               semantic_type="pad_plane")
    pad_outline = part.sketch_circle(name="grease_pad_outline", plane=pad_plane, radius=s.param("grease_pad_radius", 5, 8, "pad_radius"),
                                     semantic_type="pad_profile")
    pad = part.extrude(name="grease_pad", profile=pad_outline, height=s.derived("grease_pad_length", pad_h + radius * 0.4, "pad_height"),
                       direction="reverse", semantic_type="grease_pad")
    housing = part.boolean_join(name="housing_with_pad", target=housing, tool=pad, semantic_type="joined_pad")
    seat_r = s.derived("seat_radius", radius - wall, "seat_radius")
    shoulder = s.param("seat_shoulder", 2, 4.5, "seat_shoulder")
    seat_back = s.chance(0.5)
    seat_depth = s.derived("seat_depth", housing_len * s.choice([0.3, 0.35, 0.4]), "counterbore_depth")
    seat_d = s.derived("seat_diameter", seat_r * 2, "counterbore_diameter")
    axis: Point2 = [0, centre_z]
    housing = part.counterbore(name="bearing_seat", target=housing.back_face() if seat_back else housing.front_face(),
                               diameter=s.derived("shaft_bore_diameter", (seat_r - shoulder) * 2, "bore_diameter"), cbore_diameter=seat_d,
                               cbore_depth=seat_depth, position=axis, semantic_type="bearing_seat")
    if s.chance(0.5):
        housing = part.counterbore(name="second_seat", target=housing.front_face() if seat_back else housing.back_face(),
                                   diameter=s.derived("second_bore_diameter", (seat_r - shoulder) * 1.8, "bore_diameter"),
                                   cbore_diameter=seat_d,
                                   cbore_depth=seat_depth, position=axis, semantic_type="bearing_seat")
    grease_d, grease_pitch = thread_param(s, "grease_port", 4, 6)
    housing = part.threaded_hole_on_face(name="grease_port", target=housing.top_face(), major_diameter=grease_d, pitch=grease_pitch,
                                         depth=s.derived("grease_port_depth", pad_h + wall + shoulder + (seat_r - shoulder) * 0.3,
                                                         "thread_depth"),
                                         semantic_type="lubrication_port")
    part.boolean_join(name="housing_on_base", target=base, tool=housing, semantic_type="joined_housing")


def _housing_ribs(s: Sampler, part: Part, housing: Handle, radius, t, housing_len, centre_z, end_ribs: bool) -> Handle:
    """Trapezoid webs in XZ planes (at both ends of the housing, or one in the middle) reaching down into the base."""
    rib_t = s.param("rib_thickness", 3, 7, "rib_thickness")
    foot = s.derived("rib_half_span", radius + s.param("rib_length", 6, 14, "rib_length"), "rib_half_span")
    shoulder = s.derived("rib_top_half_width", radius * 0.7, "rib_half_span")
    root = s.derived("rib_root_z", t / 2, "rib_height")
    web: list[Point2] = [[-foot, root], [foot, root], [shoulder, centre_z], [-shoulder, centre_z]]
    planes: list = ["XZ"]
    if end_ribs:
        y = s.derived("rib_offset_y", housing_len / 2 - rib_t / 2, "rib_offset")
        planes = [part.workplane(name=f"rib_plane_{i + 1}", plane="XZ", offset=signed(y, sy), semantic_type="rib_plane")
                  for i, sy in enumerate((-1, 1))]
    for i, plane in enumerate(planes):
        sketch = part.sketch_polygon(name=f"rib_profile_{i + 1}", plane=plane, points=web, closed=True, semantic_type="rib_profile")
        housing = part.rib(name=f"rib_{i + 1}", target=housing, sketch=sketch, thickness=rib_t,
                           semantic_type=s.choice(["gusset_web", "stiffening_rib"]))
    return housing


def _housing_slots(s: Sampler, part: Part, base: Handle, base_len, ear, radius, end_ribs: bool) -> Handle:
    """Slots across the base's ears (along X): one on each side, or two (a diagonal pair or all four corners)."""
    slot_w = s.param("slot_width", 5, 8, "slot_width")
    slot_len = s.derived("slot_length", ear - slot_w - 6, "slot_length")
    x = s.derived("slot_offset_x", radius + ear / 2, "slot_offset")
    if end_ribs:
        spots: list[Point2] = [[-x, 0], [x, 0]]
    else:
        y = s.derived("slot_offset_y", base_len * 0.3, "slot_offset")
        spots = corner_points(x, y, [(-1, 1), (1, -1)] if s.chance(0.5) else [(-1, 1), (-1, -1), (1, -1), (1, 1)])
    for i, spot in enumerate(spots):
        base = part.slot_cut(name=f"slot_{i + 1}", target=base.top_face(), length=slot_len, width=slot_w, position=spot,
                             semantic_type="adjustment_slot")
    return base


@template("hydraulic_manifold", level=4, category="manifold")
def hydraulic_manifold(s: Sampler, part: Part) -> None:
    """A hydraulic manifold: crossed galleries, ported faces, a valve cavity pocket and mounting counterbores."""
    length = s.param("length", 90, 150, "overall_length")
    width = s.param("width", 60, 95, "overall_width")
    height = s.param("height", 40, 75, "overall_height")
    body = part.box(name="block", length=length, width=width, height=height, semantic_type=s.choice(["manifold_body", "mounting_block"]))
    body = part.chamfer(name="edge_break", target=body.edges(s.choice(["|Z", ">Z", "|X", "|Y"])),
                        distance=s.param("edge_chamfer", 0.8, 3, "chamfer_distance", 0.1), semantic_type="edge_chamfer")
    main_d = s.param("main_gallery_diameter", 9, 14, "bore_diameter")
    cross_d = s.param("cross_gallery_diameter", 5, 7.5, "bore_diameter")
    main_left = s.chance(0.5)
    body = part.counterbore(name="main_gallery", target=body.left_face() if main_left else body.right_face(), diameter=main_d,
                            cbore_diameter=s.derived("main_seat_diameter", main_d + s.param("main_seat_step", 4, 8, "counterbore_step"),
                                                     "counterbore_diameter"),
                            cbore_depth=s.param("main_seat_depth", 2, 6, "counterbore_depth"), semantic_type="gallery_bore")
    end_d, end_pitch = thread_param(s, "main_plug", 4, 6)
    body = part.threaded_hole_on_face(name="main_plug_port", target=body.right_face() if main_left else body.left_face(),
                                      major_diameter=s.derived("main_port_diameter", main_d + end_d, "thread_major_diameter"),
                                      pitch=end_pitch,
                                      depth=s.derived("main_plug_depth", length * 0.12, "thread_depth"), semantic_type="plug_port")
    cross_x = s.derived("cross_gallery_x", length * 0.25, "port_offset")
    cross_back = s.chance(0.5)  # the back face's workplane x runs along -X, the front face's along +X
    body = part.counterbore(name="cross_gallery", target=body.back_face() if cross_back else body.front_face(), diameter=cross_d,
                            cbore_diameter=s.derived("cross_seat_diameter", cross_d + s.param("cross_seat_step", 3, 6, "counterbore_step"),
                                                     "counterbore_diameter"),
                            cbore_depth=s.param("cross_seat_depth", 2, 5, "counterbore_depth"),
                            position=[signed(cross_x, -1 if cross_back else 1), 0],
                            semantic_type="gallery_bore")
    plug_d, plug_pitch = thread_param(s, "cross_plug", 3, 5)
    body = part.threaded_hole_on_face(name="cross_plug_port", target=body.front_face() if cross_back else body.back_face(),
                                      major_diameter=s.derived("cross_port_diameter", cross_d + plug_d, "thread_major_diameter"),
                                      pitch=plug_pitch,
                                      depth=s.derived("cross_plug_depth", width * 0.15, "thread_depth"),
                                      offset=[signed(cross_x, 1 if cross_back else -1), 0], semantic_type="plug_port")
    body = _valve_and_gauge(s, part, body, length, width, height, main_d, cross_d, cross_x)
    side_d = s.param("side_port_diameter", 4, 7, "port_diameter")
    body = part.counterbore(name="side_port", target=body.front_face() if s.chance(0.5) else body.back_face(), diameter=side_d,
                            cbore_diameter=s.derived("side_seat_diameter", side_d + s.param("side_seat_step", 3, 6, "counterbore_step"),
                                                     "counterbore_diameter"),
                            cbore_depth=s.param("side_seat_depth", 2, 5, "counterbore_depth"),
                            depth=s.derived("side_port_depth", width / 2, "port_depth"),
                            semantic_type="side_port")
    margin = s.param("mount_margin", 8, 11, "edge_margin")
    spots = corner_points(s.derived("mount_offset_x", length / 2 - margin, "hole_offset"),
                          s.derived("mount_offset_y", width / 2 - margin, "hole_offset"), [(-1, -1), (1, -1), (1, 1), (-1, 1)])
    if s.chance(0.5):
        part.hole_pattern(name="mount_holes", target=body.top_face(), radius=s.param("mount_hole_radius", 2.25, 3.5, "hole_radius", 0.05),
                          depth="through", positions=spots, semantic_type="mounting_hole")
        return
    mount_d = s.param("mount_hole_diameter", 4.5, 7, "hole_diameter")
    cb_d = s.derived("mount_cbore_diameter", mount_d * 1.6, "counterbore_diameter")
    cb_depth = s.derived("mount_cbore_depth", height * 0.12, "counterbore_depth")
    for i, spot in enumerate(spots):
        body = part.counterbore(name=f"mount_cbore_{i + 1}", target=body.top_face(), diameter=mount_d, cbore_diameter=cb_d,
                                cbore_depth=cb_depth,
                                position=spot, semantic_type="counterbored_hole")


def _valve_and_gauge(s: Sampler, part: Part, body: Handle, length, width, height, main_d, cross_d, cross_x) -> Handle:
    """A valve cavity pocket with its threaded port on the top face, and a gauge port above the cross gallery."""
    valve_x = s.derived("valve_offset_x", length / 4, "port_offset")
    spot: Point2 = [-valve_x, 0]
    body = part.rectangular_pocket(name="valve_cavity", target=body.top_face(), length=s.param("cavity_length", 15, 30, "pocket_length"),
                                   width=s.param("cavity_width", 14, 22, "pocket_width"),
                                   depth=s.param("cavity_depth", 4, 10, "pocket_depth"),
                                   corner_radius=s.param("cavity_corner_radius", 1, 5, "corner_radius"), position=spot,
                                   semantic_type=s.choice(["valve_cavity", "pocket"]))
    valve_d, valve_pitch = thread_param(s, "valve_port", 4, 6)
    body = part.threaded_hole_on_face(name="valve_port", target=body.top_face(), major_diameter=valve_d, pitch=valve_pitch,
                                      depth=s.derived("valve_port_depth", height / 2 + main_d * 0.25, "thread_depth"), offset=spot,
                                      semantic_type="valve_port")
    gauge_d, gauge_pitch = thread_param(s, "gauge_port", 4, 6)
    return part.threaded_hole_on_face(name="gauge_port", target=body.top_face(), major_diameter=gauge_d, pitch=gauge_pitch,
                                      depth=s.derived("gauge_port_depth", height / 2 + cross_d * 0.25, "thread_depth"),
                                      offset=[cross_x, s.derived("gauge_offset_y", width / 4, "port_offset")], semantic_type="gauge_port")


@template("lofted_duct_adapter", level=4, category="duct")
def lofted_duct_adapter(s: Sampler, part: Part) -> None:
    """A rectangle-to-round lofted duct adapter (thin-walled or bored through) with a bolted flange at each end."""
    thin = s.chance(0.7)
    a = s.param("inlet_length", 40, 90, "inlet_length")
    b = s.param("inlet_width", 30, 60, "inlet_width") if thin else s.param("inlet_width", 34, 60, "inlet_width")
    r = s.param("outlet_radius", 12, 24, "outlet_radius") if thin else s.param("outlet_radius", 12, 15, "outlet_radius")
    h = s.param("duct_length", 50, 110, "duct_length")
    wall = s.param("wall", 1.5, 3, "wall_thickness")
    high = part.workplane(name="outlet_plane", plane="XY", offset=h, semantic_type="outlet_plane")
    if not thin and s.chance(0.5):
        inlet = part.sketch_rounded_rectangle(name="inlet_section", width=a, height=b,
                                              corner_radius=s.derived("inlet_corner_radius", b * 0.15, "corner_radius"),
                                              semantic_type="inlet_profile")
    else:
        inlet = part.sketch_rectangle(name="inlet_section", width=a, height=b, semantic_type="inlet_profile")
    outlet = part.sketch_circle(name="outlet_section", plane=high, radius=r, semantic_type="outlet_profile")
    ruled = given(ruled=True if s.chance(0.3) else None)
    duct = part.loft(name="envelope", profiles=[inlet, outlet], **ruled, semantic_type=s.choice(["lofted_transition", "duct_envelope"]))
    if thin:
        inner_in = part.sketch_rectangle(name="passage_inlet", width=s.derived("passage_length", a - wall * 2, "passage_length"),
                                         height=s.derived("passage_width", b - wall * 2, "passage_width"), semantic_type="passage_profile")
        inner_out = part.sketch_circle(name="passage_outlet", plane=high, radius=s.derived("passage_radius", r - wall, "passage_radius"),
                                       semantic_type="passage_profile")
        passage = part.loft(name="passage", profiles=[inner_in, inner_out], **ruled, semantic_type="passage_tool")
        duct = part.boolean_cut(name="duct", target=duct, tool=passage, semantic_type="hollow_duct")
    duct = part.boolean_join(name="with_inlet_flange", target=duct, tool=_inlet_flange(s, part, a, b, wall, thin),
                             semantic_type="joined_flange")
    duct = part.boolean_join(name="adapter", target=duct, tool=_outlet_flange(s, part, high, r, wall),
                             semantic_type=s.choice(["joined_body", "duct_adapter"]))
    if not thin:  # bored through envelope and flanges at once (a flange opening of the bore's size would meet it face to face)
        part.hole(name="duct_bore", target=duct.top_face(), diameter=s.derived("passage_diameter", (r - wall) * 2, "passage_diameter"),
                  semantic_type="duct_bore")


def _inlet_flange(s: Sampler, part: Part, a, b, wall, thin: bool) -> Handle:
    """The inlet flange under z = 0: a plate outline extruded downward and bolt holes; a thin duct's gets its opening."""
    f1 = s.param("inlet_flange_width", 10, 18, "flange_width")
    outline = part.sketch_rectangle(name="inlet_flange_outline", width=s.derived("inlet_flange_length", a + f1 * 2, "flange_length"),
                                    height=s.derived("inlet_flange_span", b + f1 * 2, "flange_width"), semantic_type="flange_profile")
    flange = part.extrude(name="inlet_flange", profile=outline, height=s.param("inlet_flange_thickness", 3, 7, "flange_thickness"),
                          direction="reverse", semantic_type="inlet_flange")
    if s.chance(0.5):
        flange = part.fillet(name="rounded_inlet_flange", target=flange.edges("|Z"),
                             radius=s.param("flange_corner_radius", 2, 6, "corner_radius"), semantic_type="corner_round")
    columns = s.choice([2, 3])
    xs = row_offsets(s, "inlet_hole_offset_x", s.derived("inlet_hole_pitch_x", (a + f1) / (columns - 1), "hole_spacing"), columns,
                     "hole_offset")
    y = s.derived("inlet_hole_offset_y", (b + f1) / 2, "hole_offset")
    flange = part.hole_pattern(name="inlet_holes", target=flange.bottom_face(),
                               radius=s.param("inlet_hole_radius", 2, 3.25, "hole_radius", 0.05),
                               depth="through", positions=[[x, sy] for sy in (-y, y) for x in xs], semantic_type="bolt_hole")
    if not thin:
        return flange
    opening = part.sketch_on_face(name="inlet_opening", target=flange.bottom_face(), profile="rectangle",
                                  width=s.derived("opening_length", a - wall * 3, "opening_length"),
                                  height=s.derived("opening_width", b - wall * 3, "opening_width"), semantic_type="opening_sketch")
    return part.extrude_on_face(name="inlet_bore", target=flange.bottom_face(), sketch=opening, operation="cut",
                                semantic_type="flange_opening")


def _outlet_flange(s: Sampler, part: Part, high: Handle, r, wall) -> Handle:
    """The outlet flange ring on the outlet plane, drilled on a bolt circle."""
    f2 = s.param("outlet_flange_width", 8, 14, "flange_width")
    lip = s.derived("outlet_lip_radius", r - wall * 1.5, "lip_radius")
    ring = part.sketch_annulus(name="outlet_flange_outline", plane=high,
                               outer_radius=s.derived("outlet_flange_radius", r + f2, "flange_radius"),
                               inner_radius=lip, semantic_type="flange_profile")
    flange = part.extrude(name="outlet_flange", profile=ring, height=s.param("outlet_flange_thickness", 3, 7, "flange_thickness"),
                          semantic_type="outlet_flange")
    start = s.choice([0, 22.5, 45])
    return part.bolt_circle(name="outlet_holes", target=flange.top_face(),
                            diameter=s.param("outlet_hole_diameter", 3.5, 5.5, "hole_diameter"),
                            count=s.integer(4, 8), radius=s.derived("outlet_bolt_radius", r + f2 / 2, "bolt_circle_radius"),
                            **given(start_angle=start or None), semantic_type="flange_bolt_holes")
