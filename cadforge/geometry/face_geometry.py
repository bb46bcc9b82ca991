"""One pass over a solid's faces and edges, shared by the point sampler, the B-Rep records, metadata and text.

:func:`solid_geometry` walks a shape once and keeps what several exports ask of it:

- per face, in ``TopExp.MapShapes_s`` order (face id ``i`` is map index ``i + 1``, the id the point
  cloud's ``face_ids``, the mesh and ``brep.json`` use): the ``TopoDS_Face``, its surface adaptor
  (``BRepAdaptor_Surface`` restricted to the face), surface type, orientation, ``(u, v)`` bounds and
  the ``BRepGProp`` area and centroid (the costliest part: computed once, read by the point sampler's
  allocation and by the face records);
- per edge, in the same order: the ``TopoDS_Edge`` and whether it is degenerated (cadquery's
  ``Shape.Edges()`` leaves those out, ``brep.json`` keeps them);
- the vertex, shell and solid maps, and the counts the metadata and the text write;
- the bounding box as cadquery's ``Shape.BoundingBox()`` computes it (``BRepBndLib.AddOptimal``), on
  first use.

The pipeline builds it once for the re-read STEP solid and hands it to
:func:`cadforge.geometry.pointcloud.sample_surface`, :func:`cadforge.geometry.brep_records.brep_records`
and :func:`cadforge.text.facts.record_facts`; each of them builds its own when called without one, so
their outputs do not depend on whether it was shared.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Surface
from OCP.BRepGProp import BRepGProp
from OCP.GeomAbs import GeomAbs_SurfaceType
from OCP.gp import gp_Pnt
from OCP.GProp import GProp_GProps
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_REVERSED, TopAbs_SHELL, TopAbs_SOLID, TopAbs_VERTEX
from OCP.TopExp import TopExp
from OCP.TopoDS import TopoDS, TopoDS_Edge, TopoDS_Face, TopoDS_Shape
from OCP.TopTools import TopTools_IndexedMapOfShape

from cadforge.geometry.tessellation import to_topods

__all__ = ["EdgeGeometry", "FaceGeometry", "SolidGeometry", "index_map", "solid_geometry"]


def index_map(shape: TopoDS_Shape, kind: Any) -> TopTools_IndexedMapOfShape:
    """``TopExp.MapShapes_s`` of one sub-shape kind: the source of every id."""
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, kind, m)
    return m


@dataclass(frozen=True, eq=False)
class FaceGeometry:
    """What the exports read of one face.

    Attributes:
        index: The face id (``TopExp`` map index - 1).
        face: The ``TopoDS_Face`` (with its orientation in the shape).
        adaptor: ``BRepAdaptor_Surface`` of the face, restricted to it.
        kind: The adaptor's ``GeomAbs_SurfaceType``.
        reversed: The face is ``TopAbs_REVERSED`` (its outward normal is ``-(D1U x D1V)``).
        bounds: ``(umin, umax, vmin, vmax)`` of the face (the restricted adaptor's parameter range,
            which is ``BRepTools.UVBounds``).
        area: ``BRepGProp.SurfaceProperties`` mass of the face.
        centroid: Its centre of mass.
    """

    index: int
    face: TopoDS_Face
    adaptor: BRepAdaptor_Surface
    kind: GeomAbs_SurfaceType
    reversed: bool
    bounds: tuple[float, float, float, float]
    area: float
    centroid: gp_Pnt


@dataclass(frozen=True, eq=False)
class EdgeGeometry:
    """One edge: its id (``TopExp`` map index - 1), the ``TopoDS_Edge`` and whether it is degenerated."""

    index: int
    edge: TopoDS_Edge
    degenerated: bool


@dataclass(frozen=True, eq=False)
class SolidGeometry:
    """The one pass over a shape (see the module docstring); build it with :func:`solid_geometry`."""

    shape: TopoDS_Shape
    faces: tuple[FaceGeometry, ...]
    edges: tuple[EdgeGeometry, ...]
    edge_map: TopTools_IndexedMapOfShape
    vertex_map: TopTools_IndexedMapOfShape
    shells: int
    solids: int

    @property
    def vertices(self) -> int:
        return int(self.vertex_map.Extent())

    def topology_counts(self) -> dict[str, int]:
        """Faces, edges and vertices as :func:`cadforge.cad.validity.topology_counts` counts them
        (cadquery's lists: degenerated edges left out)."""
        return {"faces": len(self.faces), "edges": sum(not e.degenerated for e in self.edges),
                "vertices": self.vertices}

    @cached_property
    def bounding_box(self) -> Any:
        """cadquery's ``BoundBox`` of the shape, as ``Shape.BoundingBox()`` gives it (optimal, default tolerance)."""
        from cadquery.occ_impl.geom import BoundBox

        return BoundBox._fromTopoDS(self.shape)

    def matches(self, shape: Any) -> bool:
        """Whether this pass was made over ``shape`` (the same ``TopoDS_Shape``)."""
        return bool(to_topods(shape).IsSame(self.shape))


def _face_geometry(index: int, face: TopoDS_Face) -> FaceGeometry:
    adaptor = BRepAdaptor_Surface(face, True)
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(face, props)
    bounds = (adaptor.FirstUParameter(), adaptor.LastUParameter(), adaptor.FirstVParameter(),
              adaptor.LastVParameter())
    return FaceGeometry(index=index, face=face, adaptor=adaptor, kind=adaptor.GetType(),
                        reversed=face.Orientation() == TopAbs_REVERSED, bounds=bounds, area=props.Mass(),
                        centroid=props.CentreOfMass())


def solid_geometry(shape: Any) -> SolidGeometry:
    """Walk ``shape``'s faces and edges once (a ``TopoDS_Shape``, a cadquery ``Shape`` or ``Workplane``).

    Raises:
        TypeError: If ``shape`` is not a shape.
        ValueError: For a null shape or an empty Workplane.
    """
    topo = to_topods(shape)
    face_map, edge_map = index_map(topo, TopAbs_FACE), index_map(topo, TopAbs_EDGE)
    faces = tuple(_face_geometry(i, TopoDS.Face_s(face_map.FindKey(i + 1))) for i in range(face_map.Extent()))
    edges = []
    for j in range(edge_map.Extent()):
        edge = TopoDS.Edge_s(edge_map.FindKey(j + 1))
        edges.append(EdgeGeometry(index=j, edge=edge, degenerated=bool(BRep_Tool.Degenerated_s(edge))))
    return SolidGeometry(shape=topo, faces=faces, edges=tuple(edges), edge_map=edge_map,
                         vertex_map=index_map(topo, TopAbs_VERTEX), shells=index_map(topo, TopAbs_SHELL).Extent(),
                         solids=index_map(topo, TopAbs_SOLID).Extent())
