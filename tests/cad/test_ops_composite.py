"""The dialect's composite bodies: declarations per the contract, one valid solid each for typical values."""

from __future__ import annotations

import math

import pytest

from cadforge.cad import ops_composite as C
from cadforge.cad import ops_primitive as P
from cadforge.cad import ops_solid as D
from cadforge.cad.ir_grammar import check_ir
from cadforge.cad.program import load_program
from cadforge.cad.training_ir import ir_to_tree
from cadforge.cad.validity import check_solid
from cadforge.cad.vocabulary import BY_METHOD
from cadforge.errors import ArgumentTypeError, BuildError

PLATE = ["width", "height", "thickness"]
KEYWORDS = {
    "sweep_tube": ["radius", "path_length", "path_mid_length", "path_offset", "path_height", "profile_segments"],
    "loft_adapter": ["lower_radius", "upper_radius", "height", "segments"],
    "revolved_bushing": ["inner_radius", "outer_radius", "section_height"],
    "clipped_offset_stock": ["sphere_radius", "clip_size", "offset_distance"],
    "standoff_array_plate": [*PLATE, "hole_radius", "positions", "standoff_radius", "standoff_height"],
    "sensor_mount_plate": [*PLATE, "hole_radius", "hole_positions", "boss_radius", "boss_height", "chamfer_distance",
                           "boss_center"],
    "bossed_plate": [*PLATE, "boss_radius", "boss_height", "hole_radius", "hole_positions", "boss_center"],
    "shelled_cover_plate": [*PLATE, "hole_radius", "hole_positions", "shell_thickness", "shell_faces_to_remove"],
    "ribbed_support_plate": [*PLATE, "hole_radius", "hole_positions", "rib_length", "rib_width", "rib_height", "rib_offset_y"],
    "mirrored_lug_plate": [*PLATE, "hole_radius", "hole_positions", "lug_length", "lug_width", "lug_height", "lug_offset_x"],
    "asymmetric_tab_profile_foot": ["profile", "thickness", "hole_radius", "hole_positions", "pocket_length", "pocket_width",
                                    "pocket_height"],
}
CORNERS = [(-28.0, -18.0), (28.0, -18.0), (-28.0, 18.0), (28.0, 18.0)]


@pytest.mark.parametrize("method", sorted(KEYWORDS))
def test_declaration_follows_the_contract(method):
    spec = BY_METHOD[method]
    assert [a.name for a in spec.args] == KEYWORDS[method]
    assert (spec.token, spec.base, spec.variable, spec.role, spec.semantic, spec.returns, spec.first_solid_rule) == (
        f"OP_{method.upper()}", method, C.VARIABLES.get(method, method), "primary_body", method, "solid", False)
    assert all(a.required for a in spec.args if a.name != "shell_faces_to_remove")


def test_variables_are_what_the_real_programs_bind():
    assert C.VARIABLES == {"clipped_offset_stock": "stock", "ribbed_support_plate": "ribbed_plate",
                           "asymmetric_tab_profile_foot": "asymmetric_tab_foot"}


def test_bossed_plate_ir_extra_counts_the_holes():
    extra = BY_METHOD["bossed_plate"].ir_extra
    assert extra is not None and extra({"hole_positions": [[1, 2], [3, 4], [5, 6]]}) == {"hole_count": 3}
    assert BY_METHOD["sensor_mount_plate"].ir_extra is None


def _valid(shape):
    report = check_solid(shape)
    assert report["ok"], report["message"]
    return report


def _bounds(shape):
    b = shape.BoundingBox()
    return pytest.approx((b.xmin, b.xmax, b.ymin, b.ymax, b.zmin, b.zmax), abs=1e-6)


def _plain(width, height, thickness):
    return width * height * thickness


def test_standoff_array_plate():
    shape = C.standoff_array_plate(90.0, 50.0, 6.0, 2.5, [(30.0, 15.0), (-30.0, 15.0), (-30.0, -15.0), (30.0, -15.0)], 4.5, 8.0)
    volume = _plain(90, 50, 6) + 4 * math.pi * 4.5 ** 2 * 8 - 4 * math.pi * 2.5 ** 2 * 14
    assert _valid(shape)["volume"] == pytest.approx(volume)
    assert (shape.BoundingBox().zmin, shape.BoundingBox().zmax) == pytest.approx((0.0, 14.0))
    with pytest.raises(BuildError, match="hole_radius .* must be smaller than standoff_radius"):
        C.standoff_array_plate(90.0, 50.0, 6.0, 5.0, [(0.0, 0.0)], 4.5, 8.0)


def test_bossed_and_sensor_mount_plates():
    bossed = C.bossed_plate(80.0, 60.0, 5.0, 6.0, 10.0, 2.2, CORNERS, (5.0, 0.0))
    assert _valid(bossed)["volume"] == pytest.approx(_plain(80, 60, 5) + math.pi * 36 * 10 - 4 * math.pi * 2.2 ** 2 * 5)
    assert bossed.BoundingBox().zmax == pytest.approx(15.0)
    sensor = C.sensor_mount_plate(80.0, 60.0, 5.0, 2.2, CORNERS, 8.0, 6.0, 0.8, (0.0, 0.0))
    plain = _plain(80, 60, 5) + math.pi * 64 * 6 - 4 * math.pi * 2.2 ** 2 * 5
    report = _valid(sensor)
    assert plain - 300 < report["volume"] < plain  # the chamfers take a little
    with pytest.raises(BuildError, match="boss_center"):
        C.bossed_plate(80.0, 60.0, 5.0, 6.0, 10.0, 2.2, CORNERS, (100.0, 0.0))


@pytest.mark.parametrize("faces", [[], [1], [4], [5]])
def test_shelled_cover_plate(faces):
    shape = C.shelled_cover_plate(80.0, 50.0, 8.0, 2.5, [(30.0, 20.0), (-30.0, -20.0)], 1.5, faces)
    report = _valid(shape)
    assert report["volume"] < _plain(80, 50, 8) / 2
    assert shape.BoundingBox().zlen == pytest.approx(8.0)


def test_shelled_cover_plate_refuses_walls_that_fill_it():
    with pytest.raises(BuildError, match="leaves no cavity"):
        C.shelled_cover_plate(80.0, 50.0, 6.0, 2.5, [], 3.0, [])
    with pytest.raises(BuildError, match="out of range"):
        C.shelled_cover_plate(80.0, 50.0, 6.0, 2.5, [], 1.0, [6])


def test_ribbed_support_plate_has_two_ribs_clear_of_the_holes():
    holes = [(-20.0, -9.0), (20.0, -9.0), (-20.0, 9.0), (20.0, 9.0)]
    shape = C.ribbed_support_plate(72.0, 36.0, 8.0, 2.0, holes, 52.0, 3.2, 7.5, 5.0)
    volume = _plain(72, 36, 8) + 2 * 52 * 3.2 * 7.5 - 4 * math.pi * 4 * 8
    assert _valid(shape)["volume"] == pytest.approx(volume)
    assert shape.BoundingBox().zmax == pytest.approx(15.5)
    one = C.ribbed_support_plate(72.0, 36.0, 8.0, 2.0, holes, 52.0, 3.2, 7.5, 0.0)
    assert _valid(one)["volume"] == pytest.approx(volume - 52 * 3.2 * 7.5)


def test_mirrored_lug_plate_lugs_touch_the_plate_ends():
    shape = C.mirrored_lug_plate(100.0, 50.0, 6.0, 3.0, CORNERS, 15.0, 20.0, 12.0, 57.5)
    assert _valid(shape)["volume"] == pytest.approx(_plain(100, 50, 6) + 2 * 15 * 20 * 12 - 4 * math.pi * 9 * 6)
    assert shape.BoundingBox().xlen == pytest.approx(130.0)
    with pytest.raises(BuildError, match="lug_offset_x"):
        C.mirrored_lug_plate(100.0, 50.0, 6.0, 3.0, CORNERS, 15.0, 20.0, 12.0, 80.0)


REAL_FOOT_HOLES = [(-3.12, -16.8), (3.12, -16.8), (-3.12, 16.8), (3.12, 16.8)]


def test_asymmetric_tab_foot_is_sized_from_its_holes_and_pocket_with_one_tab():
    # the real program's values: tab_profile_18, holes at (+/-3.12, +/-16.8), a 13.1 x 10.1 x 3 pocket, 6.2 thick
    shape = C.asymmetric_tab_profile_foot("tab_profile_18", 6.2, 1.23, REAL_FOOT_HOLES, 13.1, 10.1, 3.0)
    report = _valid(shape)
    wall = 2 * 1.23
    half_x, half_y = 13.1 / 2 + wall, 16.8 + 1.23 + wall  # the pocket's walls set the X size, the holes' the Y size
    assert _bounds(shape) == (-half_x, half_x + 9.0, -half_y, half_y, 0.0, 6.2)
    outline = 2 * half_x * 2 * half_y + 9 * 18
    volume = outline * 6.2 - 13.1 * 10.1 * 3 - 4 * math.pi * 1.23 ** 2 * 6.2
    assert report["volume"] == pytest.approx(volume, rel=1e-6)
    # the pocket is centred on the origin and 3 deep: the top face there is at z = 3.2
    assert any(abs(f.Center().z - 3.2) < 1e-9 and f.Area() == pytest.approx(13.1 * 10.1) for f in shape.Faces())


def test_asymmetric_tab_foot_without_a_number_and_bad_values():
    shape = C.asymmetric_tab_profile_foot("tab_profile", 5.0, 1.0, [(-10.0, 0.0), (10.0, 0.0)], 8.0, 6.0, 2.0)
    _valid(shape)
    assert shape.BoundingBox().xmin == pytest.approx(-13.0)
    assert shape.BoundingBox().xmax == pytest.approx(13.0 + 13.0)  # tab N = the foot's X size (26), out by N / 2
    with pytest.raises(BuildError, match="unknown profile 'star_7'"):
        C.asymmetric_tab_profile_foot("star_7", 5.0, 1.0, REAL_FOOT_HOLES, 8.0, 6.0, 2.0)
    with pytest.raises(BuildError, match="pocket_height .* must be below thickness"):
        C.asymmetric_tab_profile_foot("tab_profile_18", 3.0, 1.0, REAL_FOOT_HOLES, 8.0, 6.0, 3.0)


def test_asymmetric_tab_foot_program_round_trips_through_the_ir():
    source = (
        "params = Parameters()\n"
        "params.add('thickness', 6.2, min=2.0, max=14.0, semantic_type='thickness')\n\n"
        "part = Part('f', category='asymmetric_tab_profile_foot', parameters=params, seed=1, sample_id='f', units='mm')\n"
        "asymmetric_tab_foot = part.asymmetric_tab_profile_foot(name='foot', profile='tab_profile_18', "
        "thickness=params['thickness'], hole_radius=1.23, hole_positions=[[-3.12, -16.8], [3.12, 16.8]], "
        "pocket_length=13.1, pocket_width=10.1, pocket_height=3.0, semantic_type='asymmetric_tab_foot')\n\n"
        "__all__ = ['part']\n")
    part = load_program(source)
    assert part.validate()
    assert "asymmetric_tab_foot = part.asymmetric_tab_profile_foot(name='foot', profile='tab_profile_18'," in part.to_program()
    ir = part.to_ir()
    assert "F asymmetric_tab_profile_foot_001 OP_ASYMMETRIC_TAB_PROFILE_FOOT SEM asymmetric_tab_foot ROLE primary_body" in ir
    assert " profile=tab_profile_18 " in ir
    assert check_ir(ir) == []
    assert ir_to_tree(ir)["features"][0]["args"]["profile"] == "tab_profile_18"
    with pytest.raises(ArgumentTypeError, match="outline name"):
        load_program(source.replace("'tab_profile_18'", "'Tab Profile'"))


def test_sweep_tube_runs_from_the_origin_and_jogs():
    shape = C.sweep_tube(3.0, 60.0, 30.0, 10.0, 20.0, 16)
    _valid(shape)
    b = shape.BoundingBox()
    assert (b.xmin, b.xmax, b.ymax, b.zmax) == pytest.approx((0.0, 60.0, 13.0, 23.0))
    straight = C.sweep_tube(2.0, 40.0, 20.0, 0.0, 0.0, 12)
    assert _valid(straight)["volume"] == pytest.approx(math.pi * 4 * 40)
    with pytest.raises(BuildError, match="path_mid_length"):
        C.sweep_tube(3.0, 30.0, 30.0, 5.0, 5.0, 16)


def test_loft_adapter_and_revolved_bushing_stack():
    adapter = C.loft_adapter(18.0, 10.0, 30.0, 48)
    assert _valid(adapter)["volume"] == pytest.approx(math.pi * 30 / 3 * (324 + 180 + 100))
    bushing = C.revolved_bushing(4.0, 10.0, 12.0)
    assert _valid(bushing)["volume"] == pytest.approx(math.pi * (100 - 16) * 12)
    assert bushing.BoundingBox().zmin == pytest.approx(0.0)
    _valid(D.boolean_join(adapter, D.translate(bushing, (0.0, 0.0, 30.0))))
    with pytest.raises(BuildError, match="inner_radius"):
        C.revolved_bushing(10.0, 10.0, 12.0)


@pytest.mark.parametrize("radius, clip, grow", [(10.0, 12.0, 0.1), (10.0, 16.0, 1.0), (17.0, 24.0, 0.9), (4.0, 6.0, 0.05),
                                                 (6.0, 20.0, 0.5), (8.0, 8.0, 0.0)])
def test_clipped_offset_stock(radius, clip, grow):
    shape = C.clipped_offset_stock(radius, clip, grow)
    report = _valid(shape)
    half = min(radius, clip / 2) + grow
    assert shape.BoundingBox().xmax == pytest.approx(half, abs=1e-5)
    assert report["volume"] < (2 * half) ** 3


def test_composites_join_to_one_solid_stacked_by_plate_thickness():
    lugged = C.mirrored_lug_plate(100.0, 50.0, 6.0, 3.0, CORNERS, 15.0, 20.0, 12.0, 57.5)
    deck = C.standoff_array_plate(100.0, 50.0, 6.0, 3.0, [(25.0, 15.0), (-25.0, -15.0)], 4.0, 8.0)
    _valid(D.boolean_join(lugged, D.translate(deck, (0.0, 0.0, 6.0))))
    tube = C.sweep_tube(3.0, 60.0, 30.0, 10.0, 20.0, 16)
    _valid(D.boolean_join(tube, C.clipped_offset_stock(10.0, 16.0, 1.0)))
    plate = P.plate(80.0, 60.0, 5.0, (0.0, 0.0, 0.0))
    _valid(D.boolean_join(plate, D.translate(C.bossed_plate(80.0, 60.0, 5.0, 5.0, 10.0, 2.2, CORNERS, (0.0, 0.0)),
                                             (0.0, 0.0, 5.0))))
