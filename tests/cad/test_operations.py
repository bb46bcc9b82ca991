"""Every operation of the vocabulary is called by a program of the test data and builds there.

The dialect corpus (``tests/data/dialect``, every method of the real table) and
``tests/text/data/ext_ops.py`` (every other method) together call each registered method;
each program runs with no import line, and the corpus programs build one valid solid.
"""

from __future__ import annotations

import ast
from pathlib import Path

from cadforge.cad.program import load_program
from cadforge.cad.vocabulary import BY_METHOD

DATA = Path(__file__).resolve().parents[1]
PROGRAMS = sorted((DATA / "data" / "dialect").glob("*.py")) + [DATA / "text" / "data" / "ext_ops.py"]


def _methods(text: str) -> set[str]:
    return {node.func.attr for node in ast.walk(ast.parse(text))
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
            and isinstance(node.func.value, ast.Name) and node.func.value.id == "part"}


def test_every_operation_is_called_by_a_test_program():
    called = set().union(*(_methods(p.read_text()) for p in PROGRAMS))
    missing = sorted(set(BY_METHOD) - called)
    assert not missing, f"no test program calls {missing}"


def test_every_program_records_and_the_corpus_builds():
    for path in PROGRAMS:
        part = load_program(path.read_text(), filename=path.name)
        assert part.nodes, path.name
        if "dialect" in str(path):
            assert part.validate(), (path.name, part.last_validation)
