"""Bracket-like families of levels 2-4 in the FllumaOne dialect: gussets, motor, U, Z and mirrored
brackets, hinge leaves, clamp bars and mounting rails.

Calls follow the dialect (``name=`` first, ``semantic_type=`` last, no arithmetic inside a call):
every dependent dimension is a declared parameter with an expression of the others, and ranges
are chosen so that any combination inside them keeps walls, webs and margins positive.

Geometry (the conventions of :mod:`cadforge.cad.ops_feature`): plates and boxes are centred in
X/Y on z = 0; a face feature's positions are coordinates of CadQuery's projected-origin
workplane on its face: global X/Y on a top face, (X, -Y) on a bottom face, and on a side face
x along Z x normal (``-Y`` on ``left_face``, ``+Y`` on ``right_face``, ``+X`` on ``front_face``,
``-X`` on ``back_face``) with y = global Z. A face feature always targets a face of the
current body, so every step builds on the one before.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from cadforge.templates import Sampler, template
from cadforge.templates.placement import CORNERS, Coord, corner_points, scaled, signed

Step = Callable[[Any], Any]
"""One feature of a family's reorderable tail: current body handle -> new body handle."""


@template("gusset_plate", level=2, category="bracket")
def gusset_plate(s: Sampler, part: Any) -> None:
    """A triangular gusset plate (optionally with clipped tips) drilled along both legs."""
    a = s.param("leg_a", 60, 140, "leg_length")
    b = s.param("leg_b", 60, 140, "leg_length")
    t = s.param("thickness", 3, 10, "thickness")
    ha = s.derived("half_leg_a", a * 0.5, "half_length")
    hb = s.derived("half_leg_b", b * 0.5, "half_length")
    if s.chance(0.6):  # the right-angle corner sits at (-ha, -hb)
        tip_y = s.derived("tip_a_y", s.param("tip_flat_a", 4, 10, "tip_flat") - b * 0.5, "tip_offset")
        tip_x = s.derived("tip_b_x", s.param("tip_flat_b", 4, 10, "tip_flat") - a * 0.5, "tip_offset")
        points = [[-ha, -hb], [ha, -hb], [ha, tip_y], [tip_x, hb], [-ha, hb]]
    else:
        points = [[-ha, -hb], [ha, -hb], [-ha, hb]]
    profile = part.sketch_polygon(name="gusset_profile", points=points, closed=True,
                                  semantic_type=s.choice(["gusset_profile", "plate_profile"]))
    body = part.extrude(name="gusset", profile=profile, height=t, semantic_type=s.choice(["extruded_plate", "gusset_plate"]))
    dress = s.choice(["none", "chamfer", "fillet"])
    if dress == "chamfer":
        body = part.chamfer(name="dressed", target=body.vertical_edges(),
                            distance=s.param("corner_chamfer", 0.5, 2, "chamfer_distance", 0.1), semantic_type="edge_chamfer")
    elif dress == "fillet":
        body = part.fillet(name="dressed", target=body.vertical_edges(),
                           radius=s.param("corner_radius", 0.8, 1.8, "corner_radius", 0.1), semantic_type="corner_fillet")
    inset = s.param("hole_inset", 6, 10, "hole_inset")
    hole_r = s.param("hole_radius", 1.75, 3.25, "hole_radius", 0.05)
    count = s.integer(2, 3)
    factors = [-0.2, 0.05] if count == 2 else [-0.22, -0.05, 0.12]  # along each leg, from the plate's centre
    row_a_y = s.derived("leg_a_hole_y", b * 0.5 - inset, "hole_offset")
    row_b_x = s.derived("leg_b_hole_x", a * 0.5 - inset, "hole_offset")
    rows = [("leg_a_holes", [[scaled(s, f"leg_a_hole_x{i + 1}", a, k, "hole_offset"), -row_a_y] for i, k in enumerate(factors)]),
            ("leg_b_holes", [[-row_b_x, scaled(s, f"leg_b_hole_y{i + 1}", b, k, "hole_offset")] for i, k in enumerate(factors)])]
    if s.chance(0.5):
        rows.reverse()
    for name, positions in rows:
        body = part.hole_pattern(name=name, target=body.top_face(), radius=hole_r, depth="through", positions=positions,
                                 semantic_type=s.choice(["mounting_hole", "mounting_hole", "bolt_hole_pattern"]))
    if s.chance(0.5):
        part.hole(name="lightening_hole", target=body.top_face(), diameter=s.param("lightening_diameter", 8, 13, "hole_diameter"),
                  position=[scaled(s, "lightening_x", a, -0.1, "hole_offset"), scaled(s, "lightening_y", b, -0.1, "hole_offset")],
                  semantic_type="lightening_hole")


def _motor_pilot_and_bolts(s: Sampler, part: Any, body: Any, face: str, centre_z: Coord | None, spacing: Any) -> Any:
    """The motor's pilot cut and its four counterbored bolts, on ``face`` ('top_face' or 'back_face')."""
    pilot = part.sketch_circle(name="pilot_profile", radius=s.param("pilot_radius", 8, 13, "pilot_radius"),
                               semantic_type="pilot_profile")
    t = s.params["thickness"]
    offset = {"offset": [0, centre_z]} if centre_z is not None else {}
    body = part.profile_cut_on_face(name="pilot", target=getattr(body, face)(), profile=pilot, depth=t, **offset,
                                    semantic_type=s.choice(["pilot_bore", "service_opening"]))
    screw_d = s.param("screw_diameter", 3, 5.5, "screw_diameter")
    cbore_d = s.param("cbore_diameter", 6.5, 9, "cbore_diameter")
    cbore_depth = s.param("cbore_depth", 1.5, 3, "cbore_depth", 0.1)
    half = s.derived("motor_bolt_offset", spacing * 0.5, "bolt_offset")
    if centre_z is None:
        points = corner_points(half, half)
    else:  # on the upright's back face: x is -X, y is Z
        upper = s.derived("motor_bolt_upper_z", t + s.params["plate_width"] * 0.5 + spacing * 0.5, "bolt_height")
        lower = s.derived("motor_bolt_lower_z", t + s.params["plate_width"] * 0.5 - spacing * 0.5, "bolt_height")
        points = [[signed(half, sx), upper if sy > 0 else lower] for sx, sy in CORNERS]
    for i, position in enumerate(points):
        body = part.counterbore(name=f"motor_screw_{i + 1}", target=getattr(body, face)(), diameter=screw_d,
                                cbore_diameter=cbore_d, cbore_depth=cbore_depth, position=position,
                                semantic_type="counterbored_hole")
    return body


@template("motor_bracket", level=3, category="bracket")
def motor_bracket(s: Sampler, part: Any) -> None:
    """A stepper-motor mount: a flat plate or an angle bracket with a pilot cutout and counterbored bolt square."""
    spacing = s.param("bolt_spacing", 28, 48, "bolt_spacing")
    t = s.param("thickness", 4, 10, "thickness")
    angle = s.chance(0.65)
    gussets = angle and s.chance(0.45)
    edge = s.param("edge_margin", 10 if gussets else 7, 14, "edge_margin")
    size = s.derived("plate_width", spacing + edge * 2, "overall_width")
    if angle:
        _motor_angle(s, part, size, spacing, t, gussets)
    else:
        _motor_flat(s, part, size, spacing, t)


def _motor_angle(s: Sampler, part: Any, size: Any, spacing: Any, t: Any, gussets: bool) -> None:
    depth = s.param("foot_depth", 30, 70, "foot_depth")
    foot = part.plate(name="foot", width=size, height=depth, thickness=t, semantic_type="base_plate")
    upright_y = s.derived("upright_offset_y", (depth - t) * 0.5, "upright_offset")
    outline = part.sketch_on_face(name="upright_outline", target=foot.top_face(), profile="rectangle", width=size, height=t,
                                  center=[0, upright_y], semantic_type="upright_sketch")
    body = part.extrude_on_face(name="upright", target=foot.top_face(), sketch=outline, height=size, operation="join",
                                semantic_type=s.choice(["raised_upright", "mounting_wall"]))
    if s.chance(0.6):
        body = part.fillet(name="bends", target=body.x_edges(), radius=s.param("bend_radius", 0.5, 1.8, "bend_radius", 0.1),
                           semantic_type=s.choice(["bend_fillet", "edge_fillet"]))
    centre_z = s.derived("motor_center_z", t + size * 0.5, "motor_center_height")
    body = _motor_pilot_and_bolts(s, part, body, "back_face", centre_z, spacing)
    margin = s.param("foot_hole_margin", 11 if gussets else 6, 14, "edge_margin")
    if gussets:
        rib_t = s.param("gusset_thickness", 2.5, 4.5, "gusset_thickness", 0.1)
        g = s.param("gusset_size", 10, 20, "gusset_size")
        plane_x = s.derived("gusset_plane_x", size * 0.5 - rib_t * 0.5, "gusset_offset")
        back = s.derived("gusset_back_y", depth * 0.5 - t, "gusset_offset")
        toe = s.derived("gusset_toe_y", depth * 0.5 - t - g, "gusset_offset")
        top = s.derived("gusset_top_z", t + g, "gusset_height")
        for i, sx in enumerate((1, -1)):
            wp = part.workplane(name=f"gusset_plane_{i + 1}", plane="YZ", offset=signed(plane_x, sx), semantic_type="gusset_plane")
            web = part.sketch_polygon(name=f"gusset_profile_{i + 1}", plane=wp, points=[[back, t], [toe, t], [back, top]],
                                      closed=True, semantic_type="gusset_profile")
            body = part.rib(name=f"gusset_{i + 1}", target=body, sketch=web, thickness=rib_t,
                            semantic_type=s.choice(["gusset_web", "stiffening_rib"]))
    x = s.derived("foot_hole_x", size * 0.5 - margin, "hole_offset")
    y = s.derived("foot_hole_y", t * 0.5, "hole_offset")  # the middle of the foot's free length (bottom face: y is -Y)
    if s.chance(0.5):
        slot_len = s.param("slot_length", 4, 10, "slot_length")
        slot_w = s.param("mount_hole_diameter", 4, 6, "slot_width")
        for i, sx in enumerate((1, -1)):
            body = part.slot_cut(name=f"foot_slot_{i + 1}", target=body.bottom_face(), length=slot_len, width=slot_w,
                                 position=[signed(x, sx), y], semantic_type="adjustment_slot")
    else:
        hole_d = s.param("mount_hole_diameter", 4, 6, "hole_diameter")
        for i, sx in enumerate((1, -1)):
            body = part.hole(name=f"foot_hole_{i + 1}", target=body.bottom_face(), diameter=hole_d, position=[signed(x, sx), y],
                             semantic_type="mounting_hole")


def _motor_flat(s: Sampler, part: Any, size: Any, spacing: Any, t: Any) -> None:
    ear = s.param("ear_length", 12, 20, "ear_length")
    length = s.derived("plate_length", size + ear * 2, "overall_length")
    body = part.plate(name="plate", width=length, height=size, thickness=t, semantic_type=s.choice(["mounting_plate", "base_plate"]))
    if s.chance(0.6):
        body = part.fillet(name="rounded", target=body.vertical_edges(), radius=s.param("corner_radius", 2, 6, "corner_radius"),
                           semantic_type="corner_fillet")
    body = _motor_pilot_and_bolts(s, part, body, "top_face", None, spacing)
    x = s.derived("ear_hole_x", size * 0.5 + ear * 0.5, "hole_offset")
    y = scaled(s, "ear_hole_y", size, 0.25, "hole_offset")
    if s.chance(0.5):
        slot_len = s.param("slot_length", 4, 12, "slot_length")
        slot_w = s.param("mount_hole_diameter", 4, 6, "slot_width")
        points = corner_points(x, y) if s.chance(0.5) else corner_points(x, y, [(1, 1), (-1, -1)])
        for k, position in enumerate(points):
            body = part.slot_cut(name=f"ear_slot_{k + 1}", target=body.top_face(), length=slot_len, width=slot_w,
                                 position=position, semantic_type="adjustment_slot")
    else:
        part.hole_pattern(name="ear_holes", target=body.top_face(), radius=s.param("mount_hole_radius", 2, 3, "hole_radius", 0.1),
                          depth="through", positions=corner_points(x, y), semantic_type="mounting_hole")


@template("u_bracket", level=3, category="bracket")
def u_bracket(s: Sampler, part: Any) -> None:
    """A U channel or hat-section bracket with a cross pin hole through both arms and base holes."""
    w = s.param("outer_width", 34, 80, "overall_width")
    h = s.param("arm_height", 30, 70, "arm_height")
    t = s.param("thickness", 3, 8, "thickness")
    depth = s.param("depth", 30, 80, "channel_depth")
    hat = s.chance(0.4)
    hw = s.derived("half_width", w * 0.5, "half_width")
    iw = s.derived("inner_half_width", w * 0.5 - t, "inner_half_width")
    if hat:
        f = s.param("flange_width", 12, 25, "flange_width")
        fo = s.derived("flange_outer_x", w * 0.5 + f, "flange_offset")
        fz = s.derived("flange_bottom_z", h - t, "flange_height")
        points: list[list[Coord]] = [[-hw, 0], [hw, 0], [hw, fz], [fo, fz], [fo, h], [iw, h], [iw, t], [-iw, t], [-iw, h], [-fo, h],
                                     [-fo, fz], [-hw, fz]]
    else:
        points = [[-hw, 0], [hw, 0], [hw, h], [iw, h], [iw, t], [-iw, t], [-iw, h], [-hw, h]]
    profile = part.sketch_polygon(name="channel_profile", plane="XZ", points=points, closed=True,
                                  semantic_type=s.choice(["channel_profile", "hat_profile" if hat else "u_profile"]))
    body = part.extrude(name="channel", profile=profile, height=depth, direction="both",
                        semantic_type=s.choice(["extruded_channel", "extruded_profile_body"]))
    if s.chance(0.6):
        body = part.fillet(name="bends", target=body.y_edges(), radius=s.param("bend_radius", 0.4, 1.4, "bend_radius", 0.1),
                           semantic_type=s.choice(["bend_fillet", "edge_fillet"]))
    # the cross pin: mid-arm on a U; on a hat, half way up the arms (below the flanges)
    pin_z = s.derived("pin_z", h * 0.5 if hat else (h + t) * 0.5, "pin_height")
    steps = [_u_cross_pins(s, part, s.param("pin_diameter", 5, 9 if hat else 14, "pin_diameter"), pin_z, depth),
             _u_base_features(s, part, iw, depth, t)]
    if hat:
        flange_r = s.param("flange_hole_radius", 1.75, 3.5, "hole_radius", 0.05)
        fx = s.derived("flange_hole_x", (w + f) * 0.5, "hole_offset")
        fy = scaled(s, "flange_hole_y", depth, 0.25, "hole_offset")
        flange_points = corner_points(fx, fy) if s.chance(0.5) else corner_points(fx, fy, [(1, 1), (-1, -1)])
        steps.append(lambda b: part.hole_pattern(name="flange_holes", target=b.top_face(), radius=flange_r, depth="through",
                                                 positions=flange_points, semantic_type="mounting_hole"))
    if s.chance(0.5):
        steps.reverse()
    for step in steps:
        body = step(body)


def _u_cross_pins(s: Sampler, part: Any, cross_d: Any, pin_z: Any, depth: Any) -> Step:
    """One cross pin hole at mid depth, or a pair, through both arms (left face: x is -Y, y is Z)."""
    if s.chance(0.5):
        return lambda b: part.hole(name="cross_hole", target=b.left_face(), diameter=cross_d, position=[0, pin_z],
                                   semantic_type=s.choice(["pin_bore", "through_hole"]))
    pin_y = scaled(s, "pin_offset_y", depth, 0.25, "pin_offset")

    def cross_holes(b: Any) -> Any:
        for i, sy in enumerate((1, -1)):
            b = part.hole(name=f"cross_hole_{i + 1}", target=b.left_face(), diameter=cross_d, position=[signed(pin_y, sy), pin_z],
                          semantic_type="pin_bore")
        return b

    return cross_holes


def _u_base_features(s: Sampler, part: Any, iw: Any, depth: Any, t: Any) -> Step:
    """The base's fixing, from below (bottom face: y is -Y): a slot, a 2 x 2 hole grid, a diagonal pair or counterbores."""
    base = s.choice(["slot", "grid", "grid", "counterbored"])
    corners = CORNERS if s.chance(0.5) else [(1, 1), (-1, -1)]
    if base == "slot":
        slot_len = s.param("base_slot_length", 6, 16, "slot_length")
        slot_w = s.param("base_slot_width", 4, 8, "slot_width")
        return lambda b: part.slot_cut(name="base_slot", target=b.bottom_face(), length=slot_len, width=slot_w,
                                       semantic_type="adjustment_slot")
    base_d = s.param("base_hole_diameter", 4, 8, "hole_diameter")
    if base == "grid" and corners == CORNERS:  # the columns an inner half width apart
        rows = s.derived("base_row_spacing", depth * 0.5, "hole_spacing")
        return lambda b: part.hole_grid(name="base_holes", target=b.bottom_face(), diameter=base_d, columns=2, rows=2,
                                        column_spacing=iw, row_spacing=rows, semantic_type="hole_grid")
    # half way out to the inner wall
    points = corner_points(scaled(s, "base_hole_x", iw, 0.5, "hole_offset"), scaled(s, "base_hole_y", depth, 0.25, "hole_offset"),
                           corners)
    if base == "grid":
        def pair(b: Any) -> Any:
            for i, position in enumerate(points):
                b = part.hole(name=f"base_hole_{i + 1}", target=b.bottom_face(), diameter=base_d, position=position,
                              semantic_type="mounting_hole")
            return b

        return pair
    cb_d = s.derived("base_cbore_diameter", base_d + s.param("base_cbore_extra", 2.5, 4, "cbore_extra", 0.1), "cbore_diameter")
    cb_depth = s.derived("base_cbore_depth", t * 0.4, "cbore_depth")

    def counterbores(b: Any) -> Any:
        for i, position in enumerate(points):
            b = part.counterbore(name=f"base_screw_{i + 1}", target=b.bottom_face(), diameter=base_d, cbore_diameter=cb_d,
                                 cbore_depth=cb_depth, position=position, semantic_type="counterbored_hole")
        return b

    return counterbores


@template("hinge_leaf", level=3, category="hinge")
def hinge_leaf(s: Sampler, part: Any) -> None:
    """A butt-hinge leaf: a plate with knuckles, clearance notches, a pin bore and countersunk holes."""
    knuckles = s.integer(2, 3)
    kl = s.param("knuckle_length", 10, 22, "knuckle_length")
    gap = s.param("knuckle_gap", 0.3, 1.0, "knuckle_clearance", 0.05)
    rk = s.param("knuckle_radius", 3.5, 7, "knuckle_radius", 0.1)
    wall = s.param("knuckle_wall", 1.2, 2.2, "knuckle_wall", 0.1)
    width = s.param("leaf_width", 22, 45, "leaf_width")
    t = s.param("thickness", 2.5, 5, "thickness", 0.1)
    length = s.derived("leaf_length", kl * (2 * knuckles - 1) + gap * (2 * knuckles - 2), "overall_length")
    leaf = part.plate(name="leaf", width=length, height=width, thickness=t, semantic_type=s.choice(["base_plate", "hinge_leaf"]))
    body = leaf
    if s.chance(0.5):
        body = part.chamfer(name="free_edge", target=leaf.front_edges(),
                            distance=s.param("edge_chamfer", 0.3, 0.8, "chamfer_distance", 0.05),
                            semantic_type="edge_chamfer")
    half_t = s.derived("half_thickness", t * 0.5, "half_thickness")
    axis_y = s.derived("knuckle_axis_y", width * 0.5, "knuckle_axis_offset")
    notch = part.box(name="notch_tool", length=s.derived("notch_length", kl + gap, "notch_length"),
                     width=s.derived("notch_width", rk * 2 + gap, "notch_width"), height=s.derived("notch_height", t * 2, "notch_height"),
                     semantic_type="clearance_tool")
    notch_y = s.derived("notch_offset_y", (width - gap) * 0.5, "notch_offset")
    if knuckles == 2:  # one notch, in the middle
        notch = part.translate(name="notch_place", target=notch, offset=[0, notch_y, half_t], semantic_type="placement")
    else:  # two notches, mirrored about the middle knuckle
        notch_x = s.derived("notch_offset_x", kl + gap, "notch_offset")
        notch = part.translate(name="notch_place", target=notch, offset=[notch_x, notch_y, half_t], semantic_type="placement")
        notch = part.mirror(name="notch_pair", target=notch, axis="X", plane=None, semantic_type="mirrored_tool")
    body = part.boolean_cut(name="notched", target=body, tool=notch, semantic_type="clearance_cut")
    knuckle = part.cylinder(name="knuckle", radius=rk, height=kl, axis="X",
                            semantic_type=s.choice(["knuckle_body", "cylindrical_body"]))
    knuckle = part.translate(name="knuckle_place", target=knuckle,
                             offset=[-s.derived("half_length", length * 0.5, "half_length"), axis_y, half_t], semantic_type="placement")
    if knuckles == 2:
        knuckle = part.mirror(name="knuckle_pair", target=knuckle, axis="X", plane=None, semantic_type="mirrored_knuckle")
    else:
        knuckle = part.linear_pattern(name="knuckle_row", target=knuckle, count=knuckles,
                                      step=[s.derived("knuckle_pitch", kl * 2 + gap * 2, "knuckle_pitch"), 0, 0],
                                      semantic_type=s.choice(["knuckle_array", "linear_array"]))
    body = part.boolean_join(name="knuckles", target=body, tool=knuckle, semantic_type="joined_knuckles")
    pin_d = s.derived("pin_diameter", rk * 2 - wall * 2, "pin_diameter")
    hole_d = s.param("screw_diameter", 2.5, 4.2, "screw_diameter", 0.1)
    csk_d = s.derived("csk_diameter", hole_d * 2, "countersink_diameter")
    y = s.derived("screw_offset_y", (rk + gap) * 0.5, "hole_offset")
    xs: list[Coord]
    if knuckles == 2 or s.chance(0.4):
        x = scaled(s, "screw_offset_x", length, 0.25, "hole_offset")
        xs = [-x, x]
    else:
        x = scaled(s, "screw_offset_x", length, 1 / 3, "hole_offset")
        xs = [-x, 0, x]
    # the pin bore runs along the knuckle axis; on the left face x is -Y and y is Z
    steps: list[Step] = [lambda b: part.hole(name="pin_bore", target=b.left_face(), diameter=pin_d, position=[-axis_y, half_t],
                                             semantic_type=s.choice(["pin_bore", "through_hole"]))]
    for i, x in enumerate(xs):
        def screw(b: Any, x: Coord = x, i: int = i) -> Any:
            return part.countersink(name=f"screw_{i + 1}", target=b.top_face(), diameter=hole_d, csk_diameter=csk_d,
                                    position=[x, -y], semantic_type="countersunk_hole")

        steps.append(screw)
    if s.chance(0.5):
        steps = steps[1:] + steps[:1]
    for step in steps:
        body = step(body)


@template("clamp_bar", level=3, category="clamp")
def clamp_bar(s: Sampler, part: Any) -> None:
    """A split shaft-clamp bar: a block with a bore, a slit to one end and tapped clamp screws across it."""
    bore_d = s.param("bore_diameter", 8, 25, "bore_diameter")
    jaw = s.param("jaw_wall", 5, 12, "jaw_wall")
    zone = s.param("screw_zone", 14, 30, "screw_zone")
    double = s.chance(0.4)
    height = s.param("height", 28 if double else 16, 45 if double else 40, "overall_height")
    width = s.derived("width", bore_d + jaw * 2, "overall_width")
    length = s.derived("length", bore_d + jaw * 2 + zone, "overall_length")
    body = part.plate(name="block", width=length, height=width, thickness=height,
                      semantic_type=s.choice(["clamp_block", "base_block", "mounting_block"]))
    if s.chance(0.5):
        edges = body.vertical_edges() if s.chance(0.5) else body.top_edges()
        body = part.chamfer(name="bevelled", target=edges, distance=s.param("edge_chamfer", 0.5, 2, "chamfer_distance", 0.1),
                            semantic_type="edge_chamfer")
    bore_x = s.derived("bore_offset_x", zone * 0.5, "bore_offset")
    body = part.hole(name="bore", target=body.top_face(), diameter=bore_d, position=[-bore_x, 0], semantic_type="shaft_bore")
    if s.chance(0.5):
        body = part.chamfer(name="bore_lead_in", target=body.circular_edges(),
                            distance=s.param("bore_chamfer", 0.4, 1.2, "chamfer_distance", 0.1), semantic_type="lead_in_chamfer")
    # the slit runs from the bore's centre out through the +X end
    end_x = s.derived("slit_end_x", length * 0.5 + jaw, "slit_offset")
    hs = s.derived("slit_half_width", s.param("slit_width", 1, 2.5, "slit_width", 0.1) * 0.5, "slit_offset")
    slit = part.sketch_polygon(name="slit_profile", points=[[-bore_x, -hs], [end_x, -hs], [end_x, hs], [-bore_x, hs]], closed=True,
                               semantic_type="slit_profile")
    body = part.profile_cut_on_face(name="slit", target=body.top_face(), profile=slit, depth=height,
                                    semantic_type=s.choice(["clamp_slit", "profile_cut"]))
    screw_d = s.param("screw_diameter", 3, 6, "thread_major_diameter")
    pitch = s.derived("thread_pitch", screw_d * 0.1667, "thread_pitch")
    x = s.derived("screw_offset_x", bore_d * 0.5 + jaw, "screw_offset")
    # one screw at mid height, or a pair a quarter from the top and the bottom (on the side faces y is Z)
    zs = [scaled(s, "screw_z_upper", height, 0.75, "screw_height"), scaled(s, "screw_z_lower", height, 0.25, "screw_height")] \
        if double else [scaled(s, "screw_z", height, 0.5, "screw_height")]
    half_w = s.derived("thread_depth", width * 0.5, "thread_depth")
    counterbored = s.chance(0.6)
    clear_d = s.derived("clearance_diameter", screw_d + s.param("screw_clearance", 0.3, 0.8, "clearance", 0.05), "clearance_diameter")
    if counterbored:
        cb_d = s.derived("cbore_diameter", screw_d * 1.8, "cbore_diameter")
        cb_depth = s.param("cbore_depth", 2, 5, "cbore_depth", 0.1)
    for i, z in enumerate(zs):
        # the thread in the front half (front face: x is +X), the clearance from the back (x is -X)
        body = part.threaded_hole_on_face(name=f"clamp_thread_{i + 1}", target=body.front_face(), major_diameter=screw_d,
                                          pitch=pitch, depth=half_w, offset=[x, z], semantic_type="threaded_hole")
        if counterbored:
            body = part.counterbore(name=f"screw_head_{i + 1}", target=body.back_face(), diameter=clear_d, cbore_diameter=cb_d,
                                    cbore_depth=cb_depth, depth=half_w, position=[-x, z], semantic_type="counterbored_hole")
        else:
            body = part.hole(name=f"screw_clearance_{i + 1}", target=body.back_face(), diameter=clear_d, depth=half_w,
                             position=[-x, z], semantic_type="clearance_hole")
    if s.chance(0.6):
        end_d = s.param("end_thread_diameter", 3, 5, "thread_major_diameter")
        part.threaded_hole_on_face(name="end_thread", target=body.left_face(), major_diameter=end_d,
                                   pitch=s.derived("end_thread_pitch", end_d * 0.1667, "thread_pitch"),
                                   depth=s.derived("end_thread_depth", jaw * 0.7, "thread_depth"),
                                   offset=[0, s.derived("end_thread_z", height * 0.5, "thread_height")], semantic_type="threaded_hole")


@template("mounting_rail", level=3, category="rail")
def mounting_rail(s: Sampler, part: Any) -> None:
    """A long mounting rail, drawn from its corner datum: a row of holes with lightening pockets milled between them."""
    count = s.integer(3, 5)
    length = s.param("length", 160, 360, "overall_length")
    width = s.param("width", 24, 50, "overall_width")
    t = s.param("thickness", 5, 12, "thickness")
    end = s.param("end_margin", 10, 20, "end_margin")
    hole_r = s.param("hole_radius", 2, 3.5, "hole_radius", 0.1)
    centre_x = s.derived("rail_center_x", length * 0.5, "half_length")
    centre_y = s.derived("rail_center_y", width * 0.5, "half_width")  # the row's centreline
    outline = part.sketch_rectangle(name="rail_outline", width=length, height=width, center=[centre_x, centre_y],
                                    semantic_type="rail_profile")
    body = part.extrude(name="rail", profile=outline, height=t, semantic_type=s.choice(["base_rail", "extruded_plate"]))
    if s.chance(0.6):
        body = part.fillet(name="rounded", target=body.vertical_edges(), radius=s.param("corner_radius", 2, 6, "corner_radius"),
                           semantic_type="corner_fillet")
    if s.chance(0.4):
        body = part.chamfer(name="edge_break", target=body.top_outer_edges(),
                            distance=s.param("edge_chamfer", 0.3, 1, "chamfer_distance", 0.05), semantic_type="outer_chamfer")
    pitch = s.derived("hole_pitch", (length - end * 2) / (count - 1), "hole_spacing")
    xs = [end] + [s.derived(f"hole_x{i + 1}", end + (pitch * i if i > 1 else pitch), "hole_offset") for i in range(1, count)]

    def holes(b: Any) -> Any:
        return part.hole_pattern(name="holes", target=b.top_face(), radius=hole_r, depth="through",
                                 positions=[[x, centre_y] for x in xs],
                                 semantic_type=s.choice(["mounting_hole", "mounting_hole", "bolt_hole_pattern"]))

    holes_first = s.chance(0.5)
    if holes_first:
        body = holes(body)
    web = s.param("web", 3, 5, "web_thickness", 0.1)
    rim = s.param("rim", 3, 6, "rim_width", 0.1)
    floor = s.param("floor", 1.5, 3, "floor_thickness", 0.1)
    corner = {"corner_radius": s.param("pocket_corner_radius", 0.5, 2.5, "corner_radius", 0.1)} if s.chance(0.7) else {}
    pocket_length = s.derived("pocket_length", pitch - hole_r * 2 - web * 2, "pocket_length")
    pocket_width = s.derived("pocket_width", width - rim * 2, "pocket_width")
    pocket_depth = s.derived("pocket_depth", t - floor, "pocket_depth")
    semantic = s.choice(["lightening_pocket", "pocket"])
    for i in range(count - 1):
        x = s.derived(f"pocket_x{i + 1}", end + pitch * (i + 0.5), "pocket_offset")
        body = part.rectangular_pocket(name=f"pocket_{i + 1}", target=body.top_face(), length=pocket_length, width=pocket_width,
                                       depth=pocket_depth, **corner, position=[x, centre_y], semantic_type=semantic)
    if not holes_first:
        holes(body)


@template("z_bracket_gusseted", level=4, category="bracket")
def z_bracket_gusseted(s: Sampler, part: Any) -> None:
    """A Z-section offset bracket with rib gussets in both inside corners, slotted foot and drilled top flange."""
    per_corner = s.integer(1, 2)
    web_hole = per_corner == 2 and s.chance(0.6)
    a = s.param("bottom_flange", 50, 90, "foot_length")
    b = s.param("top_flange", 36, 70, "flange_length")
    h = s.param("height", 40, 80, "overall_height")
    t = s.param("thickness", 3, 8, "thickness")
    depth = s.param("depth", 40 if web_hole else 30, 80, "bracket_depth")
    g = s.param("gusset_size", 12, 22, "gusset_size")
    # the Z in the XZ plane: the web centred on x = 0, the foot to -X on z = 0, the top flange to +X
    ht = s.derived("half_thickness", t * 0.5, "half_thickness")
    foot_x = s.derived("foot_end_x", a + t * 0.5, "foot_offset")
    flange_x = s.derived("flange_end_x", b + t * 0.5, "flange_offset")
    inner_z = s.derived("flange_inner_z", h - t, "flange_height")
    points = [[-foot_x, 0], [ht, 0], [ht, inner_z], [flange_x, inner_z], [flange_x, h], [-ht, h], [-ht, t], [-foot_x, t]]
    profile = part.sketch_polygon(name="z_profile", plane="XZ", points=points, closed=True,
                                  semantic_type=s.choice(["z_profile", "extrude_profile"]))
    body = part.extrude(name="z_section", profile=profile, height=depth, direction="both",
                        semantic_type=s.choice(["extruded_profile_body", "z_section_body"]))
    dress = s.choice(["fillet", "fillet", "chamfer", "none"])
    if dress == "fillet":
        body = part.fillet(name="bends", target=body.y_edges(), radius=s.param("bend_radius", 0.4, 1.2, "bend_radius", 0.1),
                           semantic_type="bend_fillet")
    elif dress == "chamfer":
        body = part.chamfer(name="end_bevel", target=body.left_edges() if s.chance(0.5) else body.right_edges(),
                            distance=s.param("end_chamfer", 0.3, 1.2, "chamfer_distance", 0.1), semantic_type="edge_chamfer")
    gussets = _z_gussets(s, part, per_corner, web_hole, depth, h, t, g)
    steps = gussets + _z_foot_slots(s, part, body, a, g, t, depth)
    hole_r = s.param("hole_radius", 2, 3.5, "hole_radius", 0.1)
    hole_x = s.derived("flange_hole_x", (b + g + t) * 0.5, "hole_offset")  # midway between the gusset toe and the flange's end
    if s.chance(0.5):
        hy = scaled(s, "flange_hole_y", depth, 0.25, "hole_offset")
        ys: list[Coord] = [hy, -hy]
    else:
        hy = scaled(s, "flange_hole_y", depth, 0.3, "hole_offset")
        ys = [hy, 0, -hy]
    steps.append(lambda bd: part.hole_pattern(name="flange_holes", target=bd.top_face(), radius=hole_r, depth="through",
                                              positions=[[hole_x, y] for y in ys], semantic_type="mounting_hole"))
    if web_hole:
        web_d = s.param("web_hole_diameter", 5, 12, "hole_diameter")
        web_z = s.derived("web_hole_z", h * 0.5, "hole_height")
        steps.append(lambda bd: part.hole(name="web_hole", target=bd.left_face(), diameter=web_d, position=[0, web_z],
                                          semantic_type=s.choice(["through_hole", "cable_hole"])))
    if s.choice(["as_built", "cuts_first"]) == "cuts_first":
        steps = steps[len(gussets):] + steps[:len(gussets)]
    for step in steps:
        body = step(body)


def _z_gussets(s: Sampler, part: Any, per_corner: int, web_hole: bool, depth: Any, h: Any, t: Any, g: Any) -> list[Step]:
    """Rib gussets in the Z's two inside corners: one per corner on the middle plane, or two inset from the ends."""
    rib_t = s.param("gusset_thickness", 2, 5, "gusset_thickness", 0.1)
    ht, inner_z = s.params["half_thickness"], s.params["flange_inner_z"]
    toe_x = s.derived("gusset_toe_x", g + t * 0.5, "gusset_toe")
    foot_top = s.derived("gusset_foot_top_z", t + g, "gusset_height")
    flange_low = s.derived("gusset_flange_low_z", h - t - g, "gusset_height")
    corners: list[list[list[Coord]]] = [[[-ht, t], [-toe_x, t], [-ht, foot_top]], [[ht, inner_z], [toe_x, inner_z], [ht, flange_low]]]
    planes: list[Any]
    if per_corner == 1:
        planes = ["XZ"]
    else:  # the XZ normal is -Y: offset o lies at y = -o
        plane_y = s.derived("gusset_plane_y", depth * 0.5 - s.param("gusset_inset", 5, 8 if web_hole else 12, "gusset_inset"),
                            "gusset_offset")
        planes = [plane_y, -plane_y]
    steps: list[Step] = []
    for pts in corners:
        for plane in planes:
            k = len(steps) + 1

            def gusset(bd: Any, plane: Any = plane, pts: list[list[Coord]] = pts, k: int = k) -> Any:
                wp = plane if isinstance(plane, str) else \
                    part.workplane(name=f"gusset_plane_{k}", plane="XZ", offset=plane, semantic_type="gusset_plane")
                web = part.sketch_polygon(name=f"gusset_profile_{k}", plane=wp, points=pts, closed=True,
                                          semantic_type="gusset_profile")
                return part.rib(name=f"gusset_{k}", target=bd, sketch=web, thickness=rib_t,
                                semantic_type=s.choice(["gusset_web", "stiffening_rib"]))

            steps.append(gusset)
    return steps


def _z_foot_slots(s: Sampler, part: Any, body: Any, a: Any, g: Any, t: Any, depth: Any) -> list[Step]:
    """One or two adjustment slots in the foot, midway between its end and the gusset toe (sketched or slot_cut)."""
    slot_len = s.param("slot_length", 4, 10, "slot_length")
    slot_w = s.param("slot_width", 4, 7, "slot_width")
    slot_x = s.derived("foot_slot_x", (a + g + t) * 0.5, "slot_offset")
    slot_ys: list[Coord] = [0]
    if s.chance(0.6):
        slot_y = scaled(s, "foot_slot_y", depth, 0.25, "slot_offset")
        slot_ys = [slot_y, -slot_y]
    foot_plane = part.workplane_on_face(name="foot_plane", target=body.bottom_face(), semantic_type="slot_workplane") \
        if s.chance(0.5) else None
    steps: list[Step] = []
    for i, y in enumerate(slot_ys):
        if foot_plane is not None:
            def slot(bd: Any, y: Coord = y, i: int = i) -> Any:
                sk = part.sketch_slot(name=f"slot_profile_{i + 1}", plane=foot_plane, length=slot_len, width=slot_w, center=[-slot_x, y],
                                      semantic_type="slot_profile")
                return part.extrude_on_face(name=f"foot_slot_{i + 1}", target=bd.bottom_face(), sketch=sk, operation="cut",
                                            semantic_type="face_recess")
        else:
            def slot(bd: Any, y: Coord = y, i: int = i) -> Any:
                return part.slot_cut(name=f"foot_slot_{i + 1}", target=bd.bottom_face(), length=slot_len, width=slot_w,
                                     position=[-slot_x, y], semantic_type="adjustment_slot")
        steps.append(slot)
    return steps
