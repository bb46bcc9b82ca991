"""Tests for cadforge.geometry.hlr_segments: a PolyAlgo result read in bulk equals the explorer walk (real kernel)."""

from __future__ import annotations

import cadquery as cq
import numpy as np
import pytest
from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeVertex
from OCP.gp import gp_Pnt, gp_Trsf, gp_Vec
from OCP.TopAbs import TopAbs_VERTEX
from OCP.TopExp import TopExp_Explorer
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS, TopoDS_Compound

from cadforge.geometry import views
from cadforge.geometry.hlr_segments import segment_points
from cadforge.geometry.tessellation import triangulated_copy
from cadforge.templates import get_template


def _walk(compound) -> list[tuple[float, float]]:
    """The reference: every vertex through the API, in explorer order."""
    out, explorer = [], TopExp_Explorer(compound, TopAbs_VERTEX)
    while explorer.More():
        out.append(BRep_Tool.Pnt_s(TopoDS.Vertex_s(explorer.Current())).Coord()[:2])
        explorer.Next()
    return out


def _view_compounds(shape):
    """The three visible-line compounds of all eight views, as the default route makes them."""
    hlr = views._HLR(shape, False, None, triangulated_copy(shape))
    for direction, up in views.view_directions().values():
        xdir, _, d = views._view_frame(direction, up)
        ax2 = views.gp_Ax2(views.gp_Pnt(0.0, 0.0, 0.0), views.gp_Dir(*map(float, d)), views.gp_Dir(*map(float, xdir)))
        hlr.algo.Projector(views.HLRAlgo_Projector(ax2))
        hlr.algo.Update()
        result = views.HLRBRep_PolyHLRToShape()
        result.Update(hlr.algo)
        yield from (c for c in (result.VCompound(), result.Rg1LineVCompound(), result.OutLineVCompound())
                    if c is not None and not c.IsNull())


@pytest.mark.parametrize("template,seed", [("drilled_plate", 3), ("knob", 3), ("swept_handle", 1), ("gear_blank", 0)])
def test_bulk_points_are_the_explorer_points(template, seed):
    shape = get_template(template).generate(seed).build()
    compounds = [c for c in _view_compounds(shape) if c.NbChildren()]
    assert len(compounds) >= 8
    for compound in compounds:
        bulk = segment_points(compound)
        assert bulk is not None, "the layout HLR writes is read in bulk"
        assert bulk.shape == (compound.NbChildren(), 2, 2)
        assert [tuple(p) for p in bulk.reshape(-1, 2).tolist()] == _walk(compound)  # bit for bit, same order


def _edge(a, b):
    return BRepBuilderAPI_MakeEdge(gp_Pnt(*a), gp_Pnt(*b)).Edge()


def _compound(*shapes) -> TopoDS_Compound:
    out, builder = TopoDS_Compound(), BRep_Builder()
    builder.MakeCompound(out)
    for s in shapes:
        builder.Add(out, s)
    return out


def test_other_layouts_are_refused_and_segments_still_match():
    """3D edges, a located edge, shared vertices or nesting: None here, and views._segments walks them instead."""
    v = [BRepBuilderAPI_MakeVertex(gp_Pnt(float(i), float(i * i), 0.0)).Vertex() for i in range(3)]
    shared = _compound(BRepBuilderAPI_MakeEdge(v[0], v[1]).Edge(), BRepBuilderAPI_MakeEdge(v[1], v[2]).Edge())
    move = gp_Trsf()
    move.SetTranslation(gp_Vec(1.0, 2.0, 0.0))
    located = _compound(_edge((0, 0, 0), (1, 0, 0)).Moved(TopLoc_Location(move)))
    nested = _compound(_compound(_edge((0, 0, 0), (1, 0, 0))), _edge((2, 0, 0), (3, 1, 0)))
    plain_3d = _compound(_edge((0, 0, 0), (1, 2, 0)), _edge((3, 0, 0), (4, 1, 0)))
    for compound in (shared, located, nested, plain_3d):
        assert segment_points(compound) is None
        pts = _walk(compound)
        assert views._segments(compound, 0.1) == [[pts[i], pts[i + 1]] for i in range(0, len(pts), 2)]
    assert segment_points(_compound()) is None


def test_render_views_unchanged_through_the_bulk_read(tmp_path):
    """The PNGs are the same bytes whether the segments are read in bulk or walked."""
    shape = cq.Workplane().box(30, 20, 10).edges("|Z").fillet(3).faces(">Z").workplane().hole(6).val()
    bulk = [p.read_bytes() for p in views.render_views(shape, tmp_path / "bulk")]
    original = views.segment_points
    try:
        views.segment_points = lambda compound: None  # every compound walked through the API
        walked = [p.read_bytes() for p in views.render_views(shape, tmp_path / "walk")]
    finally:
        views.segment_points = original
    assert bulk == walked and len(bulk) == 8
    assert np.frombuffer(bulk[0], np.uint8).size > 100
