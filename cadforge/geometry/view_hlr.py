"""Hidden-line removal on a solid's triangulation, in numpy (the polygonal route of the views).

The lines of a view are the *drawn B-rep edges* (every edge except degenerated ones and those
whose two faces join with G2 or better continuity, such as the seam of a cylinder: the edges that
``HLRBRep_PolyAlgo`` reports as sharp or ``Rg1`` lines) and the *outlines* of the mesh (mesh edges
between a triangle facing the camera and one facing away). Edges follow their polygons on the
triangulation and outlines are mesh edges, so every line lies on the meshed surface.

A line is visible where no triangle facing the camera lies in front of it (back faces never hide
anything on a closed solid). Lines are sampled every :data:`COARSE_PX` pixels; each sample is
tested against the front triangles that overlap its cell of a :data:`CELL_PX` grid (a
point-in-triangle test, then a depth comparison with a small tolerance); where visibility changes
between two samples, bisection finds the change to within a pixel. Runs of visible points are the
visible polylines. Everything per view is vectorised; the mesh is read once per shape
(:func:`line_mesh`), its triangles in bulk through OCCT's STL writer.

Results depend only on the triangulation and the view, so they are deterministic.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.GeomAbs import GeomAbs_G2
from OCP.StlAPI import StlAPI_Writer
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE
from OCP.TopExp import TopExp, TopExp_Explorer
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS, TopoDS_Shape
from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape, TopTools_IndexedMapOfShape

__all__ = ["LineMesh", "line_mesh", "visible_polylines", "visible_polylines_of_views"]

WELD_REL = 1e-6  # STL corners closer than this x radius (per coordinate grid) are one node
DEPTH_REL = 1e-3  # a triangle hides a point only if nearer by more than this x radius
CELL_PX = 4.0  # grid cell of the occlusion query, in pixels
EDGE_ON = 1e-3  # triangles within this (cosine) of edge-on face neither toward nor away
MARGIN_PX = 0.01  # a point this close outside a nearer front triangle is hidden too (float noise)
COARSE_PX = 4.0  # spacing of the visibility samples along a line, in pixels
_STL_RECORD = np.dtype([("normal", "<f4", (3,)), ("corners", "<f4", (3, 3)), ("attr", "<u2")])


@dataclass(frozen=True)
class LineMesh:
    """What hidden-line removal needs of a triangulated shape (model units, relative to a centre).

    Attributes:
        corners: ``(m, 3, 3)`` triangle corners, counter-clockwise seen from outside.
        normals: ``(m, 3)`` outward triangle normals (not normalised).
        edge_points: Points of the drawn B-rep edges' polylines, concatenated, ``(k, 3)``.
        edge_starts: ``(e + 1,)`` offsets of each polyline in ``edge_points``.
        fold_points: ``(f, 2, 3)`` end points of the mesh edges shared by exactly two triangles.
        fold_tris: ``(f, 2)`` the two triangles of each such mesh edge.
        radius: The bounding-sphere radius (sets the depth tolerance).
    """

    corners: np.ndarray
    normals: np.ndarray
    edge_points: np.ndarray
    edge_starts: np.ndarray
    fold_points: np.ndarray
    fold_tris: np.ndarray
    radius: float


def _stl_corners(shape: TopoDS_Shape) -> np.ndarray:
    """All triangles of a triangulated shape, ``(m, 3, 3)`` float64, through a binary STL file.

    OCCT's writer applies face locations and orientations in C++, far faster than reading the
    nodes one call at a time from Python.
    """
    fd, name = tempfile.mkstemp(suffix=".stl")
    os.close(fd)
    try:
        writer = StlAPI_Writer()
        writer.ASCIIMode = False
        if not writer.Write(shape, name):
            raise ValueError("shape has no triangulated face")
        records = np.fromfile(name, dtype=_STL_RECORD, offset=84)
    finally:
        os.unlink(name)
    if len(records) == 0:
        raise ValueError("shape has no triangulated face")
    return records["corners"].astype(np.float64)


def _drawn(edge: TopoDS_Shape, faces: list[TopoDS_Shape]) -> bool:
    """Whether a B-rep edge is drawn: not degenerated, and not a G2-or-smoother join (seams)."""
    if BRep_Tool.Degenerated_s(edge):
        return False
    if len(faces) == 2:
        return int(BRep_Tool.Continuity_s(edge, faces[0], faces[1])) < int(GeomAbs_G2)
    if len(faces) == 1 and BRep_Tool.IsClosed_s(edge, faces[0]):
        return int(BRep_Tool.Continuity_s(edge, faces[0], faces[0])) < int(GeomAbs_G2)
    return True


def _edge_polylines(shape: TopoDS_Shape, face_map: TopTools_IndexedMapOfShape
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points of the drawn edges' polylines (their polygons on their first triangulated face), and
    the keys :func:`_pair_keys` of the face pairs that an edge which is not drawn joins smoothly."""
    ancestors = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(shape, TopAbs_EDGE, TopAbs_FACE, ancestors)
    chunks: list[np.ndarray] = []
    starts = [0]
    smooth: list[tuple[int, int]] = []
    loc = TopLoc_Location()
    for i in range(1, ancestors.Extent() + 1):
        edge = TopoDS.Edge_s(ancestors.FindKey(i))
        around = ancestors.FindFromIndex(i)  # (iterating a TopTools list from Python is slow)
        faces = [TopoDS.Face_s(around.First())] if around.Size() else []
        if around.Size() > 1 and not around.Last().IsSame(around.First()):
            faces.append(TopoDS.Face_s(around.Last()))
        if not faces or not _drawn(edge, faces):
            if len(faces) == 2:
                smooth.append((face_map.FindIndex(faces[0]), face_map.FindIndex(faces[1])))
            continue
        for face in faces:
            tri = BRep_Tool.Triangulation_s(face, loc)
            poly = None if tri is None else BRep_Tool.PolygonOnTriangulation_s(edge, tri, loc)
            if poly is None:
                continue
            ids = poly.Nodes()
            pts = [tri.Node(ids.Value(k)).Coord() for k in range(ids.Lower(), ids.Upper() + 1)]
            if len(pts) >= 2:
                chunk = np.array(pts, dtype=np.float64)
                if not loc.IsIdentity():
                    trsf = loc.Transformation()
                    matrix = np.array([[trsf.Value(r, c) for c in range(1, 5)] for r in range(1, 4)])
                    chunk = chunk @ matrix[:, :3].T + matrix[:, 3]
                chunks.append(chunk)
                starts.append(starts[-1] + len(chunk))
            break
    points = np.concatenate(chunks) if chunks else np.zeros((0, 3))
    pairs = np.array(smooth, dtype=np.int64).reshape(-1, 2)
    return points, np.asarray(starts, dtype=np.int64), _pair_keys(pairs[:, 0], pairs[:, 1])


def _pair_keys(f1: np.ndarray, f2: np.ndarray) -> np.ndarray:
    """One integer per unordered pair of face indices."""
    return np.minimum(f1, f2) * (1 << 31) + np.maximum(f1, f2)


def _face_ids(shape: TopoDS_Shape, face_map: TopTools_IndexedMapOfShape, count: int) -> np.ndarray:
    """The face (index in ``face_map``) of each triangle in the STL writer's order, or -1s if unsure."""
    ids, sizes = [], []
    explorer = TopExp_Explorer(shape, TopAbs_FACE)
    loc = TopLoc_Location()
    while explorer.More():
        face = TopoDS.Face_s(explorer.Current())
        tri = BRep_Tool.Triangulation_s(face, loc)
        ids.append(face_map.FindIndex(face))
        sizes.append(0 if tri is None else tri.NbTriangles())
        explorer.Next()
    if sum(sizes) != count:
        return np.full(count, -1, dtype=np.int64)
    return np.repeat(np.asarray(ids, dtype=np.int64), sizes)


def _folds(corners: np.ndarray, face: np.ndarray, smooth: np.ndarray, radius: float
           ) -> tuple[np.ndarray, np.ndarray]:
    """Mesh edges shared by exactly two triangles of one face or of two faces joined smoothly (keys
    ``smooth``); corners are welded by position, so seams are crossed. Other mesh edges between
    faces lie on drawn B-rep edges."""
    grid = np.rint(corners.reshape(-1, 3) / (WELD_REL * radius)).astype(np.int64)
    grid = np.clip(grid, -(1 << 20) + 1, (1 << 20) - 1) + (1 << 20)
    keys = (grid[:, 0] << 42) | (grid[:, 1] << 21) | grid[:, 2]
    _, first, weld = np.unique(keys, return_index=True, return_inverse=True)
    w = weld.reshape(-1, 3)
    a, b = w.reshape(-1), w[:, [1, 2, 0]].reshape(-1)
    corner_a = np.arange(a.size)  # flat corner index of each mesh edge's start
    corner_b = (corner_a // 3) * 3 + (corner_a + 1) % 3
    ok = a != b
    a, b, corner_a, corner_b = a[ok], b[ok], corner_a[ok], corner_b[ok]
    key = np.minimum(a, b) * (len(first) + 1) + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    key = key[order]
    run_start = np.concatenate([[0], np.flatnonzero(np.diff(key)) + 1])
    run_len = np.diff(np.concatenate([run_start, [len(key)]]))
    pairs = run_start[run_len == 2]
    f1, f2 = face[corner_a[order[pairs]] // 3], face[corner_a[order[pairs + 1]] // 3]
    pairs = pairs[(f1 == f2) | np.isin(_pair_keys(f1, f2), smooth)]
    flat = corners.reshape(-1, 3)
    fold_points = np.stack([flat[corner_a[order[pairs]]], flat[corner_b[order[pairs]]]], axis=1)
    fold_tris = np.column_stack([corner_a[order[pairs]] // 3, corner_a[order[pairs + 1]] // 3])
    return fold_points, fold_tris


def line_mesh(shape: TopoDS_Shape, centre: np.ndarray, radius: float) -> LineMesh:
    """Read the triangles, drawn edges and mesh adjacency of a triangulated shape.

    Raises:
        ValueError: If no face of the shape is triangulated.
    """
    centre = np.asarray(centre, dtype=np.float64)
    corners = _stl_corners(shape) - centre
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    face_map = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_FACE, face_map)
    edge_points, edge_starts, smooth = _edge_polylines(shape, face_map)
    fold_points, fold_tris = _folds(corners, _face_ids(shape, face_map, len(corners)), smooth, radius)
    return LineMesh(corners, normals, edge_points - centre, edge_starts, fold_points, fold_tris, radius)


def _covered_cells(cu: np.ndarray, cv: np.ndarray, gx: int) -> tuple[np.ndarray, np.ndarray]:
    """(triangle, cell) pairs of the unit grid cells each triangle (corners ``cu``, ``cv``) overlaps.

    Row by row: the triangle's extent in a row is that of its edges clipped to the row's band,
    so long thin triangles do not claim their whole bounding box.
    """
    vmin, vmax = cv.min(axis=1), cv.max(axis=1)
    r0 = np.floor(vmin).astype(np.int64)
    nrow = np.floor(vmax).astype(np.int64) - r0 + 1
    tri = np.repeat(np.arange(len(cu)), nrow)
    row = r0[tri] + np.arange(len(tri)) - np.repeat(np.cumsum(nrow) - nrow, nrow)
    lo = np.maximum(row, vmin[tri])[:, None]
    hi = np.minimum(row + 1, vmax[tri])[:, None]
    ua, va = cu[tri], cv[tri]
    du, dv = ua[:, [1, 2, 0]] - ua, cv[tri][:, [1, 2, 0]] - va
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - va) / dv, (hi - va) / dv
    flat = dv == 0
    tmin = np.where(flat, 0.0, np.clip(np.minimum(t1, t2), 0.0, 1.0))
    tmax = np.where(flat, 1.0, np.clip(np.maximum(t1, t2), 0.0, 1.0))
    hit = np.where(flat, (va >= lo) & (va <= hi), (np.maximum(t1, t2) >= 0) & (np.minimum(t1, t2) <= 1))
    ends = np.stack([ua + tmin * du, ua + tmax * du])
    left = np.where(hit, ends.min(axis=0), np.inf).min(axis=1)
    right = np.where(hit, ends.max(axis=0), -np.inf).max(axis=1)
    c0 = np.floor(left).astype(np.int64)
    ncol = np.maximum(np.floor(right).astype(np.int64) - c0 + 1, 0)
    out_tri = np.repeat(tri, ncol)
    col = np.repeat(c0, ncol) + np.arange(len(out_tri)) - np.repeat(np.cumsum(ncol) - ncol, ncol)
    return out_tri, np.repeat(row, ncol) * gx + col


class _Occluders:
    """The front triangles of all views, binned on one grid per view for point queries (pixels)."""

    def __init__(self, tri: np.ndarray, view: np.ndarray, views: int, half: float, eps: float) -> None:
        tu, tv, tz = tri[..., 0], tri[..., 1], tri[..., 2]
        self.origin, self.eps = -half, eps
        self.gx = int(2.0 * half // CELL_PX) + 1
        self.cells = self.gx * self.gx
        tri_of, cell = _covered_cells((tu - self.origin) / CELL_PX, (tv - self.origin) / CELL_PX, self.gx)
        cell = cell + view[tri_of] * self.cells
        order = np.argsort(cell, kind="stable")
        self.tri = tri_of[order]
        self.start = np.concatenate([[0], np.cumsum(np.bincount(cell, minlength=self.cells * views))])
        e1u, e1v, e2u, e2v = tu[:, 1] - tu[:, 0], tv[:, 1] - tv[:, 0], tu[:, 2] - tu[:, 0], tv[:, 2] - tv[:, 0]
        det = e1u * e2v - e1v * e2u
        # barycentric margins: MARGIN_PX pixels outside each side still counts as inside
        side = np.hypot(tu[:, [1, 2, 0]] - tu, tv[:, [1, 2, 0]] - tv)  # sides 01, 12, 20
        margin = MARGIN_PX * side / np.abs(det)[:, None]
        self.coef = np.column_stack([tu[:, 0], tv[:, 0], e1u, e1v, e2u, e2v, 1.0 / det, tz[:, 0],
                                     tz[:, 1] - tz[:, 0], tz[:, 2] - tz[:, 0], margin[:, 2], margin[:, 0],
                                     margin[:, 1]])

    def hidden(self, q: np.ndarray, view: np.ndarray) -> np.ndarray:
        """Whether each point (u, v, depth) lies inside a front triangle of its view nearer than
        itself by more than ``eps``."""
        out = np.zeros(len(q), dtype=bool)
        grid = np.clip((q[:, :2] - self.origin) // CELL_PX, 0, self.gx - 1).astype(np.int64)
        cell = grid[:, 1] * self.gx + grid[:, 0] + view * self.cells
        first = self.start[cell]
        n = self.start[cell + 1] - first
        pt = np.repeat(np.arange(len(q)), n)
        if len(pt) == 0:
            return out
        c = self.coef[self.tri[np.repeat(first - (np.cumsum(n) - n), n) + np.arange(len(pt))]]
        qp = q[pt]
        du, dv = qp[:, 0] - c[:, 0], qp[:, 1] - c[:, 1]
        b1 = (du * c[:, 5] - dv * c[:, 4]) * c[:, 6]
        b2 = (c[:, 2] * dv - c[:, 3] * du) * c[:, 6]
        inside = (b1 >= -c[:, 10]) & (b2 >= -c[:, 11]) & (b1 + b2 <= 1.0 + c[:, 12])
        b1, b2 = np.clip(b1, 0.0, 1.0), np.clip(b2, 0.0, 1.0)  # depth of the triangle's nearest point:
        b2 = np.minimum(b2, 1.0 - b1)  # planes of steep triangles are not extrapolated into the margin
        nearer = c[:, 7] + b1 * c[:, 8] + b2 * c[:, 9] > qp[:, 2] + self.eps
        out[pt[inside & nearer]] = True
        return out


def _segments(mesh: LineMesh, front: np.ndarray, frames: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Projected segments (starts, ends, chain id, view) of the drawn edges and each view's outlines,
    view by view."""
    pts, starts = mesh.edge_points, mesh.edge_starts
    inner = np.ones(max(len(pts) - 1, 0), dtype=bool)
    inner[starts[1:-1] - 1] = False  # no segment from one polyline to the next
    lengths = np.diff(starts)
    chains, views = len(lengths), len(frames)
    chain = np.repeat(np.arange(chains), lengths - 1)
    ft = mesh.fold_tris
    oview, fold = np.nonzero((front[ft[:, 0]] != front[ft[:, 1]]).T)
    outline = mesh.fold_points[fold]
    a = np.concatenate([(pts[:-1][inner] @ frames).reshape(-1, 3),
                        np.matmul(outline[:, 0, None], frames[oview])[:, 0]])
    b = np.concatenate([(pts[1:][inner] @ frames).reshape(-1, 3),
                        np.matmul(outline[:, 1, None], frames[oview])[:, 0]])
    view = np.concatenate([np.repeat(np.arange(views), len(chain)), oview])
    chain = np.concatenate([(chain + chains * np.arange(views)[:, None]).reshape(-1),
                            chains * views + np.arange(len(oview))])
    order = np.argsort(view, kind="stable")
    return a[order], b[order], chain[order], view[order]


def _refine(occ: _Occluders, a: np.ndarray, b: np.ndarray, view: np.ndarray, seg: np.ndarray,
            lo: np.ndarray, hi: np.ndarray, vis_lo: np.ndarray, length: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    """Bisect visibility changes between parameters ``lo`` and ``hi`` of segments to within a pixel."""
    while len(seg):
        active = (hi - lo) * length[seg] > 1.0
        if not active.any():
            break
        mid = 0.5 * (lo + hi)
        vis_mid = ~occ.hidden(a[seg] + mid[:, None] * (b[seg] - a[seg]), view[seg])
        same = vis_mid == vis_lo
        lo = np.where(active & same, mid, lo)
        hi = np.where(active & ~same, mid, hi)
    return lo, hi


def visible_polylines(mesh: LineMesh, x: np.ndarray, y: np.ndarray, d: np.ndarray,
                      scale: float) -> list[np.ndarray]:
    """The visible lines of one view: :func:`visible_polylines_of_views` for one frame."""
    return visible_polylines_of_views(mesh, [(x, y, d)], scale)[0]


def visible_polylines_of_views(mesh: LineMesh, frames: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
                               scale: float) -> list[list[np.ndarray]]:
    """The visible lines of several views at once (one vectorised pass for all of them).

    Args:
        mesh: The shape's :class:`LineMesh`.
        frames: Per view the orthonormal image axes ``x``, ``y`` and the unit direction ``d`` toward
            the camera.
        scale: Pixels per model unit (sampling and tolerances are in pixels).

    Returns:
        Per view, polylines as ``(n, 2)`` arrays ``(p . x, p . y)`` in model units, relative to the
        centre.
    """
    views = len(frames)
    proj = np.stack([np.column_stack(f) for f in frames]) * scale  # (views, 3, 3): u, v, depth
    dirs = np.stack([f[2] for f in frames])
    front = mesh.normals @ dirs.T > EDGE_ON * np.linalg.norm(mesh.normals, axis=1)[:, None]
    a, b, chain, sview = _segments(mesh, front, proj)
    out: list[list[np.ndarray]] = [[] for _ in range(views)]
    if len(a) == 0:
        return out
    tview, tri = np.nonzero(front.T)
    corners = np.matmul(mesh.corners[tri], proj[tview])  # (t, 3, 3) projected corners
    tu, tv = corners[..., 0], corners[..., 1]
    area = (tu[:, 1] - tu[:, 0]) * (tv[:, 2] - tv[:, 0]) - (tv[:, 1] - tv[:, 0]) * (tu[:, 2] - tu[:, 0])
    keep = np.abs(area) > 1e-9
    occ = _Occluders(corners[keep], tview[keep], views, mesh.radius * scale + 2.0,
                     DEPTH_REL * mesh.radius * scale)
    length = np.hypot(b[:, 0] - a[:, 0], b[:, 1] - a[:, 1])
    n = np.maximum(1, np.ceil(length / COARSE_PX)).astype(np.int64)
    seg = np.repeat(np.arange(len(a)), n + 1)  # samples k = 0..n of every segment
    k = np.arange(len(seg)) - np.repeat(np.cumsum(n + 1) - (n + 1), n + 1)
    t = k / n[seg]
    vis = ~occ.hidden(a[seg] + t[:, None] * (b[seg] - a[seg]), sview[seg])
    change = np.flatnonzero((seg[1:] == seg[:-1]) & (vis[1:] != vis[:-1]))
    cseg = seg[change]
    lo, hi = _refine(occ, a, b, sview, cseg, t[change], t[change + 1], vis[change], length)
    # the points of each chain in order: segment starts, chain ends and both sides of each change
    last = np.ones(len(a), dtype=bool)
    last[:-1] = chain[1:] != chain[:-1]
    node = (k == 0) | ((k == n[seg]) & last[seg])
    all_seg = np.concatenate([seg[node], cseg, cseg])
    all_t = np.concatenate([t[node], lo, hi])
    all_vis = np.concatenate([vis[node], vis[change], ~vis[change]])
    order = np.lexsort((all_t, all_seg))
    all_seg, all_t, all_vis = all_seg[order], all_t[order], all_vis[order]
    pchain = chain[all_seg]
    start = all_vis.copy()
    start[1:] &= ~all_vis[:-1] | (pchain[1:] != pchain[:-1])
    keep_seg, keep_t = all_seg[all_vis], all_t[all_vis]
    pts = (a[keep_seg, :2] + keep_t[:, None] * (b[keep_seg, :2] - a[keep_seg, :2])) / scale
    cuts = np.flatnonzero(start[all_vis])
    run_view = sview[keep_seg[cuts]]
    for poly, view in zip(np.split(pts, cuts[1:]), run_view.tolist()):
        if len(poly) >= 2:
            out[view].append(poly)
    return out
