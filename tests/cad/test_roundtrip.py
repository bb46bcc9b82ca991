"""The three exact round trips: starter templates over 20 seeds, every other family over two; schema validation."""

from __future__ import annotations

import pytest

from cadforge.cad.feature_tree import dumps_tree, loads_tree, tree_to_part, validate_tree
from cadforge.cad.program import load_program
from cadforge.cad.render import render_program, tree_to_ir
from cadforge.cad.training_ir import ir_to_tree
from cadforge.cad.validity import mass_properties, topology_counts
from cadforge.templates import all_templates
from tests.conftest import STARTER_SEEDS, STARTERS

# starters over many seeds, every other family over two
CASES = [(t.name, STARTER_SEEDS if t.name in STARTERS else range(2)) for t in all_templates()]


def _measure(part):
    shape = part.build()
    return {**mass_properties(shape), **topology_counts(shape)}


def _unnamed(tree: dict) -> dict:
    return {**tree, "features": [{k: v for k, v in f.items() if k != "name"} for f in tree["features"]]}


def _close(a: dict, b: dict, rel: float = 1e-9) -> bool:
    return all(abs(a[k] - b[k]) <= rel * max(abs(a[k]), 1.0) for k in a)


@pytest.mark.parametrize(("name", "seeds"), CASES, ids=[c[0] for c in CASES])
def test_round_trips(name, seeds):
    from cadforge.templates import get_template

    family = get_template(name)
    for seed in seeds:
        part = family.generate(seed)
        tree = part.to_tree()
        validate_tree(tree)
        assert loads_tree(dumps_tree(tree)) == tree
        # program -> tree -> program is text-identical
        program = render_program(tree)
        reloaded = load_program(program)
        assert reloaded.to_tree() == tree, (name, seed)
        assert render_program(reloaded.to_tree()) == program
        # tree -> IR -> tree is identical, but for the feature names the IR does not carry
        ir = tree_to_ir(tree)
        assert _unnamed(ir_to_tree(ir)) == _unnamed(tree), (name, seed)
        assert tree_to_ir(ir_to_tree(ir)) == ir
        # tree -> replay builds the same solid
        replayed = tree_to_part(loads_tree(dumps_tree(tree)))
        assert part.validate(), (name, seed, part.last_validation)
        assert _close(_measure(part), _measure(replayed)), (name, seed)


def test_program_readable_and_parametric():
    from cadforge.templates import generate

    program = generate("circular_flange", 3).to_program()
    assert program.startswith("params = Parameters()\n") and program.endswith("\n__all__ = ['part']\n")
    lines = [ln for ln in program.splitlines() if " = part." in ln]
    assert lines and all(ln.split(" = ")[0].isidentifier() for ln in lines)
    assert all("part." in ln and "(name=" in ln and ln.rstrip(")").split(", ")[-1].startswith("semantic_type=") for ln in lines)
