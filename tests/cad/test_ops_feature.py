"""Face-placed features, dress-ups and shells (cadforge.cad.ops_feature).

Kernels are called with the values the registry hands them (FaceOn / EdgesOn / FacesOn on plain
CadQuery solids), so the geometry conventions are checked apart from the primitives; a few dialect
programs then check the declarations (tokens, ids, roles, IR params) through the runtime.
"""

from __future__ import annotations

import math

import cadquery as cq
import pytest

from cadforge.cad import ops_feature as of
from cadforge.cad.kernel import Profile
from cadforge.cad.program import load_program
from cadforge.cad.selectors import named_face, resolve_edges, resolve_faces
from cadforge.cad.targets import EdgesOn, FaceOn, FacesOn
from cadforge.errors import BuildError

PI = math.pi


def _box(x: float, y: float, z: float, at: tuple[float, float, float] = (0, 0, 0)) -> cq.Solid:
    return cq.Solid.makeBox(x, y, z, cq.Vector(at[0] - x / 2, at[1] - y / 2, at[2]))


def _on(solid: cq.Shape, name: str = "top_face") -> FaceOn:
    return FaceOn(solid, named_face(solid, name))


def _removed(before: cq.Shape, after: cq.Shape) -> float:
    return before.Volume() - after.Volume()


def _xy_profile(sketch: cq.Sketch) -> Profile:
    return Profile(cq.Plane.named("XY"), sketch._faces.Faces()[0])


# holes --------------------------------------------------------------------------------------------
def test_hole_pattern_positions_are_global_xy_on_the_face():
    block = _box(40, 20, 10, at=(30, 0, 0))  # off-centre: x from 10 to 50
    after = of.hole_pattern(_on(block), 2.0, None, [(20.0, 0.0), (40.0, 5.0)])
    assert _removed(block, after) == pytest.approx(2 * PI * 4 * 10, rel=1e-6)
    assert after.isValid()
    rims = sorted((round(e.Center().x, 6), round(e.Center().y, 6)) for e in after.Edges() if e.geomType() == "CIRCLE")
    assert rims == [(20, 0), (20, 0), (40, 5), (40, 5)]


def test_a_blind_hole_depth_is_measured_from_the_face():
    block = _box(40, 20, 10, at=(0, 0, 3))
    after = of.hole_pattern(_on(block), 1.5, 4.0, [(0.0, 0.0)])
    assert _removed(block, after) == pytest.approx(PI * 1.5**2 * 4, rel=1e-6)
    assert min(e.Center().z for e in after.Edges() if e.geomType() == "CIRCLE") == pytest.approx(9)


def test_a_through_hole_drills_everything_behind_the_face():
    # holes from a boss top face reach the plate below it (CadQuery's hole semantics)
    body = _box(60, 40, 5).fuse(cq.Solid.makeCylinder(6, 5, cq.Vector(0, 0, 5))).clean()
    after = of.hole_pattern(_on(body), 1.0, None, [(20.0, 0.0)])
    assert _removed(body, after) == pytest.approx(PI * 5, rel=1e-6)


def test_holes_on_a_side_face_use_cadquery_workplane_axes():
    block = _box(40, 20, 10)
    after = of.hole(_on(block, "right_face"), 2.0, 5.0, (3.0, 4.0))  # x = global Y, y = global Z
    (rim,) = [e for e in after.Edges() if e.geomType() == "CIRCLE" and e.Center().x == pytest.approx(20)]
    assert (rim.Center().y, rim.Center().z) == pytest.approx((3, 4))


def test_hole_grid_bolt_circle_counterbore_countersink():
    block = _box(80, 80, 10)
    grid = of.hole_grid(_on(block), 2.0, 3, 2, 10.0, 8.0, None, (0.0, 0.0))
    assert _removed(block, grid) == pytest.approx(6 * PI * 10, rel=1e-6)
    circle = of.bolt_circle(_on(block), 2.0, 6, 20.0, 15.0, 5.0, (5.0, 5.0))
    assert _removed(block, circle) == pytest.approx(6 * PI * 5, rel=1e-6)
    cbore = of.counterbore(_on(block), 4.0, 8.0, 3.0, None, (0.0, 0.0))
    assert _removed(block, cbore) == pytest.approx(PI * (2**2 * 7 + 4**2 * 3), rel=1e-6)
    csk = of.countersink(_on(block), 4.0, 8.0, 90.0, None, (0.0, 0.0))
    assert _removed(block, csk) > PI * 4 * 10
    with pytest.raises(BuildError, match="counterbore: need cbore_diameter > diameter"):
        of.counterbore(_on(block), 8.0, 4.0, 3.0, None, (0.0, 0.0))


def test_threaded_hole_drills_the_minor_diameter():
    block = _box(40, 40, 25)
    after = of.threaded_hole_on_face(_on(block), 8.0, 1.25, 15.0, (5.0, -5.0), "face", "inward")
    minor = 8.0 - 1.0825 * 1.25
    assert _removed(block, after) == pytest.approx(PI * (minor / 2) ** 2 * 15, rel=1e-6)
    with pytest.raises(BuildError, match="threaded_hole_on_face: pitch 8 is too coarse"):
        of.threaded_hole_on_face(_on(block), 8.0, 8.0, 15.0, (0.0, 0.0), "face", "inward")


def test_a_feature_needs_a_planar_face():
    cyl = cq.Solid.makeCylinder(5, 10)
    side = next(f for f in cyl.Faces() if f.geomType() == "CYLINDER")
    with pytest.raises(BuildError, match="hole_pattern: the selected face is a cylinder"):
        of.hole_pattern(FaceOn(cyl, side), 1.0, None, [(0.0, 0.0)])
    with pytest.raises(BuildError, match="hole_pattern: radius must be positive"):
        of.hole_pattern(_on(cyl), 0.0, None, [(0.0, 0.0)])


# pockets and face extrusions --------------------------------------------------------------------
def test_rectangular_pocket_length_runs_along_x():
    block = _box(80, 50, 20)
    after = of.rectangular_pocket(_on(block), 40.0, 10.0, 8.0, 0.0, (5.0, 3.0), 0.0)
    assert _removed(block, after) == pytest.approx(40 * 10 * 8, rel=1e-6)
    floor = next(f for f in after.Faces() if f.geomType() == "PLANE" and f.Center().z == pytest.approx(12))
    bb = floor.BoundingBox()
    assert (bb.xmin, bb.xmax, bb.ymin, bb.ymax) == pytest.approx((-15, 25, -2, 8))


def test_rectangular_pocket_corner_radius_and_angle():
    block = _box(80, 50, 20)
    rounded = of.rectangular_pocket(_on(block), 40.0, 20.0, 5.0, 3.0, (0.0, 0.0), 30.0)
    assert _removed(block, rounded) == pytest.approx((40 * 20 - (4 - PI) * 9) * 5, rel=1e-6)
    with pytest.raises(BuildError, match="rectangular_pocket: corner_radius 10 must be in"):
        of.rectangular_pocket(_on(block), 40.0, 20.0, 5.0, 10.0, (0.0, 0.0), 0.0)


def test_slot_cut_and_boss():
    block = _box(80, 50, 20)
    slot = of.slot_cut(_on(block), 20.0, 6.0, 4.0, (0.0, 0.0), 90.0)
    assert _removed(block, slot) == pytest.approx((20 * 6 + PI * 9) * 4, rel=1e-6)
    boss = of.boss(_on(block), 10.0, 7.0, (20.0, 10.0))
    assert -_removed(block, boss) == pytest.approx(PI * 25 * 7, rel=1e-6)
    assert boss.BoundingBox().zmax == pytest.approx(27)
    pocketed = of.rectangular_pocket(_on(block), 30.0, 30.0, 5.0, 0.0, (0.0, 0.0), 0.0)
    with pytest.raises(BuildError, match="boss: the added material does not touch the solid"):
        of.boss(_on(pocketed), 10.0, 7.0, (0.0, 0.0))  # over the pocket, floating above its floor


def test_extrude_on_face_joins_outward_and_cuts_inward():
    plate = _box(90, 60, 6)
    sketch = _xy_profile(cq.Sketch().rect(30, 20))  # drawn on XY: carried onto the top face
    boss = of.extrude_on_face(_on(plate), sketch, 8.0, None, "join")
    assert -_removed(plate, boss) == pytest.approx(30 * 20 * 8, rel=1e-6)
    assert boss.BoundingBox().zmax == pytest.approx(14)
    on_boss = Profile(of.face_workplane(named_face(boss, "top_face")),
                      cq.Sketch().rect(18, 8)._faces.Faces()[0].translate(cq.Vector(0, 0, 14)))
    slot = of.extrude_on_face(_on(boss), on_boss, None, 4.0, "cut")
    assert _removed(boss, slot) == pytest.approx(18 * 8 * 4, rel=1e-6)
    through = of.extrude_on_face(_on(plate), sketch, None, None, "cut")
    assert _removed(plate, through) == pytest.approx(30 * 20 * 6, rel=1e-6)


def test_extrude_on_face_checks_height_against_operation():
    plate = _box(90, 60, 6)
    sketch = _xy_profile(cq.Sketch().rect(30, 20))
    with pytest.raises(BuildError, match="operation='join' takes height"):
        of.extrude_on_face(_on(plate), sketch, None, 3.0, "join")
    with pytest.raises(BuildError, match="operation='cut' takes depth"):
        of.extrude_on_face(_on(plate), sketch, 3.0, None, "cut")


def test_profile_cut_on_face_offsets_in_the_face_workplane():
    block = _box(40, 40, 25)
    circle = _xy_profile(cq.Sketch().circle(5))
    after = of.profile_cut_on_face(_on(block), circle, 3.0, (10.0, 10.0), "face", "inward")
    assert _removed(block, after) == pytest.approx(PI * 25 * 3, rel=1e-6)
    rims = [e.Center() for e in after.Edges() if e.geomType() == "CIRCLE"]
    assert all((c.x, c.y) == pytest.approx((10, 10)) for c in rims)
    assert after.BoundingBox().zmax == pytest.approx(25)
    # outward: cut what stands in front of the face (the boss on the bottom plate's top face)
    stacked = _box(40, 40, 5).fuse(_box(10, 10, 5, at=(0, 0, 5))).clean()
    lower_top = FaceOn(stacked, next(f for f in stacked.Faces() if f.Center().z == pytest.approx(5)))
    outward = of.profile_cut_on_face(lower_top, _xy_profile(cq.Sketch().circle(2)), 2.0, (0.0, 0.0), "face", "outward")
    assert _removed(stacked, outward) == pytest.approx(PI * 4 * 2, rel=1e-6)


# dress-up and shell ------------------------------------------------------------------------------
def _drilled_plate() -> cq.Shape:
    plate = _box(60, 40, 5)
    return of.hole_pattern(_on(plate), 2.0, None, [(20.0, 0.0), (-20.0, 0.0)])


@pytest.mark.parametrize("distance", [0.1, 0.25, 0.5, 1.0])
def test_chamfer_top_outer_edges_of_plates_and_joined_bodies(distance):
    plate = _drilled_plate()
    chamfered = of.chamfer(EdgesOn(plate, resolve_edges(plate, "top_outer_edges")), distance)
    # a prism of section d^2/2 along the outline, less the overlap of the mitred corners (d^3/3 each)
    assert _removed(plate, chamfered) == pytest.approx(distance**2 / 2 * 2 * (60 + 40) - 4 * distance**3 / 3, rel=1e-6)
    joined = plate.fuse(cq.Solid.makeCylinder(8, 6, cq.Vector(0, 0, 5))).clean()
    holes = of.hole_pattern(_on(joined), 1.0, None, [(4.0, 0.0), (-4.0, 0.0)])
    assert of.chamfer(EdgesOn(holes, resolve_edges(holes, "top_outer_edges")), distance).isValid()


def test_fillet_pocket_edges():
    plate = _drilled_plate()
    pocket = of.rectangular_pocket(_on(plate), 20.0, 10.0, 2.0, 0.0, (0.0, 0.0), 0.0)
    edges = resolve_edges(pocket, "pocket_edges", plate)
    assert of.fillet(EdgesOn(pocket, edges), 0.5).isValid()


def test_a_face_target_dresses_its_edges():
    ring = cq.Solid.makeCylinder(10, 5).cut(cq.Solid.makeCylinder(4, 5)).clean()
    faces = FacesOn(ring, resolve_faces(ring, "top_face"))
    after = of.chamfer(faces, 0.5)
    assert _removed(ring, after) == pytest.approx(0.125 * 2 * PI * (10 - 0.5 / 3 + 4 + 0.5 / 3), rel=1e-3)


def test_a_dress_up_that_cannot_be_built_is_a_build_error():
    plate = _drilled_plate()
    with pytest.raises(BuildError, match=r"fillet: OpenCASCADE could not round 4 edge\(s\) with radius 30"):
        of.fillet(EdgesOn(plate, resolve_edges(plate, "top_outer_edges")), 30.0)
    with pytest.raises(BuildError, match="chamfer: distance must be positive"):
        of.chamfer(EdgesOn(plate, resolve_edges(plate, "top_outer_edges")), -1.0)


def test_shell_by_face_index_by_selection_and_closed():
    box = _box(30, 30, 30)
    top = box.Faces().index(next(f for f in box.Faces() if f.Center().z == pytest.approx(30)))
    opened = of.shell(box, 2.0, [top], None)
    assert opened.Volume() == pytest.approx(30**3 - 26 * 26 * 28, rel=1e-6)
    same = of.shell(box, 2.0, [], "top_face")
    assert same.Volume() == pytest.approx(opened.Volume(), rel=1e-9)
    closed = of.shell(box, 2.0, [], None)
    assert closed.Volume() == pytest.approx(30**3 - 26**3, rel=1e-6)
    rounded = box.intersect(cq.Solid.makeSphere(20.4).translate(cq.Vector(0, 0, 15))).clean()
    assert of.shell(rounded, 2.0, [0], None).isValid()  # curved faces: arc joins
    with pytest.raises(BuildError, match=r"shell: faces_to_remove \[9\] out of range: the solid has 6 faces"):
        of.shell(box, 2.0, [9], None)
    with pytest.raises(BuildError, match="give faces_to_remove or faces, not both"):
        of.shell(box, 2.0, [0], "top_face")


# through the runtime ----------------------------------------------------------------------------
PROGRAM = """params = Parameters()
params.add('bore', 2.5, min=1.0, max=4.0, semantic_type='hole_radius')
params.add('edge', 0.6, min=0.1, max=1.0, semantic_type='chamfer_distance')
params.add('inset', 20.0, min=10.0, max=25.0, semantic_type='hole_spacing')
params.add('pocket_depth', 2.0, min=1.0, max=3.0, semantic_type='pocket_depth')
params.add('pocket_length', 20.0, min=10.0, max=30.0, semantic_type='pocket_length')
params.add('round', 0.4, min=0.1, max=0.8, semantic_type='fillet_radius')
params.add('thickness', 6.0, min=4.0, max=10.0, semantic_type='thickness')

part = Part('sample_0000001', category='feature_check', parameters=params, seed=1, sample_id='sample_0000001', units='mm')
plate = part.plate(name='base', width=80.0, height=50.0, thickness=params['thickness'], semantic_type='base_plate')
holes = part.hole_pattern(name='holes', target=plate.top_face(), radius=params['bore'], depth='through', positions=[[params['inset'], 0.0], [-params['inset'], 0.0]], semantic_type='mounting_hole')
pocket = part.rectangular_pocket(name='pocket', target=holes.top_face(), length=params['pocket_length'], width=10.0, depth=params['pocket_depth'], semantic_type='pocket')
fillet = part.fillet(name='pocket_round', target=pocket.pocket_edges(), radius=params['round'], semantic_type='edge_break')
sketch = part.sketch_circle(name='recess_outline', radius=3.0, segments=32, center=[0.0, 15.0], semantic_type='recess_profile')
recess = part.extrude_on_face(name='recess', target=fillet.top_face(), sketch=sketch, depth=1.0, operation='cut', semantic_type='face_recess')
cut = part.profile_cut_on_face(name='notch', target=recess.top_face(), profile=sketch, depth=1.0, offset=[30.0, 0.0], offset_mode='face', direction='inward', semantic_type='profile_cut')
thread = part.threaded_hole_on_face(name='tap', target=cut.top_face(), major_diameter=5.0, pitch=0.8, depth=4.0, offset=[-30.0, 15.0], offset_mode='face', direction='inward', semantic_type='threaded_hole')
chamfer = part.chamfer(name='outer_break', target=thread.top_outer_edges(), distance=params['edge'], semantic_type='outer_chamfer')

__all__ = ['part']
"""  # noqa: E501  (dialect lines are long, as real programs write them)


def test_a_feature_program_builds_and_writes_its_ir():
    part = load_program(PROGRAM)
    assert part.validate(), part.last_validation
    lines = {line.split()[1]: line for line in part.to_ir().splitlines() if line.startswith("F ")}
    assert lines["hole_001"].endswith("PARAMS count=2 depth=THROUGH positions=[[@inset,0],[-@inset,0]] radius=@bore")
    assert "OP_RECTANGULAR_POCKET SEM pocket ROLE functional_cut DEP hole_001 TARGET hole_001.top_face" in lines["pocket_001"]
    assert "OP_FILLET SEM edge_break ROLE finishing_feature DEP pocket_001 TARGET pocket_001.pocket_edges" in lines["fillet_001"]
    assert ("OP_FACE_EXTRUDE_CUT SEM face_recess ROLE functional_cut DEP sketch_001,fillet_001 "
            "TARGET sketch_001,fillet_001.top_face PARAMS depth=1 operation=cut") in lines["face_cut_001"]
    assert "extra_cut_length=0.1" in lines["profile_cut_001"]
    assert ("end_finishes=[fade,fade] interference=0.2 major_diameter=5 max_helix_segments=64 offset=[-30,15] "
            "offset_mode=face pitch=0.8 simple=0 thread_segments_per_turn=24") in lines["threaded_hole_001"]
    assert "TARGET threaded_hole_001.top_outer_edges PARAMS distance=@edge" in lines["chamfer_001"]
    variables = {n.id: n.variable for n in part.nodes}
    assert variables["face_cut_001"] == "recess"


def test_extrude_on_face_join_writes_the_add_token():
    program = PROGRAM.replace("depth=1.0, operation='cut', semantic_type='face_recess'",
                              "height=1.0, operation='join', semantic_type='raised_boss'")
    part = load_program(program)
    (node,) = [n for n in part.nodes if n.method == "extrude_on_face"]
    assert (node.id, node.op, node.role) == ("face_add_001", "OP_FACE_EXTRUDE_ADD", "functional_feature")
    assert part.validate(), part.last_validation


def test_chamfer_target_may_be_a_face():
    program = PROGRAM.replace("target=thread.top_outer_edges()", "target=thread.top_face()")
    part = load_program(program)
    assert part.validate(), part.last_validation
    assert "TARGET threaded_hole_001.top_face PARAMS distance=@edge" in part.to_ir()
