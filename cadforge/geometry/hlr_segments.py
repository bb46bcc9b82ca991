"""The end points of a polygonal hidden-line result, read in one call to the kernel.

``HLRBRep_PolyHLRToShape`` returns each class of visible lines as a compound of straight edges,
one per segment, each with its own two vertices (``BRepLib_MakeEdge2d`` on the view plane). Walking
such a compound's vertices from Python (``TopExp_Explorer``, ``BRep_Tool.Pnt``) costs a few
microseconds a vertex, about half of a view's time on the Python side. :func:`segment_points` asks
OpenCASCADE to write the compound once in its binary B-Rep format (``BinTools``, format version 4)
and reads the ``TShapes`` section with numpy. In that section every shape is listed after its
sub-shapes (``v1, v2, e1, v3, v4, e2, ..., compound``) and refers to them by reversed index
(``count - index + 1``); for the compounds HLR builds each record has a fixed size:

- vertex (42 bytes): type ``7``, tolerance, ``x, y, z`` (``float64``), ``0`` (no point
  representations), 7 flag bytes, ``*`` (no sub-shapes);
- edge (68 bytes): type ``6``, tolerance, 3 flag bytes, one curve-on-surface representation
  (``2``, p-curve, surface and location indices, first and last parameter), ``0``, 7 flag bytes,
  two sub-shapes (orientation byte, reversed index and location ``int32``), ``*``;
- the compound: type ``0``, 7 flag bytes, its sub-shapes, ``*``; then the root shape's reference.

The points are taken in the order ``TopExp_Explorer(compound, TopAbs_VERTEX)`` visits them (the
compound's sub-shapes in order, each edge's two vertices in order), so they are the same values the
explorer gives. Any other layout (locations, shared vertices, other representations, another
format) returns None, and the caller walks the compound through the API instead.
"""

from __future__ import annotations

import io

import numpy as np
from OCP.BinTools import BinTools, BinTools_FormatVersion
from OCP.TopoDS import TopoDS_Shape

__all__ = ["segment_points"]

_VERSION = BinTools_FormatVersion.BinTools_FormatVersion_VERSION_4
_HEADER = b"\nOpen CASCADE Topology V4, (c) Open Cascade\nLocations 0\n"
_VERTEX, _EDGE, _TRIPLE = 42, 68, 2 * 42 + 68
_SUB = 9  # orientation byte, reversed index, location index


def _int32(block: np.ndarray) -> np.ndarray:
    """Each row's 4 bytes as a little-endian ``int32``."""
    return block.copy().view("<i4")[:, 0]


def segment_points(compound: TopoDS_Shape) -> np.ndarray | None:
    """``(n_edges, 2, 2)`` float64: each edge's two vertex points ``(x, y)``, in explorer order.

    None when the compound is not laid out as described in the module docstring (or is empty)."""
    edges = compound.NbChildren()
    if edges == 0:
        return None
    stream = io.BytesIO()
    BinTools.Write_s(compound, stream, False, False, _VERSION)
    raw = stream.getvalue()
    key = b"\nTShapes %d\n" % (3 * edges + 1)
    start = raw.rfind(key)
    if not raw.startswith(_HEADER) or start < 0:
        return None
    data = np.frombuffer(raw, np.uint8, offset=start + len(key))
    tail = edges * _TRIPLE  # where the compound's record starts
    if len(data) != tail + 1 + 7 + _SUB * edges + 1 + _SUB or data[tail] != 0 or data[tail + 8 + _SUB * edges] != _STAR:
        return None
    rows = data[:tail].reshape(edges, _TRIPLE)  # vertex, vertex, edge
    subs = data[tail + 8:tail + 8 + _SUB * edges].reshape(edges, _SUB)  # the compound's edges
    if not ((rows[:, _FIXED_AT] == _FIXED).all() and _no_locations(rows, subs)):
        return None
    total, first = 3 * edges + 1, 3 * np.arange(edges)
    in_order = (np.array_equal(total - _int32(subs[:, 1:5]), first + 2)  # 0-based list positions
                and np.array_equal(total - _int32(rows[:, 134:138]), first)
                and np.array_equal(total - _int32(rows[:, 143:147]), first + 1))
    if not in_order:  # edges or vertices referred to out of list order, or shared: walk them instead
        return None
    return np.ascontiguousarray(rows[:, _XY]).view("<f8").reshape(edges, 2, 2)


_STAR = ord("*")
_FIXED_AT = np.array([0, 33, 41, 42, 42 + 33, 42 + 41, 84, 84 + 12, 84 + 41, 84 + 67])
"""Bytes of a (vertex, vertex, edge) triple that the layout fixes: types, end-of-representation
markers, the curve-on-surface representation tag and the ends of the sub-shape lists."""
_FIXED = np.array([7, 0, _STAR, 7, 0, _STAR, 6, 2, 0, _STAR], dtype=np.uint8)
_XY = np.r_[9:25, 42 + 9:42 + 25]  # x, y of the first vertex, then of the second


def _no_locations(rows: np.ndarray, subs: np.ndarray) -> bool:
    """No sub-shape reference carries a location (the points are the vertices' own)."""
    return not (rows[:, 138:142].any() or rows[:, 147:151].any() or subs[:, 5:9].any())
