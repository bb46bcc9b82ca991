"""Per-face, per-edge and per-vertex B-Rep records for a dataset sample.

:func:`brep_records` turns an OpenCASCADE shape into a JSON-ready dict (the
``brep.json`` file of a sample): topology counts, one record per face (surface
type, area, centroid, orientation, analytic parameters, loops), one record per
edge (curve type, length, adjacent faces, convexity) and one per vertex.

Ids are the indices of ``TopExp.MapShapes_s`` (1..n -> 0..n-1) for faces,
edges and vertices; the point cloud's ``face_ids`` use the same numbering.
Degenerated edges are kept (cadquery's ``Shape.Edges()`` drops them, so its
list index is not the edge id on shapes with poles or apexes). Adjacency comes
from one pass over each face's wires, which also gives each edge's orientation
in the face (equivalent to ``TopExp.MapShapesAndAncestors_s``).

Conventions:
    * ``edges[j].faces`` lists the distinct adjacent face ids in ascending
      order. A seam edge (the same face on both sides) lists its face once.
    * ``convexity`` is ``"seam"`` for an edge that has one face on both sides:
      a periodic seam (``is_seam``) or a degenerated pole/apex edge
      (``is_degenerated``). ``"boundary"`` means fewer than two faces (open
      shells, free edges). Edges with more than two faces (non-manifold) are
      classified from their first two faces.
    * ``normal`` of a planar face points out of the material (the surface
      normal flipped for reversed faces).
"""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path
from typing import Any

from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Curve2d
from OCP.BRepGProp import BRepGProp
from OCP.BRepTools import BRepTools, BRepTools_WireExplorer
from OCP.GeomAbs import GeomAbs_CurveType as _CT
from OCP.GeomAbs import GeomAbs_SurfaceType as _ST
from OCP.gp import gp_Pnt, gp_Pnt2d, gp_Vec
from OCP.GProp import GProp_GProps
from OCP.TopAbs import (
    TopAbs_EDGE,
    TopAbs_FORWARD,
    TopAbs_REVERSED,
    TopAbs_WIRE,
)
from OCP.TopExp import TopExp, TopExp_Explorer
from OCP.TopoDS import TopoDS
from OCP.TopTools import TopTools_IndexedMapOfShape

from cadforge.geometry.face_geometry import EdgeGeometry, FaceGeometry, SolidGeometry, solid_geometry
from cadforge.geometry.tessellation import to_topods

__all__ = ["SCHEMA_VERSION", "SCHEMA_PATH", "SMOOTH_ANGLE_DEG", "brep_records",
           "load_brep_schema", "validate_brep_records"]

SCHEMA_VERSION = "1.0"
SCHEMA_PATH = Path(__file__).resolve().parents[1] / "schema" / "brep.schema.json"
SMOOTH_ANGLE_DEG = 1.0
"""Edges whose two face normals differ by less than this are ``"smooth"``."""

_SIN_SMOOTH = math.sin(math.radians(SMOOTH_ANGLE_DEG))
_SNAP = 1e-12  # |coordinate| below this is written as 0.0

_SURFACE_TYPES = {
    _ST.GeomAbs_Plane: "plane", _ST.GeomAbs_Cylinder: "cylinder", _ST.GeomAbs_Cone: "cone",
    _ST.GeomAbs_Sphere: "sphere", _ST.GeomAbs_Torus: "torus",
    _ST.GeomAbs_BSplineSurface: "bspline", _ST.GeomAbs_BezierSurface: "bezier",
    _ST.GeomAbs_SurfaceOfRevolution: "revolution",
    _ST.GeomAbs_SurfaceOfExtrusion: "extrusion", _ST.GeomAbs_OffsetSurface: "offset"}
_CURVE_TYPES = {
    _CT.GeomAbs_Line: "line", _CT.GeomAbs_Circle: "circle", _CT.GeomAbs_Ellipse: "ellipse",
    _CT.GeomAbs_BSplineCurve: "bspline", _CT.GeomAbs_BezierCurve: "bezier",
    _CT.GeomAbs_Hyperbola: "hyperbola", _CT.GeomAbs_Parabola: "parabola",
    _CT.GeomAbs_OffsetCurve: "offset"}


# --- small helpers ----------------------------------------
def _num(x: float) -> float:
    """Rounds to 9 significant digits (stable JSON); ``-0.0`` becomes ``0.0``."""
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"non-finite value {x!r} in B-Rep record")
    return float(f"{x:.9g}") + 0.0


def _xyz(v: Any) -> list[float]:
    """Rounds a gp_Pnt/gp_Vec/gp_Dir to ``[x, y, z]``, snapping tiny noise."""
    return [0.0 if abs(c) < _SNAP else _num(c) for c in (v.X(), v.Y(), v.Z())]


class _FaceGeom:
    """One face's shared geometry (:class:`FaceGeometry`) and its normal evaluation."""

    __slots__ = ("info", "face", "surf", "reversed", "bounds")

    def __init__(self, info: FaceGeometry) -> None:
        self.info = info
        self.face = info.face
        self.surf = info.adaptor
        self.reversed = info.reversed
        self.bounds = info.bounds

    def normal(self, u: float, v: float) -> gp_Vec | None:
        """Outward unit normal at ``(u, v)``; nudged inward at singular points."""
        p, du, dv = gp_Pnt(), gp_Vec(), gp_Vec()
        u0, u1, v0, v1 = self.bounds
        for k in range(4):
            if k:  # singular (pole, apex): step towards the middle of the UV box
                f = 1e-6 * 10 ** k
                u += f * (0.5 * (u0 + u1) - u) if math.isfinite(u0 + u1) else 0.0
                v += f * (0.5 * (v0 + v1) - v) if math.isfinite(v0 + v1) else 0.0
            self.surf.D1(u, v, p, du, dv)
            n = du.Crossed(dv)
            mag = n.Magnitude()
            if mag > 1e-12:
                n.Divide(-mag if self.reversed else mag)
                return n
        return None

    def center_normal(self) -> gp_Vec | None:
        """Outward normal at the middle of the face's UV box."""
        u0, u1, v0, v1 = self.bounds
        return self.normal(0.5 * (u0 + u1), 0.5 * (v0 + v1))


# --- records ----------------------------------------
def _face_record(fid: int, fg: _FaceGeom, loops: list[dict]) -> dict:
    """Builds the JSON record of one face."""
    s = fg.surf
    stype = _SURFACE_TYPES.get(fg.info.kind, "other")
    normal = radius = minor = axis = None
    if stype == "plane":
        n = fg.center_normal()
        normal = _xyz(n) if n is not None else None
    elif stype in ("cylinder", "cone", "torus"):
        prim = {"cylinder": s.Cylinder, "cone": s.Cone, "torus": s.Torus}[stype]()
        ax = prim.Position()
        axis = {"origin": _xyz(ax.Location()), "direction": _xyz(ax.Direction())}
        if stype == "cylinder":
            radius = _num(prim.Radius())
        elif stype == "torus":
            radius, minor = _num(prim.MajorRadius()), _num(prim.MinorRadius())
    elif stype == "sphere":
        radius = _num(s.Sphere().Radius())
    return {"id": fid, "surface_type": stype, "area": _num(fg.info.area),
            "centroid": _xyz(fg.info.centroid),
            "orientation": "reversed" if fg.reversed else "forward",
            "normal": normal, "radius": radius, "minor_radius": minor, "axis": axis,
            "loops": loops}


def _face_loops(fid: int, face: Any, edge_map: TopTools_IndexedMapOfShape,
                uses: list[list[tuple[int, Any]]]) -> list[dict]:
    """Lists the loops of ``face`` and records each edge use in ``uses``.

    Loop edge ids follow ``BRepTools_WireExplorer`` (connected order); when it
    does not visit every edge of the wire the stored order is used. A seam
    edge appears twice in its loop (once per orientation).
    """
    outer = BRepTools.OuterWire_s(face)
    loops = []
    exp = TopExp_Explorer(face, TopAbs_WIRE)
    while exp.More():
        wire = TopoDS.Wire_s(exp.Current())
        stored = []
        eexp = TopExp_Explorer(wire, TopAbs_EDGE)
        while eexp.More():
            e = eexp.Current()
            eid = edge_map.FindIndex(e) - 1
            stored.append(eid)
            uses[eid].append((fid, e))
            eexp.Next()
        ordered = []
        wexp = BRepTools_WireExplorer(wire, face)
        while wexp.More():
            ordered.append(edge_map.FindIndex(wexp.Current()) - 1)
            wexp.Next()
        ids = ordered if sorted(ordered) == sorted(stored) else stored
        loops.append({"outer": bool(not outer.IsNull() and wire.IsSame(outer)),
                      "edge_ids": ids})
        exp.Next()
    return loops


def _convexity(edge: Any, use1: tuple[int, Any], use2: tuple[int, Any],
               faces: list[_FaceGeom]) -> str:
    """Classifies a manifold edge between two different faces.

    At the edge midpoint, ``(n1 x n2) . t`` with the outward normals of the
    two faces and the tangent oriented as the edge runs in the first face is
    positive for a convex edge (material angle < 180 deg) and negative for a
    concave one; normals within ``SMOOTH_ANGLE_DEG`` give ``"smooth"``.
    """
    curve = BRepAdaptor_Curve(edge)
    t = 0.5 * (curve.FirstParameter() + curve.LastParameter())
    p, tan = gp_Pnt(), gp_Vec()
    curve.D1(t, p, tan)
    if use1[1].Orientation() == TopAbs_REVERSED:
        tan.Reverse()
    normals = []
    for fid, oriented_edge in (use1, use2):
        fg = faces[fid]
        uv = gp_Pnt2d()
        try:
            BRepAdaptor_Curve2d(TopoDS.Edge_s(oriented_edge), fg.face).D0(t, uv)
        except Exception:  # no pcurve: project the 3D point instead
            from OCP.ShapeAnalysis import ShapeAnalysis_Surface

            sas = ShapeAnalysis_Surface(BRep_Tool.Surface_s(fg.face))
            uv = sas.ValueOfUV(p, 1e-7)
        normals.append(fg.normal(uv.X(), uv.Y()))
    n1, n2 = normals
    if n1 is None or n2 is None or tan.Magnitude() < 1e-12:
        return "smooth"
    cross = n1.Crossed(n2)
    sin_a = cross.Magnitude()
    if sin_a < _SIN_SMOOTH and n1.Dot(n2) > 0.0:
        return "smooth"
    return "convex" if cross.Dot(tan) > 0.0 else "concave"


def _edge_record(eg: EdgeGeometry, uses: list[tuple[int, Any]],
                 faces: list[_FaceGeom], vertex_map: TopTools_IndexedMapOfShape) -> dict:
    """Builds the JSON record of one edge from its uses ``(face_id, oriented_edge)``."""
    eid, edge, degenerated = eg.index, eg.edge, eg.degenerated
    props = GProp_GProps()
    if not degenerated:
        BRepGProp.LinearProperties_s(edge, props)
    ctype = "other"  # a degenerated edge has no 3D curve
    if not degenerated:
        try:
            ctype = _CURVE_TYPES.get(BRepAdaptor_Curve(edge).GetType(), "other")
        except Exception:  # no 3D curve and no usable pcurve
            pass
    face_ids = sorted({fid for fid, _ in uses})
    seam = any(BRep_Tool.IsClosed_s(edge, faces[fid].face) for fid in face_ids)
    if len(face_ids) >= 2 and not degenerated:
        second = next(u for u in uses if u[0] == face_ids[1])
        first = next(u for u in uses if u[0] == face_ids[0])
        convexity = _convexity(edge, first, second, faces)
    elif face_ids and (seam or degenerated):
        convexity = "seam"
    else:
        convexity = "boundary"
    fwd = edge.Oriented(TopAbs_FORWARD)
    verts = []
    for v in (TopExp.FirstVertex_s(TopoDS.Edge_s(fwd)), TopExp.LastVertex_s(TopoDS.Edge_s(fwd))):
        verts.append(None if v.IsNull() else vertex_map.FindIndex(v) - 1)
    return {"id": eid, "curve_type": ctype,
            "length": 0.0 if degenerated else _num(props.Mass()),
            "faces": face_ids, "convexity": convexity, "is_seam": bool(seam),
            "is_degenerated": degenerated, "vertices": verts}


def brep_records(shape: Any, geometry: SolidGeometry | None = None) -> dict:
    """Builds the ``brep.json`` document of a shape.

    Args:
        shape: A ``TopoDS_Shape``, a cadquery ``Shape`` (anything with a
            ``.wrapped`` TopoDS_Shape) or a cadquery ``Workplane`` (its
            objects, combined into a compound when there are several).
        geometry: The shape's :func:`cadforge.geometry.face_geometry.solid_geometry`, when the
            caller has it (the pipeline shares it with the point sampler and the text); made here otherwise.

    Returns:
        A JSON-ready dict with keys ``schema_version``, ``counts``, ``faces``,
        ``edges`` and ``vertices``; see the module docstring and
        ``schema/brep.schema.json``. Floats are rounded to 9 significant
        digits, so ``json.dumps`` of the result is deterministic.

    Raises:
        TypeError: If ``shape`` is not a shape.
        ValueError: If a computed value is not finite (e.g. infinite faces).
    """
    s = to_topods(shape)
    geo = geometry if geometry is not None else solid_geometry(s)
    edge_map, vertex_map = geo.edge_map, geo.vertex_map
    uses: list[list[tuple[int, Any]]] = [[] for _ in range(len(geo.edges))]
    geoms = [_FaceGeom(info) for info in geo.faces]
    face_recs = [_face_record(fg.info.index, fg, _face_loops(fg.info.index, fg.face, edge_map, uses)) for fg in geoms]
    edge_recs = [_edge_record(eg, uses[eg.index], geoms, vertex_map) for eg in geo.edges]
    vert_recs = [
        {"id": k, "point": _xyz(BRep_Tool.Pnt_s(TopoDS.Vertex_s(vertex_map.FindKey(k + 1))))}
        for k in range(vertex_map.Extent())
    ]
    return {
        "schema_version": SCHEMA_VERSION,
        "counts": {
            "faces": len(geo.faces),
            "edges": len(geo.edges),
            "vertices": geo.vertices,
            "shells": geo.shells,
            "solids": geo.solids,
        },
        "faces": face_recs,
        "edges": edge_recs,
        "vertices": vert_recs,
    }


# --- validation ----------------------------------------
@functools.lru_cache(maxsize=1)
def load_brep_schema() -> dict:
    """Returns the JSON Schema (draft 2020-12) of ``brep.json``."""
    return json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))


@functools.lru_cache(maxsize=1)
def _validator() -> Any:
    from jsonschema import Draft202012Validator

    return Draft202012Validator(load_brep_schema())


def _path(parts: Any) -> str:
    """Formats a jsonschema path deque as ``faces[3].normal``."""
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "<root>"


def validate_brep_records(doc: dict) -> None:
    """Validates a ``brep.json`` document against the schema and its id links.

    Besides the JSON Schema, checks that counts equal the list lengths, that
    ids are 0..n-1 in order, and that every referenced face/edge/vertex id
    exists.

    Args:
        doc: The document, as returned by :func:`brep_records` or loaded JSON.

    Raises:
        ValueError: If the document is invalid; the message starts with the
            path of the offending field, e.g. ``faces[3].normal: ...``.
    """
    from jsonschema.exceptions import best_match

    err = best_match(_validator().iter_errors(doc))
    if err is not None:
        raise ValueError(f"{_path(err.absolute_path)}: {err.message}")
    sizes = {k: len(doc[k]) for k in ("faces", "edges", "vertices")}
    for key, n in sizes.items():
        if doc["counts"][key] != n:
            raise ValueError(f"counts.{key}: {doc['counts'][key]} != len({key}) = {n}")
        for i, rec in enumerate(doc[key]):
            if rec["id"] != i:
                raise ValueError(f"{key}[{i}].id: expected {i}, got {rec['id']}")

    def _check(path: str, ids: list, kind: str) -> None:
        for k, ref in enumerate(ids):
            if ref is not None and not 0 <= ref < sizes[kind]:
                raise ValueError(f"{path}[{k}]: {kind} id {ref} out of range")

    for i, f in enumerate(doc["faces"]):
        for w, loop in enumerate(f["loops"]):
            _check(f"faces[{i}].loops[{w}].edge_ids", loop["edge_ids"], "edges")
    for j, e in enumerate(doc["edges"]):
        _check(f"edges[{j}].faces", e["faces"], "faces")
        _check(f"edges[{j}].vertices", e["vertices"], "vertices")
