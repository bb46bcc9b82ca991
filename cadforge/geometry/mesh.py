"""The triangle mesh of a sample (``model.glb``), from the triangulation the pipeline already computes.

:func:`mesh_from_triangulation` reads the per-face triangulations of a
:func:`cadforge.geometry.tessellation.triangulated_copy` (the one the point sampler and the
views use) into one :class:`TriangleMesh`:

- vertices in millimetres (the model's unit), ``float32``; a face's location is applied;
- triangles ``int32``, wound counter-clockwise seen from outside the solid (the triangulation's
  order on ``TopAbs_FORWARD`` faces, two corners swapped on ``TopAbs_REVERSED`` ones); triangles
  with two coincident corners (in ``float32``, as written) are dropped: they have no area and,
  once coincident vertices are merged, no two distinct edges either (the fans at a sphere's poles);
- one B-Rep face id per triangle: the index in :func:`cadforge.geometry.pointcloud.face_map`
  order, the ids ``point_cloud.npz`` carries in ``face_ids``.

:func:`solid_mesh` is what the pipeline writes: that mesh when its volume is within
:data:`VOLUME_TOLERANCE` (0.5%) of the solid's, which holds for most parts; otherwise (small cones,
tori and spheres, where the shared mesh's angular deflection of 0.4 rad leaves 16-gons) the solid
is meshed again with both deflections halved until it is (``asset.extras`` records the deflections).

Vertices are not shared across B-Rep faces (each face keeps its own nodes, as the triangulation
stores them), so every vertex belongs to exactly one face and the face id can travel as a vertex
attribute. Merging coincident vertices (``trimesh``'s ``merge_vertices``) gives the closed surface.

:func:`glb_bytes` / :func:`write_glb` write binary glTF 2.0 with ``trimesh``: one mesh, one node,
no normals, materials or textures (viewers shade it flat), and the face id as the
application-specific vertex attribute :data:`FACE_ID_ATTRIBUTE` (``FLOAT`` scalars holding whole
numbers: glTF allows no 32-bit integer vertex attribute, and floats are exact below 2**24).
glTF's nominal unit is the metre; the values written are millimetres and the file says so:
``asset.extras.units``, the scene's and the mesh's ``extras.units`` are ``"mm"``
(``asset.extras`` also names the face id attribute and, from :func:`solid_mesh`, the deflections). The bytes depend
on the triangulation alone (no timestamps, no random names).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from OCP.BRep import BRep_Tool
from OCP.TopAbs import TopAbs_REVERSED
from OCP.TopLoc import TopLoc_Location

from cadforge.geometry.face_meshes import FaceTriangulation, face_triangulations
from cadforge.geometry.tessellation import MESH_ANG_DEFLECTION, MESH_REL_DEFLECTION, geometric_box, to_topods

__all__ = ["FACE_ID_ATTRIBUTE", "MESH_UNITS", "VOLUME_TOLERANCE", "WELD_TOLERANCE", "TriangleMesh", "glb_bytes", "mesh_from_triangulation",
           "solid_mesh", "write_glb"]

FACE_ID_ATTRIBUTE = "_FACE_ID"
"""The glTF vertex attribute holding each vertex's B-Rep face id (trimesh: ``mesh.vertex_attributes``)."""

MESH_UNITS = "mm"
"""The unit of the vertex coordinates (recorded in the GLB's ``extras``)."""

VOLUME_TOLERANCE = 0.005
""":func:`solid_mesh` refines the shared triangulation when its volume misses the solid's by more than this share."""

WELD_TOLERANCE = 1e-7
"""Vertices closer than this share of the mesh's largest extent are given one position (:func:`_weld`)."""

_MAX_FACE_ID = 2 ** 24  # float32 holds every whole number below this exactly
_MAX_REFINEMENTS = 4  # each halves both deflections: the volume error of curved faces falls about 4x
_MIN_ERROR_FALL = 1.5
"""Refining stops when halving the deflections cut the volume error by less than this factor: what is left
is not chordal error (a knob's knurl missed 0.68 % after four refinements, from 1.36 %, at 117K triangles
and 5 s), so the refined mesh is kept and no finer one is made."""


@dataclass(frozen=True)
class TriangleMesh:
    """A triangle mesh with one B-Rep face id per triangle.

    Attributes:
        vertices: ``float32`` ``(V, 3)``, millimetres.
        triangles: ``int32`` ``(T, 3)`` vertex indices, counter-clockwise seen from outside.
        face_ids: ``int32`` ``(T,)``, the B-Rep face index of each triangle.
        vertex_face_ids: ``int32`` ``(V,)``, the face index of each vertex (vertices are per face).
    """

    vertices: np.ndarray
    triangles: np.ndarray
    face_ids: np.ndarray
    vertex_face_ids: np.ndarray
    meshing: dict[str, float] | None = None
    """How the triangulation was made (``chordal_deflection_mm``, ``angular_deflection_rad``), when known."""

    @property
    def face_count(self) -> int:
        """The number of distinct B-Rep faces with triangles."""
        return int(np.unique(self.face_ids).size)

    @property
    def volume(self) -> float:
        """The enclosed volume (mm^3; divergence theorem, exact for a closed surface whatever its vertex sharing)."""
        corners = self.vertices.astype(np.float64)[self.triangles]
        return float(np.einsum("ij,ij->i", corners[:, 0], np.cross(corners[:, 1], corners[:, 2])).sum() / 6.0)


def _face_arrays(face: Any, tri: FaceTriangulation | None) -> tuple[np.ndarray, np.ndarray] | None:
    """One face's nodes (``float64`` ``(n, 3)``, located) and outward triangles (0-based), or None."""
    if tri is None or len(tri.triangles) == 0:
        return None
    loc = TopLoc_Location()
    BRep_Tool.Triangulation_s(face, loc)  # the face's location (the arrays are in its local frame)
    nodes = tri.nodes
    if not loc.IsIdentity():
        trsf = loc.Transformation()
        matrix = np.array([[trsf.Value(r, c) for c in range(1, 5)] for r in range(1, 4)])
        nodes = nodes @ matrix[:, :3].T + matrix[:, 3]
    triangles = tri.triangles
    if face.Orientation() == TopAbs_REVERSED:
        triangles = triangles[:, [0, 2, 1]]
    stored = nodes.astype(np.float32)[triangles]  # (t, 3 corners, 3)
    collapsed = ((stored[:, 0] == stored[:, 1]).all(axis=1) | (stored[:, 1] == stored[:, 2]).all(axis=1)
                 | (stored[:, 2] == stored[:, 0]).all(axis=1))
    triangles = triangles[~collapsed]  # e.g. the fan at a sphere's pole, whose pole nodes coincide
    return (nodes, triangles) if len(triangles) else None


def mesh_from_triangulation(meshed: Any, triangulations: list[FaceTriangulation | None] | None = None) -> TriangleMesh:
    """Collect the triangulation of every face of ``meshed`` into one :class:`TriangleMesh`.

    Args:
        meshed: A triangulated shape, normally the pipeline's
            :func:`cadforge.geometry.tessellation.triangulated_copy` of the sample's solid (its
            faces keep the solid's ``TopExp`` order, so face ids are the point cloud's).
        triangulations: ``face_triangulations(meshed, face_map(meshed))`` when the caller has read them
            (the pipeline shares them with the point sampler); read here otherwise.

    Returns:
        The mesh; a face without triangulation (degenerate) contributes no triangle.

    Raises:
        ValueError: If no face carries a triangulation (the shape was not meshed) or the shape has
            more faces than a ``float32`` face id holds exactly.
    """
    from cadforge.geometry.pointcloud import face_map

    topo = to_topods(meshed)
    faces = face_map(topo)
    if len(faces) >= _MAX_FACE_ID:
        raise ValueError(f"{len(faces)} faces: more than a float32 face id holds exactly ({_MAX_FACE_ID})")
    if triangulations is None:
        triangulations = face_triangulations(topo, faces)
    elif len(triangulations) != len(faces):
        raise ValueError(f"{len(triangulations)} triangulations for {len(faces)} faces")
    vertices, triangles, tri_ids, vert_ids = [], [], [], []
    offset = 0
    for face_id, (face, tri) in enumerate(zip(faces, triangulations, strict=True)):
        arrays = _face_arrays(face, tri)
        if arrays is None:
            continue
        nodes, tris = arrays
        vertices.append(nodes)
        triangles.append(tris + offset)
        tri_ids.append(np.full(len(tris), face_id, dtype=np.int32))
        vert_ids.append(np.full(len(nodes), face_id, dtype=np.int32))
        offset += len(nodes)
    if not triangles:
        raise ValueError("the shape carries no triangulation (mesh it first: triangulated_copy)")
    points = _weld(np.concatenate(vertices).astype(np.float32))
    tris, ids = np.concatenate(triangles), np.concatenate(tri_ids)
    corners = points[tris]
    keep = ~((corners[:, 0] == corners[:, 1]).all(axis=1) | (corners[:, 1] == corners[:, 2]).all(axis=1)
             | (corners[:, 2] == corners[:, 0]).all(axis=1))  # a sliver welded flat
    return TriangleMesh(vertices=points, triangles=tris[keep].astype(np.int32), face_ids=ids[keep],
                        vertex_face_ids=np.concatenate(vert_ids))


def _weld(points: np.ndarray) -> np.ndarray:
    """``points`` with every cluster of nearly coincident vertices given one exact position.

    Adjacent faces store their own copies of an edge's nodes, computed on each face's surface: they
    can differ by a few 1e-7 mm, more than the exact-match merge of mesh readers (``trimesh``'s
    ``merge_vertices`` works at 1e-8), which then sees a seam as an open edge. Vertices closer than
    :data:`WELD_TOLERANCE` (relative to the mesh's size) take the coordinates of the lowest-indexed
    vertex of their cluster; the vertices stay separate (one face id each). Deterministic."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    extent = float(np.ptp(points, axis=0).max()) if len(points) else 0.0
    pairs = cKDTree(points).query_pairs(max(WELD_TOLERANCE * extent, 1e-6), output_type="ndarray")
    if not len(pairs):
        return points
    n = len(points)
    graph = coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    first = np.full(labels.max() + 1, n, dtype=np.int64)
    np.minimum.at(first, labels, np.arange(n))
    welded: np.ndarray = points[first[labels]]
    return welded


def _bounding_radius(topo: Any) -> float:
    """Half the diagonal of the geometric bounding box (as :func:`triangulated_copy` measures it)."""
    box = geometric_box(topo)
    if box.IsVoid():
        raise ValueError("shape has an empty bounding box")
    xmin, ymin, zmin, xmax, ymax, zmax = box.Get()
    return 0.5 * float(np.linalg.norm([xmax - xmin, ymax - ymin, zmax - zmin]))


def solid_mesh(solid: Any, volume: float, meshed: Any | None = None,
               triangulations: list[FaceTriangulation | None] | None = None) -> TriangleMesh:
    """The mesh of a sample's ``model.glb``: the shared triangulation, refined where it is too coarse.

    Args:
        solid: The sample's solid (the re-read STEP shape; face ids follow its ``TopExp`` order).
        volume: The solid's exact volume (mm^3).
        meshed: Its :func:`cadforge.geometry.tessellation.triangulated_copy`, shared with the point
            sampler and the views; made here when None.
        triangulations: ``meshed``'s face triangulations when the caller has read them (see
            :func:`mesh_from_triangulation`); only used with ``meshed``.

    Returns:
        ``meshed``'s mesh when its volume is within :data:`VOLUME_TOLERANCE` of ``volume`` (most parts);
        otherwise (coarse cones, tori, spheres: the default angular deflection allows 16-gons) a fresh
        copy of ``solid`` meshed with both deflections halved, up to 4 times, until it is or until a
        halving cuts the error by less than :data:`_MIN_ERROR_FALL` (that last mesh is kept). ``meshing``
        records the deflections used. A function of the solid alone.
    """
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Copy
    from OCP.BRepMesh import BRepMesh_IncrementalMesh

    from cadforge.geometry.tessellation import triangulated_copy

    topo = to_topods(solid)
    chordal, angular = MESH_REL_DEFLECTION * _bounding_radius(topo), MESH_ANG_DEFLECTION
    work = triangulated_copy(topo) if meshed is None else to_topods(meshed)
    error = math.inf
    for refinement in range(_MAX_REFINEMENTS + 1):
        if refinement:
            chordal, angular = chordal / 2.0, angular / 2.0
            work = BRepBuilderAPI_Copy(topo, True, False).Shape()
            BRepMesh_IncrementalMesh(work, chordal, False, angular, False)  # sequential: deterministic
        mesh = mesh_from_triangulation(work, triangulations if meshed is not None and not refinement else None)
        error, previous = abs(mesh.volume - volume), error
        if error <= VOLUME_TOLERANCE * abs(volume) or error * _MIN_ERROR_FALL > previous:
            break  # close enough, or the error is not the deflections' (halving them barely moved it)
    return TriangleMesh(mesh.vertices, mesh.triangles, mesh.face_ids, mesh.vertex_face_ids,
                        {"chordal_deflection_mm": round(chordal, 9), "angular_deflection_rad": round(angular, 9)})


def glb_bytes(mesh: TriangleMesh) -> bytes:
    """The binary glTF 2.0 of ``mesh`` (see the module docstring for its contents)."""
    extras: dict[str, Any] = {"units": MESH_UNITS, "face_id_attribute": FACE_ID_ATTRIBUTE, **(mesh.meshing or {})}

    def add_asset_extras(tree: dict[str, Any]) -> None:
        tree["asset"]["extras"] = extras

    geometry = trimesh.Trimesh(vertices=mesh.vertices, faces=mesh.triangles, process=False, validate=False,
                               vertex_attributes={FACE_ID_ATTRIBUTE: mesh.vertex_face_ids.astype(np.float32)})
    geometry.units = MESH_UNITS
    scene = trimesh.Scene()
    scene.add_geometry(geometry, node_name="model", geom_name="model")
    scene.metadata.update(extras)
    data: bytes = trimesh.exchange.gltf.export_glb(scene, include_normals=False, tree_postprocessor=add_asset_extras)
    return data


def write_glb(mesh: TriangleMesh, path: str | os.PathLike[str], *, atomic: bool = True) -> Path:
    """Write ``mesh`` as ``path`` (binary glTF); when ``atomic``, durably through a temporary file.

    The release pipeline passes ``atomic=False``: its staging folder is renamed into place as a whole."""
    out = Path(path)
    data = glb_bytes(mesh)
    if not atomic:
        out.write_bytes(data)
        return out
    from cadforge.fsio import atomic_write

    with atomic_write(out, "wb") as fh:
        fh.write(data)
    return out
