"""Tests for cadforge.geometry.views: eight canonical hidden-line views (real OCC kernel)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import cadquery as cq
import numpy as np
import pytest
from OCP.BRep import BRep_Tool
from OCP.TopLoc import TopLoc_Location
from PIL import Image
from scipy import ndimage

from cadforge.geometry.step_cloud import reread_step
from cadforge.geometry.tessellation import triangulated_copy
from cadforge.geometry.views import (
    VIEW_NAMES,
    bounding_sphere,
    project_visible_edges,
    render_views,
    view_directions,
)
from cadforge.templates import get_template

SIZE, MARGIN = 512, 0.06
HOLES = [(sx * 20.0, sy * 10.0) for sx in (-1, 1) for sy in (-1, 1)]


def _plate() -> cq.Shape:
    """The reference part: filleted 60x40x10 plate with four 5 mm through-holes."""
    return (cq.Workplane().box(60, 40, 10).edges("|Z").fillet(4)
            .faces(">Z").workplane().rarray(40, 20, 2, 2).hole(5).val())


def _scale(radius: float, size: int = SIZE, margin: float = MARGIN) -> float:
    return size * (1 - 2 * margin) / (2 * radius)


def _frame(name: str) -> tuple[np.ndarray, np.ndarray]:
    direction, up = view_directions()[name]
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    x = np.cross(up, d)
    x /= np.linalg.norm(x)
    return x, np.cross(d, x)


def _to_px(p, name, centre, radius, size=SIZE, margin=MARGIN) -> tuple[float, float]:
    """Expected (column, row) of model point ``p`` under the framing rule."""
    x, y = _frame(name)
    rel = np.asarray(p, float) - np.asarray(centre, float)
    s = _scale(radius, size, margin)
    half = size / 2 - 0.5
    return half + rel @ x * s, half - rel @ y * s


def _dark(path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("L")) < 128


def _box_radius(dx: float, dy: float, dz: float) -> float:
    return 0.5 * math.sqrt(dx * dx + dy * dy + dz * dz)


@pytest.fixture(scope="module")
def plate_views(tmp_path_factory):
    out = tmp_path_factory.mktemp("plate")
    return render_views(_plate(), out)


def test_view_directions_cover_the_eight_names():
    dirs = view_directions()
    assert tuple(dirs) == VIEW_NAMES
    assert dirs["00_pos_x.png"] == ((1, 0, 0), (0, 0, 1))
    assert dirs["04_pos_z_top.png"] == ((0, 0, 1), (0, 1, 0))
    assert dirs["07_iso_negx_negy_posz.png"][0] == (-1, -1, 1)


def test_writes_eight_named_512_pngs(plate_views):
    assert [p.name for p in plate_views] == list(VIEW_NAMES)
    assert sorted(p.name for p in plate_views[0].parent.iterdir()) == sorted(VIEW_NAMES)
    for path in plate_views:
        with Image.open(path) as im:
            assert im.format == "PNG" and im.size == (SIZE, SIZE) and im.mode in ("L", "RGB")
        dark = _dark(path)
        assert 0 < dark.sum() < 0.2 * SIZE * SIZE  # black lines on white


def test_bytes_are_deterministic(tmp_path, plate_views):
    again = render_views(_plate(), tmp_path)
    for a, b in zip(plate_views, again):
        assert a.read_bytes() == b.read_bytes(), a.name


def test_input_shape_is_not_modified(tmp_path):
    part = _plate()
    render_views(part, tmp_path)
    assert all(BRep_Tool.Triangulation_s(f.wrapped, TopLoc_Location()) is None
               for f in part.Faces())


def test_top_view_shows_through_holes(plate_views):
    dark = _dark(plate_views[VIEW_NAMES.index("04_pos_z_top.png")])
    radius = _box_radius(60, 40, 10)
    ring = 2.5 * _scale(radius)
    for hx, hy in HOLES:
        cx, cy = _to_px((hx, hy, 5), "04_pos_z_top.png", (0, 0, 0), radius)
        ic, ir = int(round(cx)), int(round(cy))
        assert not dark[ir - 4:ir + 5, ic - 4:ic + 5].any(), "hole centre must be white"
        hits = 0
        for k in range(36):
            t = 2 * math.pi * k / 36
            rs = np.arange(ring - 2.0, ring + 2.01, 0.5)
            cols = np.rint(cx + rs * math.cos(t)).astype(int)
            rows = np.rint(cy + rs * math.sin(t)).astype(int)
            hits += bool(dark[rows, cols].any())
        assert hits >= 34, f"hole circle at {(hx, hy)}: {hits}/36"


def test_blind_hole_from_bottom_is_hidden_in_top_view(tmp_path):
    part = cq.Workplane().box(60, 40, 10).faces("<Z").workplane().hole(12, depth=4).val()
    paths = render_views(part, tmp_path)
    radius = _box_radius(60, 40, 10)
    ring = 6 * _scale(radius)
    yy, xx = np.mgrid[0:SIZE, 0:SIZE]
    for name, expect_circle in (("04_pos_z_top.png", False), ("05_neg_z_bottom.png", True)):
        dark = _dark(paths[VIEW_NAMES.index(name)])
        cx, cy = _to_px((0, 0, 0), name, (0, 0, 0), radius)
        dist = np.hypot(xx - cx, yy - cy)
        on_circle = dark[np.abs(dist - ring) <= 2].sum()
        if expect_circle:
            assert on_circle > 2 * math.pi * ring  # drawn where it is visible
        else:
            assert not dark[dist <= ring + 4].any()
    # Polylines agree: nothing projected inside the hole's footprint from the top.
    for poly in project_visible_edges(part, (0, 0, 1), (0, 1, 0)):
        assert np.all(np.hypot(poly[:, 0], poly[:, 1]) > 6.5)


@pytest.mark.parametrize("size,margin", [(512, 0.06), (256, 0.15)])
def test_framing_rule(tmp_path, size, margin):
    offset = np.array([100.0, -50.0, 20.0])  # off-origin: sphere centre -> image centre
    part = cq.Workplane().box(60, 40, 10).val().translate(cq.Vector(*offset))
    centre, radius = bounding_sphere(part)
    assert np.allclose(centre, offset) and radius == pytest.approx(_box_radius(60, 40, 10))
    paths = render_views(part, tmp_path, size=size, margin=margin)
    s = _scale(radius, size, margin)
    for name, (w, h) in (("04_pos_z_top.png", (60, 40)), ("00_pos_x.png", (40, 10)),
                         ("03_neg_y.png", (60, 10))):
        dark = _dark(paths[VIEW_NAMES.index(name)])
        rows, cols = np.nonzero(dark)
        assert cols.max() - cols.min() == pytest.approx(w * s, abs=2.5), name
        assert rows.max() - rows.min() == pytest.approx(h * s, abs=2.5), name
        assert (cols.max() + cols.min()) / 2 == pytest.approx((size - 1) / 2, abs=1.5)
        assert (rows.max() + rows.min()) / 2 == pytest.approx((size - 1) / 2, abs=1.5)
    # Every view fits in the inscribed circle of the bounding sphere.
    yy, xx = np.mgrid[0:size, 0:size]
    half = (size - 1) / 2
    for path in paths:
        dark = _dark(path)
        assert np.hypot(xx - half, yy - half)[dark].max() <= radius * s + 2


def test_projected_polylines_are_in_model_units():
    part = _plate().translate(cq.Vector(5, 7, 0))
    pts = np.concatenate(project_visible_edges(part, (0, 0, 1), (0, 1, 0)))
    assert np.allclose(pts.min(axis=0), [-25, -13], atol=1e-6)
    assert np.allclose(pts.max(axis=0), [35, 27], atol=1e-6)
    side = np.concatenate(project_visible_edges(part, (1, 0, 0), (0, 0, 1)))  # x = +Y
    assert np.allclose([side[:, 0].min(), side[:, 0].max()], [-13, 27], atol=1e-6)
    assert np.allclose([side[:, 1].min(), side[:, 1].max()], [-5, 5], atol=1e-6)


def test_iso_view_shows_fillet_boundaries(tmp_path):
    """Sharp corner edge -> one vertical line; filleted -> two boundary lines."""
    name = "06_iso_posx_posy_posz.png"
    sharp = cq.Workplane().box(60, 40, 10).val()
    filleted = cq.Workplane().box(60, 40, 10).edges("|Z").fillet(4).val()
    radius = _box_radius(60, 40, 10)
    images = {}
    for label, part in (("sharp", sharp), ("fillet", filleted)):
        images[label] = _dark(render_views(part, tmp_path / label)[VIEW_NAMES.index(name)])

    def column_coverage(dark, x, y):
        """Fraction of rows along the vertical edge at (x, y) with a dark pixel."""
        c0, r0 = _to_px((x, y, -4), name, (0, 0, 0), radius)
        c1, r1 = _to_px((x, y, 4), name, (0, 0, 0), radius)
        assert abs(c0 - c1) < 1e-6  # vertical edges stay vertical (up = +Z)
        rows = np.arange(int(math.ceil(min(r0, r1))), int(max(r0, r1)) + 1)
        band = dark[rows][:, int(round(c0)) - 2:int(round(c0)) + 3]
        return band.any(axis=1).mean()

    assert column_coverage(images["sharp"], 30, 20) > 0.95
    assert column_coverage(images["fillet"], 30, 20) < 0.1  # no sharp corner edge
    assert column_coverage(images["fillet"], 30, 16) > 0.95  # fillet boundary on +X face
    assert column_coverage(images["fillet"], 26, 20) > 0.95  # fillet boundary on +Y face
    assert column_coverage(images["sharp"], 30, 16) < 0.1


def test_exact_algorithm_matches_polygonal(tmp_path, plate_views):
    exact = render_views(_plate(), tmp_path, exact=True)
    for name in ("04_pos_z_top.png", "06_iso_posx_posy_posz.png"):
        a = _dark(plate_views[VIEW_NAMES.index(name)])
        b = _dark(exact[VIEW_NAMES.index(name)])
        grown = np.zeros_like(a)
        padded = np.pad(a, 2)
        for dy in range(5):
            for dx in range(5):
                grown |= padded[dy:dy + SIZE, dx:dx + SIZE]
        assert (b & ~grown).sum() <= 0.02 * b.sum(), name


def test_rejects_null_shape(tmp_path):
    from OCP.TopoDS import TopoDS_Shape

    with pytest.raises(ValueError):
        render_views(TopoDS_Shape(), tmp_path)


# --- agreement with stored views of real parts ---------------------------------------------------
# tests/geometry/data/views_reference holds the eight views of seven template parts as the pipeline
# made them with HLRBRep_PolyAlgo before the views were sped up (parts.json says which). The default
# route must give the same pixels; the experimental mesh route must look the same: NEAR of the ink
# pixels of each image within RADIUS px of ink in the other (both ways), ink counts within INK_RATIO.
REFERENCE = Path(__file__).parent / "data" / "views_reference"
NEAR, RADIUS, INK_RATIO = 0.96, 2.0, 0.10


def _ink_near(a: np.ndarray, b: np.ndarray) -> float:
    """Fraction of the ink pixels of ``a`` within RADIUS px of an ink pixel of ``b``."""
    if not a.any():
        return 1.0
    return float((ndimage.distance_transform_edt(~b)[a] <= RADIUS).mean())


def _same_drawing(new: np.ndarray, ref: np.ndarray) -> bool:
    return (_ink_near(new, ref) >= NEAR and _ink_near(ref, new) >= NEAR
            and abs(new.sum() / max(ref.sum(), 1) - 1.0) <= INK_RATIO)


@pytest.fixture(scope="module")
def reference_views(tmp_path_factory):
    """Today's views of the reference parts on both routes (re-read STEP solid and its mesh, as the
    pipeline does): ``{route: {part: folder}}``."""
    out = tmp_path_factory.mktemp("reference_views")
    folders: dict[str, dict[str, Path]] = {"polyalgo": {}, "mesh": {}}
    for part in json.loads((REFERENCE / "parts.json").read_text())["parts"]:
        key = f"{part['template']}_{part['seed']}"
        shape = get_template(part["template"]).generate(part["seed"]).build()
        solid = reread_step(shape, out / f"{key}.step", product=part["template"], fsync=False)
        meshed = triangulated_copy(solid)
        for route, by_part in folders.items():
            render_views(solid, out / route / key, meshed=meshed, atomic=False, route=route)
            by_part[key] = out / route / key
    return folders


def test_default_views_have_the_reference_pixels(reference_views):
    assert len(reference_views["polyalgo"]) == 7
    for key, folder in reference_views["polyalgo"].items():
        for name in VIEW_NAMES:
            with Image.open(folder / name) as new, Image.open(REFERENCE / key / name) as ref:
                assert new.mode == "L" and new.size == (SIZE, SIZE)
                assert np.array_equal(np.asarray(new), np.asarray(ref)), f"{key}/{name}"


def test_mesh_route_views_match_the_references(reference_views):
    failures = []
    for key, folder in reference_views["mesh"].items():
        for name in VIEW_NAMES:
            new, ref = _dark(folder / name), _dark(REFERENCE / key / name)
            if not _same_drawing(new, ref):
                failures.append(f"{key}/{name}: {_ink_near(new, ref):.3f} {_ink_near(ref, new):.3f} "
                                f"ink {new.sum()}/{ref.sum()}")
    assert not failures, failures


def test_reference_comparison_rejects_wrong_views(reference_views):
    """The tolerance is tight enough to catch a swapped view, a mirror image or a 3 px shift."""
    key = "bearing_pillow_housing_0"
    ref_top = _dark(REFERENCE / key / "04_pos_z_top.png")
    top = _dark(reference_views["mesh"][key] / "04_pos_z_top.png")
    assert _same_drawing(top, ref_top)
    assert not _same_drawing(_dark(reference_views["mesh"][key] / "00_pos_x.png"), ref_top)
    iso = "06_iso_posx_posy_posz.png"
    bracket = _dark(reference_views["mesh"]["l_bracket_4"] / iso)
    assert _same_drawing(bracket, _dark(REFERENCE / "l_bracket_4" / iso))
    assert not _same_drawing(bracket[:, ::-1], _dark(REFERENCE / "l_bracket_4" / iso))
    assert not _same_drawing(np.roll(top, 3, axis=1), ref_top)


def test_rejects_unknown_route(tmp_path):
    with pytest.raises(ValueError):
        render_views(_plate(), tmp_path, route="zbuffer")
