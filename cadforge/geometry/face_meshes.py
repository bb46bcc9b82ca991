"""The per-face triangulations of a meshed shape as numpy arrays, read in one call to the kernel.

Reading a ``Poly_Triangulation`` node by node from Python (``tri.Node(i)``, ``tri.UVNode(i)``,
``tri.Triangle(i)``) costs a few microseconds a value, a good part of the point sampler's time.
:func:`face_triangulations` asks OpenCASCADE to write the whole shape once in its binary B-Rep
format (``BinTools``, format version 4, triangulations without normals) into memory, and reads the
``Triangulations`` section with ``numpy.frombuffer``: per triangulation ``int32`` node and triangle
counts, a UV flag, a normals flag, the deflection, the nodes (``float64`` x, y, z), the UV nodes
(``float64`` u, v) and the triangles (``int32``, 1-based), little-endian.

The section lists triangulations in the writer's order, not ``TopExp`` face order, so each face is
matched to its triangulation by counts and three nodes read through the API; a face whose match is
not unique, or a file that does not parse as expected, is read node by node instead. The arrays are
exactly the values the API returns (the same doubles and indices).
"""

from __future__ import annotations

import io
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np
from OCP.BinTools import BinTools, BinTools_FormatVersion
from OCP.BRep import BRep_Tool
from OCP.TopLoc import TopLoc_Location

__all__ = ["FaceTriangulation", "face_triangulations", "read_triangulation"]

_VERSION = BinTools_FormatVersion.BinTools_FormatVersion_VERSION_4


@dataclass(frozen=True, eq=False)
class FaceTriangulation:
    """One face's triangulation, in the face's local frame (its location not applied).

    Attributes:
        nodes: ``float64`` ``(n, 3)``.
        uv: ``float64`` ``(n, 2)``, or None when the triangulation has no UV nodes.
        triangles: ``int64`` ``(t, 3)`` 0-based node indices, in the stored winding.
    """

    nodes: np.ndarray
    uv: np.ndarray | None
    triangles: np.ndarray
    deflection: float = 0.0


def read_triangulation(tri: Any) -> FaceTriangulation:
    """A ``Poly_Triangulation`` read node by node (the slow path, and the reference)."""
    nn, nt = tri.NbNodes(), tri.NbTriangles()
    nodes = np.array([tri.Node(i).Coord() for i in range(1, nn + 1)], dtype=np.float64).reshape(-1, 3)
    uv = (np.array([tri.UVNode(i).Coord() for i in range(1, nn + 1)], dtype=np.float64).reshape(-1, 2)
          if tri.HasUVNodes() else None)
    triangles = np.array([tri.Triangle(i).Get() for i in range(1, nt + 1)], dtype=np.int64).reshape(-1, 3) - 1
    return FaceTriangulation(nodes, uv, triangles, tri.Deflection())


def _parse(data: bytes) -> list[FaceTriangulation]:
    """The ``Triangulations`` section of a BinTools stream (empty when it is not found or not as expected)."""
    key = b"Triangulations "
    start = data.find(key, data.find(b"PolygonOnTriangulations ") + len(b"PolygonOnTriangulations "))
    if start < 0:
        return []
    end = data.find(b"\n", start)
    try:
        count = int(data[start + len(key):end])
    except ValueError:
        return []
    pos, out = end + 1, []
    for _ in range(count):
        if pos + 18 > len(data):
            return []
        nn, nt = struct.unpack_from("<ii", data, pos)
        has_uv, has_normals = data[pos + 8], data[pos + 9]
        (deflection,) = struct.unpack_from("<d", data, pos + 10)
        pos += 18  # counts, flags, deflection
        size = 24 * nn + (16 * nn if has_uv else 0) + 12 * nt
        if nn < 0 or nt < 0 or has_normals or pos + size > len(data):
            return []
        nodes = np.frombuffer(data, "<f8", 3 * nn, pos).reshape(nn, 3)
        pos += 24 * nn
        uv = None
        if has_uv:
            uv = np.frombuffer(data, "<f8", 2 * nn, pos).reshape(nn, 2)
            pos += 16 * nn
        tris = np.frombuffer(data, "<i4", 3 * nt, pos).reshape(nt, 3).astype(np.int64) - 1
        pos += 12 * nt
        out.append(FaceTriangulation(nodes, uv, tris, deflection))
    return out


def _key(nodes: np.ndarray, count_t: int, deflection: float) -> tuple[Any, ...]:
    """Counts, deflection and three nodes: what a face is matched to its triangulation by."""
    n = len(nodes)
    return (n, count_t, deflection, *(tuple(float(c) for c in nodes[i]) for i in (0, n // 2, n - 1)))


def face_triangulations(meshed: Any, faces: list[Any]) -> list[FaceTriangulation | None]:
    """The triangulation of each of ``faces`` (faces of ``meshed``), or None for a face without one.

    Args:
        meshed: The meshed ``TopoDS_Shape`` the faces belong to.
        faces: Its faces (usually in ``TopExp`` order).
    """
    stream = io.BytesIO()
    BinTools.Write_s(meshed, stream, True, False, _VERSION)
    parsed = _parse(stream.getvalue())
    table: dict[tuple[Any, ...], list[FaceTriangulation]] = {}
    for item in parsed:
        if len(item.nodes):
            table.setdefault(_key(item.nodes, len(item.triangles), item.deflection), []).append(item)
    out: list[FaceTriangulation | None] = []
    for face in faces:
        tri = BRep_Tool.Triangulation_s(face, TopLoc_Location())
        if tri is None or tri.NbNodes() == 0:
            out.append(None)
            continue
        nn = tri.NbNodes()
        key = (nn, tri.NbTriangles(), tri.Deflection(), *(tri.Node(i + 1).Coord() for i in (0, nn // 2, nn - 1)))
        found = table.get(key, [])
        if len(found) == 1 and (found[0].uv is not None) == bool(tri.HasUVNodes()):
            out.append(found[0])
        else:  # not unique (or not found): read it through the API
            out.append(read_triangulation(tri))
    return out
