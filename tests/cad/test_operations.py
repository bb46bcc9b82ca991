"""Every operation alone on a minimal part, built by the real kernel and validated."""

from __future__ import annotations

import pytest

from cadforge.cad.parameters import Parameters
from cadforge.cad.part import Part
from cadforge.cad.vocabulary import OPERATIONS, feature_labels


def _part(**values) -> tuple[Part, Parameters]:
    params = Parameters()
    for name, value in values.items():
        params.add(name, value, min=value * 0.5, max=value * 1.5, semantic_type="length")
    return Part("op_case", params=params), params


def _block(part, p):
    return part.box(length=p["a"], width=p["b"], height=p["c"])


BASE = dict(a=40.0, b=30.0, c=20.0, r=4.0, d=5.0, t=2.0)


def case_box(part, p):
    return _block(part, p)


def case_plate(part, p):
    return part.plate(length=p["a"], width=p["b"], thickness=p["t"])


def case_cylinder(part, p):
    return part.cylinder(radius=p["r"], height=p["c"], axis="X", origin=(p["d"], 0, 0))


def case_cone(part, p):
    return part.cone(bottom_radius=p["r"], top_radius=p["t"], height=p["c"])


def case_sphere(part, p):
    return part.sphere(radius=p["r"])


def case_torus(part, p):
    return part.torus(major_radius=p["c"], minor_radius=p["r"])


def case_wedge(part, p):
    return part.wedge(length=p["a"], width=p["b"], height=p["c"], top_length=p["c"] / 2)


def case_tube(part, p):
    return part.tube(outer_radius=p["d"], inner_radius=p["r"], height=p["c"])


def case_prism(part, p):
    return part.prism(sides=6, diameter=p["c"], height=p["a"])


def case_workplane(part, p):
    wp = part.workplane(plane="XY", offset=p["c"])
    return part.extrude(sketch=part.sketch_circle(plane=wp, radius=p["r"]), distance=p["t"])


def case_sketch_on_face(part, p):
    base = _block(part, p)
    wp = part.sketch_on_face(face=base.top_face())
    return part.face_extrude_add(target=base, sketch=part.sketch_rectangle(plane=wp, width=p["r"], height=p["d"]),
                                 distance=p["t"])


def case_sketch_rectangle(part, p):
    return part.extrude(sketch=part.sketch_rectangle(width=p["a"], height=p["b"], angle=15), distance=p["t"])


def case_sketch_rounded_rectangle(part, p):
    return part.extrude(sketch=part.sketch_rounded_rectangle(width=p["a"], height=p["b"], corner_radius=p["r"]),
                        distance=p["t"])


def case_sketch_circle(part, p):
    return part.extrude(sketch=part.sketch_circle(radius=p["r"], center=(p["d"], 0)), distance=p["t"],
                        direction="both")


def case_sketch_annulus(part, p):
    return part.extrude(sketch=part.sketch_annulus(outer_radius=p["d"], inner_radius=p["r"]), distance=p["t"])


def case_sketch_polygon(part, p):
    return part.extrude(sketch=part.sketch_polygon(sides=5, diameter=p["c"]), distance=p["t"], direction="reverse")


def case_sketch_slot(part, p):
    return part.extrude(sketch=part.sketch_slot(plane="XZ", length=p["c"], width=p["d"]), distance=p["t"])


def case_sketch_polyline(part, p):
    pts = [(0, 0), (p["a"], 0), (p["a"], p["t"]), (p["t"], p["t"]), (p["t"], p["b"]), (0, p["b"])]
    return part.extrude(sketch=part.sketch_polyline(plane="XZ", points=pts), distance=p["c"])


def case_sketch_arc_profile(part, p):
    return part.extrude(sketch=part.sketch_arc_profile(plane="XZ", width=p["c"], height=p["b"], arc_height=p["r"]),
                        distance=p["t"])


def case_sketch_spline(part, p):
    pts = [(p["a"], 0), (0, p["b"]), (-p["a"], 0), (0, -p["c"])]
    return part.extrude(sketch=part.sketch_spline(points=pts), distance=p["t"], taper=5)


def case_path_polyline(part, p):
    path = part.path_polyline(plane="XZ", points=[(0, 0), (0, p["a"]), (p["b"], p["a"])])
    return part.sweep_tube(path=path, radius=p["r"])


def case_path_bend(part, p):
    return part.sweep_tube(path=part.path_bend(plane="XZ", length_a=p["a"], length_b=p["b"], bend_radius=p["d"] * 2),
                           radius=p["r"], inner_radius=p["t"])


def case_path_arc(part, p):
    return part.sweep_tube(path=part.path_arc(plane="XY", radius=p["a"], angle=120), radius=p["r"])


def case_extrude(part, p):
    return case_sketch_rectangle(part, p)


def case_revolve(part, p):
    prof = part.sketch_rectangle(plane="XZ", width=p["r"], height=p["c"], center=(p["b"], 0))
    return part.revolve(sketch=prof, angle=270, axis="Z")


def case_loft(part, p):
    low = part.sketch_rectangle(width=p["a"], height=p["b"])
    high = part.sketch_circle(plane=part.workplane(offset=p["c"]), radius=p["d"])
    return part.loft(sections=[low, high])


def case_sweep(part, p):
    path = part.path_arc(plane="XZ", radius=p["a"], angle=90)
    prof = part.sketch_rectangle(plane="XY", width=p["r"], height=p["d"])
    return part.sweep(sketch=prof, path=path)


def case_sweep_tube(part, p):
    return case_path_bend(part, p)


def case_join(part, p):
    return part.join(target=_block(part, p), tool=part.cylinder(radius=p["r"], height=p["a"]))


def case_cut_solid(part, p):
    return part.cut_solid(target=_block(part, p), tool=part.cylinder(radius=p["r"], height=p["a"]))


def case_intersect_solid(part, p):
    return part.intersect_solid(target=_block(part, p), tool=part.sphere(radius=p["b"] * 0.7))


def case_translate(part, p):
    return part.translate(target=_block(part, p), offset=(p["a"], 0, -p["t"]))


def case_rotate(part, p):
    return part.rotate(target=_block(part, p), axis="X", angle=30)


def case_linear_pattern(part, p):
    pin = part.cylinder(radius=p["t"], height=p["r"], origin=(-p["a"] / 4, 0, p["c"]))
    return part.linear_pattern(target=_block(part, p), tool=pin, count=3, spacing=p["r"] * 2)


def case_circular_pattern(part, p):
    disc = part.cylinder(radius=p["b"], height=p["t"])
    notch = part.box(length=p["d"], width=p["r"], height=p["c"], origin=(p["b"], 0, -p["t"]))
    return part.circular_pattern(target=disc, tool=notch, count=6, mode="cut")


def case_mirror(part, p):
    return part.mirror(target=part.box(length=p["a"], width=p["b"], height=p["c"], origin=(p["a"] / 4, 0, 0)))


def case_split(part, p):
    return part.split(target=part.sphere(radius=p["b"]), plane="XY", offset=p["t"])


def _face_case(method, **extra):
    def build(part, p):
        base = _block(part, p)
        kwargs = {k: (v(p) if callable(v) else v) for k, v in extra.items()}
        return getattr(part, method)(target=base, face=base.top_face(), **kwargs)

    return build


case_hole = _face_case("hole", diameter=lambda p: p["d"], depth=lambda p: p["c"] / 2)
case_counterbore = _face_case("counterbore", diameter=lambda p: p["d"], cbore_diameter=lambda p: p["d"] * 2,
                              cbore_depth=lambda p: p["t"])
case_countersink = _face_case("countersink", diameter=lambda p: p["d"], csk_diameter=lambda p: p["d"] * 2)
case_threaded_hole = _face_case("threaded_hole", diameter=lambda p: p["d"], pitch=lambda p: p["t"] / 2,
                                depth=lambda p: p["c"] / 2)
case_hole_pattern = _face_case("hole_pattern", diameter=lambda p: p["t"], count=4, spacing=lambda p: p["d"] * 1.5,
                               angle=30)
case_hole_grid = _face_case("hole_grid", diameter=lambda p: p["t"], columns=3, rows=2,
                            column_spacing=lambda p: p["d"] * 2, row_spacing=lambda p: p["d"] * 2)
case_bolt_circle = _face_case("bolt_circle", diameter=lambda p: p["t"], count=5, radius=lambda p: p["r"] * 2)
case_pocket = _face_case("pocket", length=lambda p: p["b"], width=lambda p: p["c"] / 2, depth=lambda p: p["d"],
                         corner_radius=lambda p: p["t"])
case_boss = _face_case("boss", diameter=lambda p: p["d"], height=lambda p: p["r"], position=lambda p: (p["t"], 0))
case_slot_cut = _face_case("slot_cut", length=lambda p: p["b"] / 2, width=lambda p: p["d"], angle=45)


def case_face_extrude_add(part, p):
    return case_sketch_on_face(part, p)


def case_face_extrude_cut(part, p):
    base = _block(part, p)
    wp = part.sketch_on_face(face=base.front_face())
    return part.face_extrude_cut(target=base, sketch=part.sketch_circle(plane=wp, radius=p["r"]), depth=p["d"])


def case_profile_cut(part, p):
    base = _block(part, p)
    return part.profile_cut(target=base, sketch=part.sketch_polygon(plane="XZ", sides=3, diameter=p["c"] / 2))


def case_rib(part, p):
    base = part.plate(length=p["a"], width=p["b"], thickness=p["t"])
    web = part.sketch_polyline(plane="XZ", points=[(0, 0), (p["b"] / 2, 0), (0, p["c"])])
    return part.rib(target=base, sketch=web, thickness=p["t"])


def case_groove(part, p):
    shaft = part.cylinder(radius=p["d"], height=p["a"])
    ring = part.sketch_rectangle(plane="XZ", width=p["t"], height=p["t"], center=(p["d"], p["b"]))
    return part.groove(target=shaft, sketch=ring)


def case_fillet(part, p):
    base = _block(part, p)
    return part.fillet(target=base, edges=base.edges("|Z"), radius=p["r"])


def case_chamfer(part, p):
    base = _block(part, p)
    return part.chamfer(target=base, edges=base.edges(">Z"), distance=p["t"])


def case_shell(part, p):
    base = _block(part, p)
    return part.shell(target=base, faces=base.top_face(), thickness=p["t"])


CASES = {name[5:]: fn for name, fn in globals().items() if name.startswith("case_")}


def test_every_operation_has_a_case():
    methods = {spec.method for spec in OPERATIONS.values()}
    assert methods <= set(CASES), sorted(methods - set(CASES))
    assert len(OPERATIONS) >= 44
    assert len(feature_labels()) >= 60


@pytest.mark.parametrize("method", sorted(CASES))
def test_operation_builds_valid_solid(method):
    part, p = _part(**BASE)
    CASES[method](part, p)
    assert part.validate(), part.last_validation
    assert part.last_validation["volume"] > 0
    used = {OPERATIONS[n.op].method for n in part.nodes}
    assert method in used or method in ("extrude", "sweep_tube", "face_extrude_add")


def test_operations_in_combination():
    part, p = _part(**BASE)
    base = part.plate(length=p["a"] * 2, width=p["b"] * 2, thickness=p["c"] / 2)
    rounded = part.fillet(target=base, edges=base.edges("|Z"), radius=p["r"])
    shelled = part.shell(target=rounded, faces=rounded.bottom_face(), thickness=p["t"])
    bossed = part.boss(target=shelled, face=shelled.top_face(), diameter=p["c"], height=p["r"])
    drilled = part.counterbore(target=bossed, face=bossed.top_face(), diameter=p["d"], cbore_diameter=p["d"] * 1.6,
                               cbore_depth=p["t"])
    vents = part.hole_grid(target=drilled, face=base.top_face(), diameter=p["t"], columns=4, rows=2,
                           column_spacing=p["r"] * 2, row_spacing=p["r"] * 2, position=(p["a"] / 2, 0))
    part.chamfer(target=vents, edges=vents.edges(">Z"), distance=p["t"] / 4)
    assert part.validate(), part.last_validation
    shape = part.build()
    assert len(shape.Faces()) > 30
