"""Surface point sampling for B-Rep solids.

Points are drawn uniformly (area-weighted) on the faces of a shape, lie on the
exact analytic/B-spline surface inside the trimmed face, and carry outward unit
normals and the id of the face they were drawn from.

Per face (``TopExp.MapShapes_s`` order): counts are allocated by exact area
(``BRepGProp``, largest remainder, at least one point per face when possible; the areas, adaptors and
bounds come from the shape's one pass :func:`cadforge.geometry.face_geometry.solid_geometry`, which
the pipeline shares with the B-Rep records and the text);
``(u, v)`` candidates are drawn area-weighted from the UV nodes of a private,
deterministically meshed copy of the shape (:func:`cadforge.geometry.tessellation.triangulated_copy`;
the caller's shape and any mesh it carries are left alone; its triangulations read in one kernel call,
:mod:`cadforge.geometry.face_meshes`), and the exact surface is evaluated there for the point and the
normal (flipped on ``TopAbs_REVERSED`` faces; nudged off degenerate points such as poles).
A candidate can only fall outside the trimmed face in a triangle with a node on a curved ``(u, v)``
boundary; there ``BRepTopAdaptor_FClass2d`` decides (kept when IN or ON), except that on circular
boundaries only candidates within twice the arc's sagitta of a chord are asked (the others are inside:
the triangulation matches the boundary up to those slivers), which leaves the classifier a few
dozen calls per part instead of most candidates.
Elementary surfaces are evaluated vectorized in numpy, others through
``BRepAdaptor_Surface.D1``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve2d, BRepAdaptor_Surface
from OCP.BRepGProp import BRepGProp
from OCP.BRepTools import BRepTools
from OCP.BRepTopAdaptor import BRepTopAdaptor_FClass2d
from OCP.GeomAbs import GeomAbs_Circle, GeomAbs_Cone, GeomAbs_Cylinder, GeomAbs_Line, GeomAbs_Plane, GeomAbs_Sphere, GeomAbs_Torus
from OCP.gp import gp_Pnt, gp_Pnt2d, gp_Vec
from OCP.GProp import GProp_GProps
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_IN, TopAbs_ON, TopAbs_REVERSED
from OCP.TopExp import TopExp, TopExp_Explorer
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS
from OCP.TopTools import TopTools_IndexedMapOfShape
from scipy.spatial import cKDTree

from cadforge.cad.part import Part
from cadforge.geometry.face_geometry import FaceGeometry, SolidGeometry, solid_geometry
from cadforge.geometry.face_meshes import FaceTriangulation, face_triangulations, read_triangulation
from cadforge.geometry.tessellation import to_topods, triangulated_copy

__all__ = ["PointCloud", "face_map", "sample_surface", "write_pointcloud_npz"]

_CLASS_TOL = 1e-9  # parametric tolerance of the face classifier
_MAX_ROUNDS = 12  # candidate rounds per face before falling back


@dataclass
class PointCloud:
    """A sampled surface point cloud.

    Attributes:
        points: ``float32`` array ``(N, 3)`` of points on the surface.
        normals: ``float32`` array ``(N, 3)`` of outward unit normals.
        face_ids: ``int32`` array ``(N,)``; index into :func:`face_map`.
    """

    points: np.ndarray
    normals: np.ndarray
    face_ids: np.ndarray

    def __len__(self) -> int:
        return int(self.points.shape[0])


def face_map(shape) -> list:
    """List the faces of a shape in ``TopExp`` indexed-map order.

    Args:
        shape: A cadquery ``Shape``/``Workplane`` or an OCP ``TopoDS_Shape``.

    Returns:
        ``TopoDS_Face`` objects; map index ``i`` (1-based) is face id ``i - 1``.
    """
    fmap = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(to_topods(shape), TopAbs_FACE, fmap)
    return [TopoDS.Face_s(fmap.FindKey(i)) for i in range(1, fmap.Extent() + 1)]


def _allocate(areas: np.ndarray, total: int) -> np.ndarray:
    """Split ``total`` points over faces in proportion to ``areas``.

    Largest-remainder rounding (ties to the lower face id); then, if
    ``total >= len(areas)``, every face that got 0 receives one point taken from
    the face with the most points (ties: larger area, then lower id).
    """
    n = len(areas)
    areas = np.clip(np.nan_to_num(np.asarray(areas, dtype=np.float64)), 0.0, None)
    if n == 0 or total <= 0:
        return np.zeros(n, dtype=np.int64)
    weights = areas if areas.sum() > 0 else np.ones(n)
    quota = weights / weights.sum() * total
    counts = np.floor(quota).astype(np.int64)
    rest = int(total - counts.sum())
    if rest > 0:
        order = np.lexsort((np.arange(n), -(quota - counts)))
        counts[order[:rest]] += 1
    if total >= n:
        for i in np.flatnonzero(counts == 0):
            donor = np.lexsort((np.arange(n), -areas, -counts))[0]
            counts[donor] -= 1
            counts[i] = 1
    return counts


def _face_areas(faces: list) -> np.ndarray:
    areas = np.empty(len(faces))
    for i, face in enumerate(faces):
        props = GProp_GProps()
        BRepGProp.SurfaceProperties_s(face, props)
        areas[i] = abs(props.Mass())
    return areas


def _curved_boundary_nodes(face, tri, loc, uv: np.ndarray | None = None):
    """1-based triangulation nodes on edges whose curve in ``(u, v)`` is not a straight line, and their chords.

    Straight boundaries are matched exactly by the triangulation, so a triangle with no node on
    a curved boundary lies inside the trimmed face; only candidates in the other triangles may
    need the face classifier. Returns ``(nodes, other, chords)``: ``other`` the nodes on curved
    edges that are not circles in ``(u, v)`` (their triangles' candidates all go to the classifier);
    ``chords`` ``(start (K, 2), end (K, 2), band (K,))``, one per pair of consecutive nodes of the
    circular edges, ``band`` twice the arc's sagitta over the chord (a candidate farther than that from
    every chord is inside). The whole result is None when an edge has no polygon on the
    triangulation (check all)."""
    nodes: list[int] = []
    other: list[int] = []
    starts, ends, bands = [np.empty((0, 2))], [np.empty((0, 2))], [np.empty(0)]
    explorer = TopExp_Explorer(face, TopAbs_EDGE)
    while explorer.More():
        edge = TopoDS.Edge_s(explorer.Current())
        explorer.Next()
        pcurve = BRepAdaptor_Curve2d(edge, face)
        kind = pcurve.GetType()
        if kind == GeomAbs_Line:
            continue
        poly = BRep_Tool.PolygonOnTriangulation_s(edge, tri, loc)
        if poly is None:
            return None
        ids = poly.Nodes()
        edge_nodes = [ids.Value(i) for i in range(ids.Lower(), ids.Upper() + 1)]
        nodes.extend(edge_nodes)
        ids0 = np.asarray(edge_nodes, dtype=np.int64) - 1
        if kind != GeomAbs_Circle or uv is None or len(ids0) < 2 or ids0.min() < 0 or ids0.max() >= len(uv):
            other.extend(edge_nodes)
            continue
        radius = pcurve.Circle().Radius()
        a, b = uv[ids0[:-1]], uv[ids0[1:]]
        half = 0.5 * np.linalg.norm(b - a, axis=1)
        if not (np.isfinite(half).all() and (half < 0.5 * radius).all()):  # minor arcs under 60 degrees
            other.extend(edge_nodes)
            continue
        starts.append(a)
        ends.append(b)
        bands.append(2.0 * (radius - np.sqrt(radius * radius - half * half)) + 1e-12 * radius)
    chords = (np.concatenate(starts), np.concatenate(ends), np.concatenate(bands))
    return np.unique(np.asarray(nodes, dtype=np.int64)), np.unique(np.asarray(other, dtype=np.int64)), chords


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of each point ``p[i]`` from the segment ``a[i] b[i]`` (row-wise)."""
    ab = b - a
    length2 = np.einsum("ij,ij->i", ab, ab)
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


_NEAREST_CHORDS = 8  # chords looked at per candidate (more within reach: the classifier decides)


def _near_chords(cand: np.ndarray, chords, floor: float) -> np.ndarray:
    """Which candidates lie within a chord's band (or ``floor``) of a circular boundary chord.

    A point that close to a chord is within the chord's half length plus band of its middle, so
    only the chords whose middles lie within the largest such reach are measured (the nearest
    :data:`_NEAREST_CHORDS`; a candidate with more within reach counts as near)."""
    start, end, band = chords
    if not len(start) or not len(cand):
        return np.zeros(len(cand), dtype=bool)
    width = np.maximum(band, floor)
    mid = 0.5 * (start + end)
    reach = float((0.5 * np.linalg.norm(end - start, axis=1) + width).max()) * (1 + 1e-9) + floor
    k = min(_NEAREST_CHORDS, len(mid))
    dist, which = cKDTree(mid).query(cand, k=k, distance_upper_bound=reach)
    dist, which = dist.reshape(len(cand), k), which.reshape(len(cand), k)
    found = np.isfinite(dist)
    j = np.where(found, which, 0)
    d = _segment_distance(np.repeat(cand, k, axis=0), start[j.ravel()], end[j.ravel()]).reshape(len(cand), k)
    return ((d <= width[j]) & found).any(axis=1) | found[:, -1]


def _uv_triangles(face, kind, mesh: FaceTriangulation | None = None):
    """Return ``(uv_tris (T,3,2), weights (T,), check (T,) bool)`` of a face's triangulation, or None.

    ``mesh`` is the face's triangulation already read into arrays (:mod:`cadforge.geometry.face_meshes`);
    read here otherwise.

    The weights are the triangles' areas up to a factor common to the face: on planes and
    cylinders (most faces) area in ``(u, v)`` is proportional to area on the surface, so the
    3D nodes are not read at all; other faces weigh by the triangles' 3D areas. ``check`` marks
    the triangles that touch a curved boundary (see :func:`_curved_boundary_nodes`)."""
    loc = TopLoc_Location()
    tri = BRep_Tool.Triangulation_s(face, loc)
    if tri is None or tri.NbTriangles() == 0 or not tri.HasUVNodes():
        return None
    nn = tri.NbNodes()
    arrays = mesh if mesh is not None and mesh.uv is not None else read_triangulation(tri)
    uv, idx = arrays.uv, arrays.triangles
    if uv is None:  # HasUVNodes said otherwise: should not happen
        return None
    u0, u1 = uv[idx[:, 1]] - uv[idx[:, 0]], uv[idx[:, 2]] - uv[idx[:, 0]]
    uv_areas = 0.5 * np.abs(u0[:, 0] * u1[:, 1] - u0[:, 1] * u1[:, 0])
    areas = uv_areas
    if kind not in (GeomAbs_Plane, GeomAbs_Cylinder):
        xyz = arrays.nodes
        p0, p1, p2 = xyz[idx[:, 0]], xyz[idx[:, 1]], xyz[idx[:, 2]]
        areas = 0.5 * np.linalg.norm(_cross(p1 - p0, p2 - p0), axis=1)
        if not np.isfinite(areas).all() or areas.sum() <= 0:
            areas = uv_areas
    if not np.isfinite(areas).all() or areas.sum() <= 0:
        return None
    boundary = _curved_boundary_nodes(face, tri, loc, uv)
    chords = None
    if boundary is None:
        check = np.ones(len(idx), dtype=bool)
    else:
        curved, other, chords = boundary
        on_curve = np.zeros(nn, dtype=bool)
        on_curve[curved[(curved >= 1) & (curved <= nn)] - 1] = True
        check = on_curve[idx].any(axis=1)
        on_other = np.zeros(nn, dtype=bool)
        on_other[other[(other >= 1) & (other <= nn)] - 1] = True
        always = on_other[idx].any(axis=1)
        chords = (*chords, always)
    return uv[idx], areas, check, chords


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of ``(N, 3)`` arrays (``np.cross`` is slow on small inputs)."""
    return np.column_stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]])


def _candidates(rng, tris, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Draw ``count`` area-weighted uniform ``(u, v)`` from triangles or a UV box.

    Returns the candidates and which of them the face classifier must check."""
    r = rng.random((count, 3))
    if isinstance(tris, tuple):  # (uv triangles, areas, check, chords)
        uvt, areas, check, chords = tris
        cum = np.cumsum(areas)
        k = np.minimum(np.searchsorted(cum, r[:, 0] * cum[-1], side="right"), len(cum) - 1)
        s = np.sqrt(r[:, 1:2])
        a, b = 1.0 - s, s * (1.0 - r[:, 2:3])
        t = uvt[k]
        cand, need = a * t[:, 0] + b * t[:, 1] + (1.0 - a - b) * t[:, 2], check[k]
        if chords is not None:  # near a circular chord or in a triangle on another curve: classify
            lo, hi = uvt.reshape(-1, 2).min(axis=0), uvt.reshape(-1, 2).max(axis=0)
            floor = 1e-9 * float(np.abs(hi - lo).max())
            sel = need & ~chords[3][k]
            need[sel] = _near_chords(cand[sel], chords[:3], floor)
        return cand, need
    lo, hi = tris  # UV-box fallback: array [[umin, vmin], [umax, vmax]]
    return lo + r[:, :2] * (hi - lo), np.ones(count, dtype=bool)


_ANALYTIC = {
    GeomAbs_Plane: "Plane",
    GeomAbs_Cylinder: "Cylinder",
    GeomAbs_Cone: "Cone",
    GeomAbs_Sphere: "Sphere",
    GeomAbs_Torus: "Torus",
}


def _frame(ax3):
    axes = (ax3.Location(), ax3.XDirection(), ax3.YDirection(), ax3.Direction())
    return [np.array(a.Coord()) for a in axes]


def _analytic_eval(adaptor, kind, uv: np.ndarray):
    """Vectorized point and ``(D1U, D1V)`` of an elementary surface (ElSLib parametrizations)."""
    u, v = uv[:, 0:1], uv[:, 1:2]
    g = getattr(adaptor, _ANALYTIC[kind])()
    o, x, y, z = _frame(g.Position())
    if kind == GeomAbs_Plane:
        pts = o + u * x + v * y
        return pts, np.broadcast_to(x, pts.shape), np.broadcast_to(y, pts.shape)
    radial = np.cos(u) * x + np.sin(u) * y
    tangent = -np.sin(u) * x + np.cos(u) * y
    if kind == GeomAbs_Cylinder:
        r = g.Radius()
        return o + r * radial + v * z, r * tangent, np.broadcast_to(z, radial.shape)
    if kind == GeomAbs_Cone:
        sa, ca = math.sin(g.SemiAngle()), math.cos(g.SemiAngle())
        rad = g.RefRadius() + v * sa
        return o + rad * radial + v * ca * z, rad * tangent, sa * radial + ca * z
    cv, sv = np.cos(v), np.sin(v)
    if kind == GeomAbs_Sphere:
        r = g.Radius()
        return o + r * cv * radial + r * sv * z, r * cv * tangent, r * (cv * z - sv * radial)
    big, small = g.MajorRadius(), g.MinorRadius()
    rad = big + small * cv
    return o + rad * radial + small * sv * z, rad * tangent, small * (cv * z - sv * radial)


class _FaceEval:
    """Evaluates points and raw normals ``D1U x D1V`` on one face's surface."""

    def __init__(self, face, adaptor=None):
        self.adaptor = BRepAdaptor_Surface(face, True) if adaptor is None else adaptor
        self.kind = self.adaptor.GetType()
        self.flip = face.Orientation() == TopAbs_REVERSED
        self._p, self._du, self._dv = gp_Pnt(), gp_Vec(), gp_Vec()

    def eval(self, uv: np.ndarray):
        if self.kind in _ANALYTIC:
            pts, du, dv = _analytic_eval(self.adaptor, self.kind, uv)
            return pts, _cross(np.broadcast_to(du, pts.shape), np.broadcast_to(dv, pts.shape))
        pts = np.empty((len(uv), 3))
        nrm = np.empty((len(uv), 3))
        p, du, dv, d1 = self._p, self._du, self._dv, self.adaptor.D1
        for i, (u, v) in enumerate(uv.tolist()):
            d1(u, v, p, du, dv)
            pts[i] = p.X(), p.Y(), p.Z()
            nrm[i] = du.Crossed(dv).Coord()
        return pts, nrm

    def normals(self, uv: np.ndarray, centre: np.ndarray, span: np.ndarray):
        """Return ``(points, unit outward normals)`` at ``uv``.

        Where ``D1U x D1V`` vanishes (pole, apex), the normal is taken at ``uv``
        moved ever further towards ``centre`` of the UV bounds (``span`` wide).
        """
        pts, nrm = self.eval(uv)
        nrm = np.array(nrm, dtype=np.float64)
        length = np.linalg.norm(nrm, axis=1)
        floor = 1e-9 * max(float(length.max()) if len(length) else 0.0, 1e-300)
        for step in (1e-7, 1e-5, 1e-3, 1e-2, None):
            bad = ~(length > floor)
            if not bad.any():
                break
            if step is None:  # give up: any unit vector beats a zero one
                nrm[bad], length[bad] = (0.0, 0.0, 1.0), 1.0
                break
            nrm[bad] = self.eval(uv[bad] + step * (centre - uv[bad]) + step * 1e-3 * span)[1]
            length[bad] = np.linalg.norm(nrm[bad], axis=1)
        nrm /= length[:, None]
        return np.asarray(pts, dtype=np.float64), -nrm if self.flip else nrm


def _sample_face(rng, face, count: int, info: FaceGeometry | None = None, mesh: FaceTriangulation | None = None):
    """Sample ``count`` points on one (meshed) face; return ``(points, normals)``.

    ``info`` is the face's shared geometry (its adaptor and bounds; the meshed copy's face has the same
    surface and parameters), ``mesh`` its triangulation's arrays; both made here when not given."""
    umin, umax, vmin, vmax = BRepTools.UVBounds_s(face) if info is None else info.bounds
    lo, hi = np.array([umin, vmin]), np.array([umax, vmax])
    classifier = None  # made on first need: most faces never ask it
    ev = _FaceEval(face, None if info is None else info.adaptor)
    tris = _uv_triangles(face, ev.kind, mesh)
    sources = ([tris] if tris is not None else []) + [np.stack([lo, hi])]
    kept: list[np.ndarray] = []
    need = count
    for src in sources:
        for _ in range(_MAX_ROUNDS):
            if need <= 0:
                break
            cand, check = _candidates(rng, src, max(8, int(need * 1.2) + 4))
            ok = ~check
            if check.any():
                if classifier is None:
                    classifier = BRepTopAdaptor_FClass2d(face, _CLASS_TOL)
                perform = classifier.Perform
                ok[check] = [perform(gp_Pnt2d(u, v)) in (TopAbs_IN, TopAbs_ON) for u, v in cand[check].tolist()]
            good = cand[ok][:need]
            kept.append(good)
            need -= len(good)
    uv = np.concatenate(kept) if kept else np.empty((0, 2))
    if need > 0:  # pathological face: recycle accepted points, else mesh nodes
        pool = uv if len(uv) else (tris[0].reshape(-1, 2) if tris else (lo + hi)[None] / 2)
        uv = np.concatenate([uv, pool[np.arange(need) % len(pool)]])
    return ev.normals(uv, (lo + hi) / 2, hi - lo)


def sample_surface(shape, point_count: int = 2048, seed: int = 0, *, meshed=None,
                   geometry: SolidGeometry | None = None,
                   triangulations: list[FaceTriangulation | None] | None = None) -> PointCloud:
    """Sample points uniformly over the surface of a B-Rep shape.

    Args:
        shape: A cadquery ``Shape``/``Workplane`` or an OCP ``TopoDS_Shape``
            (usually a solid). It is not modified.
        point_count: Total number of points ``N``.
        seed: Seed for ``numpy.random.default_rng``; same shape and seed give
            byte-identical output.
        meshed: The shape's :func:`cadforge.geometry.tessellation.triangulated_copy`, when the caller
            already has one (the pipeline shares it with the views); made here otherwise.
        geometry: The shape's :func:`cadforge.geometry.face_geometry.solid_geometry` (face areas,
            adaptors, bounds), when the caller has it (the pipeline shares it with the B-Rep records
            and the text); made here otherwise. Either way the cloud is the same.
        triangulations: ``face_triangulations(meshed, face_map(meshed))``, when the caller has read them
            with ``meshed`` (the pipeline shares them with the mesh); read here otherwise.

    Returns:
        A :class:`PointCloud` ordered by face id, then by sample order.

    Raises:
        ValueError: If ``point_count`` is negative or the shape has no faces.
    """
    if point_count < 0:
        raise ValueError("point_count must be >= 0")
    src = to_topods(shape)
    geo = geometry if geometry is not None else solid_geometry(src)
    if not geo.faces:
        raise ValueError("shape has no faces")
    counts = _allocate(np.array([abs(f.area) for f in geo.faces]), int(point_count))
    work = to_topods(triangulated_copy(src) if meshed is None else meshed)
    faces = face_map(work)
    if len(faces) != len(geo.faces):  # copy changed the topology: should not happen
        raise ValueError("the meshed copy has other faces than the shape")
    if triangulations is None:
        meshes = iter(face_triangulations(work, [f for f, n in zip(faces, counts) if n > 0]))
    elif len(triangulations) != len(faces):
        raise ValueError(f"{len(triangulations)} triangulations for {len(faces)} faces")
    else:  # a face's triangulation does not depend on which other faces are read with it
        meshes = iter([t for t, n in zip(triangulations, counts) if n > 0])
    rng = np.random.default_rng(seed)
    pts, nrm, ids = [], [], []
    for fid, (face, n) in enumerate(zip(faces, counts)):
        if n <= 0:
            continue
        p, q = _sample_face(rng, face, int(n), geo.faces[fid], next(meshes))
        pts.append(p)
        nrm.append(q)
        ids.append(np.full(len(p), fid, dtype=np.int32))
    if not pts:
        empty = np.empty((0, 3), dtype=np.float32)
        return PointCloud(empty, empty.copy(), np.empty(0, dtype=np.int32))
    normals = np.concatenate(nrm)
    normals = (normals / np.linalg.norm(normals, axis=1, keepdims=True)).astype(np.float32)
    return PointCloud(
        points=np.ascontiguousarray(np.concatenate(pts), dtype=np.float32),
        normals=np.ascontiguousarray(normals),
        face_ids=np.concatenate(ids),
    )


def _write_npz_deterministic(fh, arrays: dict) -> None:
    """Like ``np.savez_compressed`` but with fixed zip timestamps, so equal arrays give equal bytes."""
    import io
    import zipfile

    with zipfile.ZipFile(fh, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for key, arr in arrays.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.ascontiguousarray(arr), allow_pickle=False)
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, buf.getvalue())


def write_pointcloud_npz(
    path, cloud: PointCloud, normals: bool = True, face_ids: bool = True, *, atomic: bool = True
) -> None:
    """Write a point cloud to a compressed ``.npz`` file atomically and durably.

    The archive goes through :func:`cadforge.fsio.atomic_write` (a temporary file in the
    destination folder, fsynced, moved into place with ``os.replace``, the folder fsynced).

    Args:
        path: Destination file path (written exactly as given).
        cloud: The cloud to write.
        normals: Include the ``normals`` array.
        face_ids: Include the ``face_ids`` array.
        atomic: Write a fsynced temporary file and rename it into place. The release
            pipeline passes False: it writes into a staging folder that it fsyncs and renames
            as a whole when it commits the sample.
    """
    path = os.fspath(path)
    arrays = {"points": np.asarray(cloud.points, dtype=np.float32)}
    if normals:
        arrays["normals"] = np.asarray(cloud.normals, dtype=np.float32)
    if face_ids:
        arrays["face_ids"] = np.asarray(cloud.face_ids, dtype=np.int32)
    if not atomic:
        with open(path, "wb") as fh:
            _write_npz_deterministic(fh, arrays)
        return
    from cadforge.fsio import atomic_write

    with atomic_write(path, "wb") as fh:
        _write_npz_deterministic(fh, arrays)


def export_pointcloud(part: Part, path: str | os.PathLike, point_count: int = 2048, normals: bool = True,
                      face_ids: bool = True, seed: int = 0) -> Path:
    """Build a part, sample its surface and write ``points`` / ``normals`` / ``face_ids`` to an npz."""
    cloud = sample_surface(part.build(), point_count=point_count, seed=seed)
    write_pointcloud_npz(path, cloud, normals=normals, face_ids=face_ids)
    return Path(path)
