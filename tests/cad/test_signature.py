"""The construction signature: invariant to names and order of declaration, changed by construction."""

from __future__ import annotations

import copy
import json

from cadforge.cad.feature_tree import tree_to_part
from cadforge.cad.parameters import Parameters
from cadforge.cad.part import Part
from cadforge.cad.program import load_program
from cadforge.cad.signature import construction_signature, quantize
from cadforge.templates import all_templates, generate


def _part(order=("l", "d"), names=("l", "d"), fnames=("base", "holes"), derived=False, d=5.0, count=3):
    params = Parameters()
    values = {"l": 60.0, "d": d}
    for key in order:
        params.add(names[("l", "d").index(key)], values[key], min=1.0, max=100.0, semantic_type="length")
    length, dia = params[names[0]], params[names[1]]
    spacing = length / 4
    if derived:
        params.add("pitch", length / 4, semantic_type="spacing")
        spacing = params["pitch"]
    part = Part("sig", parameters=params)
    base = part.plate(name=fnames[0], width=length, height=length / 2, thickness=dia)
    positions = [[spacing, 0.0], [-spacing, 0.0], [0.0, 0.0], [0.0, spacing]][:count]
    part.hole_pattern(name=fnames[1], target=base.top_face(), radius=dia / 4, depth="through", positions=positions)
    return part


def test_invariant_to_names_parameter_names_order_and_derivation():
    ref = _part().signature()
    assert _part(fnames=("plate", "row")).signature() == ref
    assert _part(names=("length", "hole_d")).signature() == ref
    assert _part(order=("d", "l")).signature() == ref
    assert _part(derived=True).signature() == ref


def test_changed_by_value_operation_count_and_dependency():
    ref = _part().signature()
    assert _part(d=5.5).signature() != ref
    assert _part(d=5.00001).signature() == ref  # below the 4-significant-digit quantization
    assert _part(count=4).signature() != ref
    tree = _part().to_tree()
    tree2 = copy.deepcopy(tree)
    tree2["features"][1]["op"] = "OP_HOLE_GRID"
    assert construction_signature(tree2) != construction_signature(tree)
    part = _part()
    part.fillet(target=part.handle("plate_001").vertical_edges(), radius=part.params["d"] / 2)
    assert part.signature() != ref


def test_quantize():
    assert quantize(12.34567) == 12.35
    assert quantize(-0.0) == 0.0
    assert quantize(0.000123456) == 0.0001235


def test_signatures_unique_over_seeds():
    for family in all_templates():
        sigs = {family.generate(seed).signature() for seed in range(12)}
        assert len(sigs) == 12, family.name


def test_signature_survives_round_trips():
    part = generate("shelled_enclosure", 4)
    tree = part.to_tree()
    assert tree_to_part(json.loads(json.dumps(tree))).signature() == part.signature()
    assert load_program(part.to_program()).signature() == part.signature()
