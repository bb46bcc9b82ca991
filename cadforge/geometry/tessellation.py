"""One deterministic triangulation of a solid, shared by the point sampler and the views.

Meshing is the costliest step both exports have in common, so the pipeline meshes a
private copy once (:func:`triangulated_copy`) and hands it to
:func:`cadforge.geometry.pointcloud.sample_surface` and :func:`cadforge.geometry.views.render_views`.
The copy leaves the caller's shape and any triangulation it carries untouched; meshing is
sequential and relative to the part's size, so the mesh depends on the geometry alone.
"""

from __future__ import annotations

import math
from typing import Any

from OCP.Bnd import Bnd_Box
from OCP.BRepBndLib import BRepBndLib
from OCP.BRepBuilderAPI import BRepBuilderAPI_Copy
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.TopoDS import TopoDS_Shape

__all__ = ["MESH_ANG_DEFLECTION", "MESH_REL_DEFLECTION", "to_topods", "geometric_box", "mesh_in_place",
           "triangulated_copy"]

MESH_REL_DEFLECTION = 0.003  # chordal error / bounding-sphere radius (~0.7 px in a 512 px view)
MESH_ANG_DEFLECTION = 0.4  # angular deflection, radians


def to_topods(shape: Any) -> TopoDS_Shape:
    """The ``TopoDS_Shape`` of an OCP shape, a cadquery ``Shape`` or a ``Workplane``.

    A Workplane holding one shape gives that shape, several give their compound.

    Raises:
        TypeError: If ``shape`` is not a shape.
        ValueError: For a null shape or an empty Workplane.
    """
    if not isinstance(shape, TopoDS_Shape) and hasattr(shape, "vals") and hasattr(shape, "val"):  # cq.Workplane
        items = [v for v in shape.vals() if hasattr(v, "wrapped")]
        if not items:
            raise ValueError("the Workplane holds no shape")
        if len(items) == 1:
            shape = items[0]
        else:
            from cadquery import Compound  # lazy: only needed for multi-object stacks

            shape = Compound.makeCompound(items)
    if not isinstance(shape, TopoDS_Shape):
        shape = getattr(shape, "wrapped", None)
        if not isinstance(shape, TopoDS_Shape):
            raise TypeError(f"expected a TopoDS_Shape or cadquery shape, got {type(shape).__name__}")
    if shape.IsNull():
        raise ValueError("expected a non-null shape")
    return shape


def geometric_box(shape: TopoDS_Shape, use_triangulation: bool = False) -> Bnd_Box:
    """Bounding box without tolerance gap (from the geometry, or from mesh nodes only)."""
    box = Bnd_Box()
    BRepBndLib.Add_s(shape, box, use_triangulation)
    box.SetGap(0.0)
    return box


def mesh_in_place(shape: TopoDS_Shape, deflection: float) -> None:
    """Triangulate ``shape`` in place (sequential, hence deterministic)."""
    BRepMesh_IncrementalMesh(shape, deflection, False, MESH_ANG_DEFLECTION, False)


def triangulated_copy(shape: Any) -> TopoDS_Shape:
    """A copy of ``shape`` meshed with a chordal error of :data:`MESH_REL_DEFLECTION` x its radius.

    The radius is half the diagonal of the geometric bounding box. Faces keep the input's
    ``TopExp`` order, so face ids of the copy are the input's.

    Raises:
        ValueError: For a null shape or one with an empty bounding box.
    """
    topo = to_topods(shape)
    rough = geometric_box(topo)
    if rough.IsVoid():
        raise ValueError("shape has an empty bounding box")
    xmin, ymin, zmin, xmax, ymax, zmax = rough.Get()
    radius = 0.5 * math.sqrt((xmax - xmin) ** 2 + (ymax - ymin) ** 2 + (zmax - zmin) ** 2)
    if not math.isfinite(radius) or radius <= 0.0:
        raise ValueError("shape has a degenerate bounding box")
    work = BRepBuilderAPI_Copy(topo, True, False).Shape()
    mesh_in_place(work, MESH_REL_DEFLECTION * radius)
    return work
