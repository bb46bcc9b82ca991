"""Families built on the dialect's composite bodies: the one-call mount plates and round stocks.

The real FllumaOne-100K programs build whole small parts with one call (``sensor_mount_plate``,
``bossed_plate``, ``ribbed_support_plate``, ``sweep_tube``, ``loft_adapter``...). These families
emit those calls, with every dimension a declared parameter, so a release uses the dialect's whole
vocabulary.
"""

from __future__ import annotations

from cadforge.cad.expressions import Name
from cadforge.templates import Sampler, template

PLATE_BODIES = ("sensor_mount_plate", "bossed_plate", "shelled_cover_plate", "ribbed_support_plate",
                "mirrored_lug_plate", "standoff_array_plate", "asymmetric_tab_profile_foot")
STOCK_BODIES = ("capsule", "clipped_offset_stock", "revolved_bushing") * 2 + ("loft_adapter", "sweep_tube")
"""The round stocks, the two whose count argument is a literal drawn half as often (parametric coverage)."""


def _corners(ox: Name, oy: Name) -> list[list[Name | object]]:
    """Four positions at (+/-ox, +/-oy), as the real programs list them."""
    return [[ox, oy], [-ox, oy], [-ox, -oy], [ox, -oy]]


def _plate_call(s: Sampler, part, body: str):
    width = s.param("width", 60, 140, "overall_width")
    height = s.param("height", 40, 100, "overall_height")
    thickness = s.param("thickness", 4, 10, "thickness")
    hole_radius = s.param("hole_radius", 1.5, 3.5, "hole_radius", 0.1)
    ox = s.derived("hole_offset_x", width * 0.36, "hole_offset")
    oy = s.derived("hole_offset_y", height * 0.32, "hole_offset")
    holes = _corners(ox, oy)
    plate = dict(width=width, height=height, thickness=thickness, hole_radius=hole_radius, hole_positions=holes)
    if body == "sensor_mount_plate":
        return part.sensor_mount_plate(name="sensor_mount", **plate, boss_radius=s.param("boss_radius", 6, 12, "boss_radius"),
                                       boss_height=s.param("boss_height", 3, 10, "boss_height"),
                                       chamfer_distance=s.param("chamfer_distance", 0.3, 1.0, "chamfer_distance", 0.1),
                                       boss_center=[0.0, 0.0], semantic_type="sensor_mount_plate")
    if body == "bossed_plate":
        return part.bossed_plate(name="bossed_base", width=width, height=height, thickness=thickness,
                                 boss_radius=s.param("boss_radius", 6, 12, "boss_radius"),
                                 boss_height=s.param("boss_height", 3, 12, "boss_height"), hole_radius=hole_radius,
                                 hole_positions=holes, boss_center=[0.0, 0.0], semantic_type="bossed_plate")
    if body == "shelled_cover_plate":
        wall = s.derived("shell_thickness", thickness * 0.3, "wall_thickness")
        return part.shelled_cover_plate(name="cover", **plate, shell_thickness=wall, shell_faces_to_remove=[4],
                                        semantic_type="cover_plate")
    if body == "ribbed_support_plate":
        return part.ribbed_support_plate(name="ribbed_base", **plate, rib_length=s.derived("rib_length", width * 0.6, "rib_length"),
                                         rib_width=s.param("rib_width", 2, 5, "rib_width"),
                                         rib_height=s.param("rib_height", 3, 10, "rib_height"),
                                         rib_offset_y=s.derived("rib_offset_y", height * 0.16, "rib_offset"),
                                         semantic_type="ribbed_support_plate")
    if body == "mirrored_lug_plate":
        lug_length = s.param("lug_length", 8, 20, "lug_length")
        return part.mirrored_lug_plate(name="lug_plate", **plate, lug_length=lug_length,
                                       lug_width=s.derived("lug_width", height * 0.4, "lug_width"),
                                       lug_height=s.param("lug_height", 10, 20, "lug_height"),
                                       lug_offset_x=s.derived("lug_offset_x", width * 0.5 + lug_length * 0.5, "lug_offset"),
                                       semantic_type="mirrored_lug_plate")
    if body == "standoff_array_plate":
        return part.standoff_array_plate(name="standoff_plate", width=width, height=height, thickness=thickness,
                                         hole_radius=hole_radius, positions=holes,
                                         standoff_radius=s.derived("standoff_radius", hole_radius * 2.2, "standoff_radius"),
                                         standoff_height=s.param("standoff_height", 4, 12, "standoff_height"),
                                         semantic_type="standoff_array")
    tab = s.choice([12, 18, 24])
    return part.asymmetric_tab_profile_foot(name="tab_foot", profile=f"tab_profile_{tab}", thickness=thickness,
                                            hole_radius=hole_radius, hole_positions=holes,
                                            pocket_length=s.derived("pocket_length", width * 0.3, "pocket_length"),
                                            pocket_width=s.derived("pocket_width", height * 0.3, "pocket_width"),
                                            pocket_height=s.derived("pocket_depth", thickness * 0.4, "pocket_depth"),
                                            semantic_type="asymmetric_tab_foot")


@template("composite_mount_plate", level=2, category="mount_plate")
def composite_mount_plate(s: Sampler, part) -> None:
    """A mounting plate made in one call of the dialect's composite bodies, its top outline sometimes broken."""
    body = _plate_call(s, part, s.choice(PLATE_BODIES))
    if s.chance(0.6):
        part.chamfer(name="outer_chamfer", target=body.top_outer_edges(),
                     distance=s.param("edge_break", 0.3, 1.0, "chamfer_distance", 0.1), semantic_type="outer_chamfer")


@template("composite_round_stock", level=1, category="round_stock")
def composite_round_stock(s: Sampler, part) -> None:
    """Round stock in one call: a capsule, a clipped offset ball, a loft adapter, a bushing or a jogged swept tube."""
    body = s.choice(STOCK_BODIES)
    if body == "capsule":
        part.capsule(name="capsule_stock", radius=s.param("radius", 4, 20, "primitive_radius"),
                     height=s.param("height", 50, 120, "primitive_height"), semantic_type="capsule_stock")
    elif body == "clipped_offset_stock":
        radius = s.param("sphere_radius", 10, 30, "primitive_radius")
        part.clipped_offset_stock(name="clipped_stock", sphere_radius=radius,
                                  clip_size=s.derived("clip_size", radius * s.param("clip_ratio", 1.3, 1.8, "ratio", 0.05), "clip_size"),
                                  offset_distance=s.param("offset_distance", 0.5, 2.0, "offset_distance", 0.1),
                                  semantic_type="clipped_offset_stock")
    elif body == "loft_adapter":
        lower = s.param("lower_radius", 10, 30, "lower_radius")
        part.loft_adapter(name="adapter", lower_radius=lower, upper_radius=s.derived("upper_radius", lower * s.param(
            "taper_ratio", 0.4, 0.8, "ratio", 0.05), "upper_radius"), height=s.param("height", 15, 60, "overall_height"),
            segments=s.choice([32, 48, 64]), semantic_type="loft_adapter")
    elif body == "revolved_bushing":
        inner = s.param("inner_radius", 4, 15, "inner_radius")
        part.revolved_bushing(name="bushing", inner_radius=inner,
                              outer_radius=s.derived("outer_radius", inner + s.param("wall", 2, 8, "wall_thickness"), "outer_radius"),
                              section_height=s.param("section_height", 6, 40, "section_height"), semantic_type="revolved_bushing")
    else:
        length = s.param("path_length", 60, 160, "path_length")
        mid = s.derived("path_mid_length", length * s.param("mid_ratio", 0.3, 0.7, "ratio", 0.05), "path_mid_length")
        part.sweep_tube(name="swept_tube", radius=s.param("radius", 2, 8, "tube_radius"), path_length=length,
                        path_mid_length=mid,
                        path_offset=s.param("path_offset", 10, 40, "path_offset"),
                        path_height=s.param("path_height", 5, 30, "path_height"),
                        profile_segments=s.choice([16, 24, 32]), semantic_type="swept_tube")
