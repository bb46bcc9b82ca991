"""Canonical line-drawing views of a solid via OpenCASCADE hidden-line removal.

Eight fixed views (six axis views, two isometric views) are rendered as black-on-white
PNG line drawings of the *visible* lines only: sharp edges, boundaries of smooth (G1)
edges such as fillet boundaries, and outlines (silhouettes) of curved faces. Hidden
lines are removed by ``HLRBRep_PolyAlgo`` (on a triangulation; default, fast and
robust) or ``HLRBRep_Algo`` (exact; much slower on filleted/free-form parts). A third,
experimental route (``route="mesh"``) finds the lines ``HLRBRep_PolyAlgo`` draws with
vectorised point-in-triangle and depth tests on the same triangulation
(:mod:`cadforge.geometry.view_hlr`); its views look the same, not pixel for pixel.

Framing rule, identical for all views and parts: the bounding sphere (centre = centre
of the tight axis-aligned bounding box, radius = half its diagonal) fills the frame
with a fixed margin, ``scale = size * (1 - 2 * margin) / (2 * radius)`` pixels per
model unit; the sphere centre maps to the image centre; image y points down. All
eight views of a part therefore share one scale, whatever the part's orientation.

View conventions (``direction`` points from the part toward the camera; the
image x axis is ``up x direction``, the on-screen up axis ``direction x x``)::

    file                        direction    up   image x axis
    00_pos_x.png                (+1, 0, 0)   +Z   +Y
    01_neg_x.png                (-1, 0, 0)   +Z   -Y
    02_pos_y.png                (0, +1, 0)   +Z   -X
    03_neg_y.png                (0, -1, 0)   +Z   +X
    04_pos_z_top.png            (0, 0, +1)   +Y   +X
    05_neg_z_bottom.png         (0, 0, -1)   +Y   -X  (mirror image of the top view)
    06_iso_posx_posy_posz.png   (1, 1, 1)    +Z   (-1, 1, 0) / sqrt(2)
    07_iso_negx_negy_posz.png   (-1, -1, 1)  +Z   (1, -1, 0) / sqrt(2)
"""

from __future__ import annotations

import math
import os
import struct
import zlib
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
from OCP.Bnd import Bnd_Box
from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve
from OCP.BRepBndLib import BRepBndLib
from OCP.GCPnts import GCPnts_QuasiUniformDeflection
from OCP.GeomAbs import GeomAbs_Line
from OCP.gp import gp_Ax2, gp_Dir, gp_Pnt, gp_Trsf, gp_Vec
from OCP.HLRAlgo import HLRAlgo_Projector
from OCP.HLRBRep import HLRBRep_Algo, HLRBRep_HLRToShape, HLRBRep_PolyAlgo, HLRBRep_PolyHLRToShape
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_VERTEX
from OCP.TopExp import TopExp_Explorer
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS, TopoDS_Shape
from PIL import Image, ImageDraw

from cadforge.geometry.hlr_segments import segment_points
from cadforge.geometry.tessellation import geometric_box, mesh_in_place, to_topods, triangulated_copy
from cadforge.geometry.view_hlr import line_mesh, visible_polylines_of_views
from cadforge.geometry.view_set import VIEW_NAMES, Vec3, view_directions

__all__ = ["VIEW_NAMES", "view_directions", "bounding_sphere", "project_visible_edges",
           "render_views"]

CURVE_REL_DEFLECTION = 0.001  # exact algorithm: curve chordal error / sphere radius
ROUTES = ("polyalgo", "mesh")  # hidden-line removal on the triangulation (render_views(route=...))


def _tight_box(meshed: TopoDS_Shape) -> np.ndarray:
    """Tight axis-aligned box of a triangulated shape, fast in common cases.

    ``BRepBndLib.AddOptimal`` is exact but slow on fillets and free-form faces
    (~0.3 s on a filleted part). Mesh nodes give an inner bound, per-face geometric
    boxes an outer bound. Only faces sticking out of the global inner bound can set
    the extremes; a face whose outer and inner boxes agree is settled, only the
    rest go through ``AddOptimal``.
    """
    def optimal(shape: TopoDS_Shape) -> np.ndarray:
        box = Bnd_Box()
        BRepBndLib.AddOptimal_s(shape, box, False, False)
        if box.IsVoid():
            raise ValueError("shape has an empty bounding box")
        return np.array(box.Get(), dtype=float)

    faces = []  # (face, outer box, inner box or None)
    explorer = TopExp_Explorer(meshed, TopAbs_FACE)
    while explorer.More():
        face = TopoDS.Face_s(explorer.Current())
        explorer.Next()
        outer, inner = geometric_box(face), None
        if BRep_Tool.Triangulation_s(face, TopLoc_Location()) is not None:
            inner = geometric_box(face, True)
            inner = None if inner.IsVoid() else np.array(inner.Get())
        if not outer.IsVoid():
            faces.append((face, np.array(outer.Get()), inner))
    if not faces:  # wires, edges or vertices only
        return optimal(meshed)
    inners = np.array([f[2] for f in faces if f[2] is not None]).reshape(-1, 6)
    lo, hi = inners[:, :3].min(axis=0, initial=np.inf), inners[:, 3:].max(axis=0, initial=-np.inf)
    outers = np.array([f[1] for f in faces])
    eps = 1e-6 * np.linalg.norm(outers[:, 3:].max(axis=0) - outers[:, :3].min(axis=0))
    box = np.concatenate([lo, hi])
    for face, outer, inner in faces:
        if np.all(outer[:3] >= lo - eps) and np.all(outer[3:] <= hi + eps):
            continue  # cannot extend the box
        if inner is None or np.any(np.abs(outer - inner) > eps):
            outer = optimal(face)
        box = np.concatenate([np.minimum(box[:3], outer[:3]), np.maximum(box[3:], outer[3:])])
    return box


def _sphere_of(box: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and radius of the sphere circumscribing an axis-aligned box."""
    radius = 0.5 * float(np.linalg.norm(box[3:] - box[:3]))
    if not math.isfinite(radius) or radius <= 0.0:
        raise ValueError("shape has a degenerate bounding box")
    return 0.5 * (box[:3] + box[3:]), radius


def _prepare(shape: Any, meshed: TopoDS_Shape | None = None) -> tuple[TopoDS_Shape, np.ndarray, float]:
    """Mesh a copy of a shape; return (meshed copy, sphere centre, sphere radius).

    ``meshed`` is an already triangulated copy (:func:`cadforge.geometry.tessellation.triangulated_copy`
    of ``shape``), shared with other exports; without it one is made here. Either way the
    caller's shape is untouched and the result independent of any triangulation it carries."""
    work = triangulated_copy(shape) if meshed is None else to_topods(meshed)
    centre, radius = _sphere_of(_tight_box(work))
    return work, centre, radius


def bounding_sphere(shape: Any) -> tuple[np.ndarray, float]:
    """Return the bounding sphere used by the framing rule.

    Args:
        shape: CadQuery Shape/Workplane or ``TopoDS_Shape``.

    Returns:
        ``(centre, radius)``: centre of the tight axis-aligned bounding box (as
        ``BRepBndLib.AddOptimal`` without tolerances) and half its diagonal.

    Raises:
        ValueError: If the shape is null, empty or degenerate.
    """
    _, centre, radius = _prepare(shape)
    return centre, radius


def _view_frame(direction: Vec3, up: Vec3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the orthonormal (image x, image y, direction) frame of a view."""
    d = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    x = np.cross(np.asarray(up, dtype=float), d)
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("up vector is parallel to the view direction")
    x /= np.linalg.norm(x)
    return x, np.cross(d, x), d


def _edges(compound: TopoDS_Shape | None) -> list[TopoDS_Shape]:
    """List the edges of a (possibly null) HLR result compound."""
    out, explorer = [], TopExp_Explorer()
    if compound is not None and not compound.IsNull():
        explorer.Init(compound, TopAbs_EDGE)
    while explorer.More():
        out.append(explorer.Current())
        explorer.Next()
    return out


def _segments(compound: TopoDS_Shape | None, deflection: float) -> list[list[tuple[float, float]]]:
    """End points of the straight edges of a PolyAlgo result compound.

    The compound's vertices (two per edge, in edge order) are read in bulk from its binary
    form (:func:`cadforge.geometry.hlr_segments.segment_points`); where that layout does not
    apply they are explored one by one, which is faster in Python than visiting every edge."""
    if compound is None or compound.IsNull():
        return []
    bulk = segment_points(compound)
    if bulk is not None:
        return [[(a, b), (c, d)] for (a, b), (c, d) in bulk.tolist()]
    pnt, vertex = BRep_Tool.Pnt_s, TopoDS.Vertex_s
    pts = []
    explorer = TopExp_Explorer(compound, TopAbs_VERTEX)
    while explorer.More():
        pts.append(pnt(vertex(explorer.Current())).Coord()[:2])
        explorer.Next()
    if len(pts) != 2 * compound.NbChildren():  # nested or not one segment per edge
        return [_edge_points(e, deflection) for e in _edges(compound)]
    return [[pts[i], pts[i + 1]] for i in range(0, len(pts), 2)]


def _edge_points(edge: TopoDS_Shape, deflection: float) -> list[tuple[float, float]]:
    """Discretize an HLR output edge (lying in the view plane) into 2D points."""
    curve = BRepAdaptor_Curve(TopoDS.Edge_s(edge))
    first, last = curve.FirstParameter(), curve.LastParameter()
    pts = [curve.Value(first), curve.Value(last)]
    if curve.GetType() != GeomAbs_Line:
        sampler = GCPnts_QuasiUniformDeflection(curve, deflection)
        if sampler.IsDone() and sampler.NbPoints() >= 2:
            pts = [sampler.Value(i) for i in range(1, sampler.NbPoints() + 1)]
    return [(p.X(), p.Y()) for p in pts]


def _chain(pieces: list[list[tuple[float, float]]], tol: float) -> list[np.ndarray]:
    """Join consecutive pieces that share an end point into polylines.

    HLR returns polygonal results as one edge per segment, consecutive but in
    arbitrary orientation; joining them gives clean line joints when drawing. Each piece
    is compared with the ends of the line before it only (in this order: its tail to the
    piece's first point, to its last point; its head to the piece's last, to its first).
    """
    lines: list[deque] = []
    hx = hy = tx = ty = math.inf  # head and tail of the last line (none yet: nothing is near)
    for pts in pieces:
        (ax, ay), (bx, by) = pts[0], pts[-1]
        if abs(tx - ax) <= tol and abs(ty - ay) <= tol:
            line = lines[-1]
            line.extend(pts[1:])
        elif abs(tx - bx) <= tol and abs(ty - by) <= tol:
            line = lines[-1]
            line.extend(reversed(pts[:-1]))
        elif abs(hx - bx) <= tol and abs(hy - by) <= tol:
            line = lines[-1]
            line.extendleft(reversed(pts[:-1]))
        elif abs(hx - ax) <= tol and abs(hy - ay) <= tol:
            line = lines[-1]
            line.extendleft(pts[1:])
        else:
            line = deque(pts)
            lines.append(line)
        (hx, hy), (tx, ty) = line[0], line[-1]
    return [np.asarray(line, dtype=float) for line in lines]


class _HLR:
    """Hidden-line removal prepared once for a shape, queried per view."""

    def __init__(self, shape: Any, exact: bool, deflection: float | None,
                 meshed: TopoDS_Shape | None = None, route: str = "polyalgo") -> None:
        if route not in ROUTES:
            raise ValueError(f"route must be one of {ROUTES}")
        work, self.centre, self.radius = _prepare(shape, meshed)
        self.exact = exact
        self.route = "exact" if exact else route
        self.deflection = deflection if deflection else CURVE_REL_DEFLECTION * self.radius
        if deflection and not exact:
            mesh_in_place(work, deflection)  # refines only if finer than the default mesh
        if self.route == "mesh":
            self.mesh = line_mesh(work, self.centre, self.radius)
            return
        # Centre the copy at the origin: PolyAlgo ignores the projector origin.
        move = gp_Trsf()
        move.SetTranslation(gp_Vec(*(-float(v) for v in self.centre)))
        self.work = work.Moved(TopLoc_Location(move))
        if not exact:
            self.algo = HLRBRep_PolyAlgo()
            self.algo.Load(self.work)

    def visible(self, direction: Vec3, up: Vec3) -> list[np.ndarray]:
        """Return visible polylines for one view, relative to the sphere centre."""
        xdir, _, d = _view_frame(direction, up)
        ax2 = gp_Ax2(gp_Pnt(0.0, 0.0, 0.0), gp_Dir(*map(float, d)), gp_Dir(*map(float, xdir)))
        if self.exact:
            # HLRBRep_Algo gives wrong results when re-projected: one per view.
            algo = HLRBRep_Algo()
            algo.Add(self.work)
            algo.Projector(HLRAlgo_Projector(ax2))
            algo.Update()
            algo.Hide()
            hlr = HLRBRep_HLRToShape(algo)
        else:
            self.algo.Projector(HLRAlgo_Projector(ax2))
            self.algo.Update()
            hlr = HLRBRep_PolyHLRToShape()
            hlr.Update(self.algo)
        # Visible sharp edges, smooth-edge (fillet) boundaries, outlines/silhouettes.
        compounds = (hlr.VCompound(), hlr.Rg1LineVCompound(), hlr.OutLineVCompound())
        if self.exact:
            pieces = [_edge_points(e, self.deflection) for c in compounds for e in _edges(c)]
        else:  # PolyAlgo output consists of straight segments only
            pieces = [seg for c in compounds for seg in _segments(c, self.deflection)]
        return _chain(pieces, 1e-6 * self.radius)

    def visible_views(self, views: list[tuple[Vec3, Vec3]], scale: float) -> list[list[np.ndarray]]:
        """:meth:`visible` for several ``(direction, up)`` views; the mesh route samples every
        ``1 / scale`` model units and does all views in one pass."""
        if self.route != "mesh":
            return [self.visible(direction, up) for direction, up in views]
        return visible_polylines_of_views(self.mesh, [_view_frame(d, up) for d, up in views], scale)


def project_visible_edges(shape: Any, direction: Vec3, up: Vec3, *, exact: bool = False,
                          deflection: float | None = None) -> list[np.ndarray]:
    """Project the visible edges of a shape onto a view plane.

    Visible sharp edges, visible boundaries of smooth edges (fillets) and
    visible outlines/silhouettes are returned; hidden lines are removed.

    Args:
        shape: CadQuery Shape/Workplane or ``TopoDS_Shape``.
        direction: Vector from the part toward the camera.
        up: Vector pointing up in the image (orthogonalised; not parallel to
            ``direction``).
        exact: Use the exact ``HLRBRep_Algo`` instead of ``HLRBRep_PolyAlgo``.
        deflection: Chordal tolerance in model units for meshing (polygonal
            algorithm) and curve discretization (exact algorithm). Defaults to
            a small fraction of the bounding-sphere radius.

    Returns:
        Polylines as ``(n, 2)`` float arrays in model units in the view plane:
        ``(p . x, p . y)`` for a model point ``p``, with ``x = up x direction``
        (normalised, image right) and ``y = direction x x`` (image up).
    """
    hlr = _HLR(shape, exact, deflection)
    x, y, _ = _view_frame(direction, up)
    offset = np.array([hlr.centre @ x, hlr.centre @ y])
    return [poly + offset for poly in hlr.visible(direction, up)]


def _png_bytes(image: Image.Image) -> bytes:
    """An 8-bit grayscale PNG without metadata: every row unfiltered, deflated with zlib's RLE strategy.

    Pillow picks a filter per row by trying all five (a third of a view's time); on black lines on
    white, unfiltered rows with RLE are as small and several times faster. Same bytes for the same
    pixels and zlib."""
    pixels = np.asarray(image, dtype=np.uint8)
    height, width = pixels.shape
    rows = np.zeros((height, width + 1), dtype=np.uint8)  # filter type 0 before each row
    rows[:, 1:] = pixels
    deflate = zlib.compressobj(6, zlib.DEFLATED, 15, 9, zlib.Z_RLE)
    data = deflate.compress(rows.tobytes()) + deflate.flush()

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)  # 8-bit grayscale, no interlace
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", data) + chunk(b"IEND", b"")


def _write_png(image: Image.Image, path: Path, atomic: bool) -> None:
    """Write a PNG (:func:`_png_bytes`); when ``atomic``, durably through :func:`cadforge.fsio.atomic_write`."""
    data = _png_bytes(image)
    if not atomic:
        path.write_bytes(data)
        return
    from cadforge.fsio import atomic_write

    with atomic_write(path, "wb") as fh:
        fh.write(data)


def render_views(shape: Any, out_dir: str | os.PathLike, size: int = 512, margin: float = 0.06,
                 line_width: int = 2, *, exact: bool = False, meshed: TopoDS_Shape | None = None,
                 atomic: bool = True, route: str = "polyalgo") -> list[Path]:
    """Render the eight canonical line-drawing views of a shape as PNGs.

    Args:
        shape: CadQuery Shape/Workplane or ``TopoDS_Shape``.
        out_dir: Output directory (created if missing).
        size: Image width and height in pixels.
        margin: Fraction of ``size`` left free on each side of the bounding sphere:
            ``scale = size * (1 - 2 * margin) / (2 * radius)``.
        line_width: Line width in pixels.
        exact: Use the exact ``HLRBRep_Algo`` instead of ``HLRBRep_PolyAlgo``.
        meshed: The shape's :func:`cadforge.geometry.tessellation.triangulated_copy`, when the caller
            already has one (the pipeline shares it with the point sampler).
        atomic: Write each PNG to a temporary file and rename it into place. The release
            pipeline passes False: its staging folder is renamed into place as a whole.
        route: Hidden-line removal when not ``exact``: ``"polyalgo"`` (``HLRBRep_PolyAlgo``, the
            release's) or ``"mesh"`` (:mod:`cadforge.geometry.view_hlr`; experimental).

    Returns:
        Paths of the PNGs in :data:`VIEW_NAMES` order: 8-bit grayscale (mode ``L``),
        black lines on white, byte-identical for the same input.

    Raises:
        ValueError: For a null/degenerate shape or invalid size/margin/route.
    """
    if size < 1 or not 0.0 <= margin < 0.5 or line_width < 1:
        raise ValueError("invalid size, margin or line_width")
    (out := Path(out_dir)).mkdir(parents=True, exist_ok=True)
    hlr = _HLR(shape, exact, None, meshed, route)
    scale = size * (1.0 - 2.0 * margin) / (2.0 * hlr.radius)
    if exact:
        hlr.deflection = 0.25 / scale  # curve chordal error of ~1/4 pixel
    half = size / 2.0 - 0.5  # image centre in PIL pixel-index coordinates
    paths: list[Path] = []
    views = view_directions()
    for name, lines in zip(views, hlr.visible_views(list(views.values()), scale)):
        image = Image.new("L", (size, size), 255)
        draw = ImageDraw.Draw(image)
        for poly in lines:
            pix = np.column_stack([half + poly[:, 0] * scale, half - poly[:, 1] * scale])
            draw.line(pix.ravel().tolist(), fill=0, width=line_width, joint="curve")
        paths.append(out / name)
        _write_png(image, paths[-1], atomic)
    return paths
