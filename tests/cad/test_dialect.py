"""The real FllumaOne dialect, run: every corpus program executes with no import line, builds a valid
solid, renders back text-identically, writes exactly its hand-written IR, and the IR reads back.

The corpus (``tests/data/dialect``) is written by hand in the dialect and covers every method of the
facts file's table (``tests/cad/test_ir_grammar.py`` checks that coverage and the IRs' grammar).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from cadforge.cad.feature_tree import tree_to_part, validate_tree
from cadforge.cad.ir_grammar import check_ir
from cadforge.cad.program import load_program
from cadforge.cad.render import render_program, tree_to_ir
from cadforge.cad.training_ir import ir_to_tree
from cadforge.cad.validity import mass_properties

CORPUS = Path(__file__).resolve().parents[1] / "data" / "dialect"
NAMES = sorted(p.stem for p in CORPUS.glob("*.py"))


@pytest.mark.parametrize("name", NAMES)
def test_corpus_program_runs_renders_and_writes_its_ir(name):
    source = (CORPUS / f"{name}.py").read_text()
    assert "import" not in source
    part = load_program(source, filename=f"{name}.py")
    assert part.validate(), part.last_validation
    tree = part.to_tree()
    validate_tree(tree)
    assert render_program(tree) == source  # program -> tree -> program is text-identical
    ir = tree_to_ir(tree)
    assert ir == (CORPUS / f"{name}.ir").read_text()
    assert check_ir(ir) == []
    back = ir_to_tree(ir)  # the IR reads back into the same construction (argument defaults the real IR always
    assert tree_to_ir(back) == ir  # writes, such as offset=[0,0], read back as left out: compared as IR here)
    assert [f["op"] for f in back["features"]] == [f["op"] for f in tree["features"]]
    replayed = tree_to_part(back)
    a, b = mass_properties(part.build()), mass_properties(replayed.build())
    assert a["volume"] == pytest.approx(b["volume"], rel=1e-9)


@pytest.mark.parametrize("name", NAMES)
def test_corpus_ir_reads_without_its_program(name):
    ir = (CORPUS / f"{name}.ir").read_text()
    part = tree_to_part(ir_to_tree(ir))
    assert part.validate(), part.last_validation
    assert part.to_ir() == ir
