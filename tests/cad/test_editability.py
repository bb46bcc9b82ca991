"""Editability of the starter templates: no dead parameters, >= 99% of edits move the geometry."""

from __future__ import annotations

import pytest

from cadforge.cad.editability import geometry_changed, geometry_fingerprint, probe_edits
from cadforge.templates import get_template
from tests.conftest import EDIT_SEEDS, STARTERS


@pytest.mark.parametrize("name", STARTERS)
def test_no_dead_parameters_and_edits_move(name):
    family = get_template(name)
    counted = moved = 0
    for seed in EDIT_SEEDS:
        part = family.generate(seed)
        before = part.signature()
        report = probe_edits(part)
        assert report.dead_parameters == [], (name, seed, report.dead_parameters)
        counted += len(report.counted)
        moved += report.count("moved")
        assert part.signature() == before  # parameters restored
    assert counted > 0
    assert moved / counted >= 0.99, (name, moved, counted)


def test_fingerprint_detects_a_moved_hole_but_not_a_rebuild():
    from cadforge.templates import generate

    part = generate("drilled_plate", 1)
    a = geometry_fingerprint(part.build())
    part.clear_cache()
    assert not geometry_changed(a, geometry_fingerprint(part.build()))
    margin = part.params.get("edge_margin")
    part.params.set("edge_margin", margin.value * 1.05)
    assert geometry_changed(a, geometry_fingerprint(part.build()))


def test_dead_parameter_is_reported():
    from cadforge.cad.parameters import Parameters
    from cadforge.cad.part import Part

    params = Parameters()
    params.add("size", 10.0, min=5.0, max=20.0, semantic_type="overall_size")
    params.add("unused", 3.0, min=1.0, max=5.0, semantic_type="length")
    part = Part("dead", parameters=params)
    part.box(name="block", length=params["size"], width=params["size"], height=params["size"])
    report = probe_edits(part)
    assert report.dead_parameters == ["unused"]
    assert report.count("no_change") == 4
    short = probe_edits(part, until_moved=True)  # stops at each parameter's first moved edit
    assert short.dead_parameters == ["unused"]
    assert [(e.parameter, e.outcome) for e in short.edits] == [("size", "moved")] + [("unused", "no_change")] * 4
