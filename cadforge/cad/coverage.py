"""Parametric coverage of a program: the share of numbers in modeling calls that reach a parameter.

Measured the way the real dataset's users measure it, from the syntax tree: in every
``part.<method>(...)`` call, each numeric literal (``0.0``, ``-4.8``, ``32``; a negated literal counts
once) counts against, each ``params['x']`` reference (``-params['x']`` too) counts for. The
``params.add(...)`` declarations and the ``Part(...)`` header are not modeling calls. Booleans and
strings are not numbers. A program with no number in any call has coverage 1.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable
from dataclasses import dataclass

from cadforge.errors import FormatError


@dataclass(frozen=True)
class Coverage:
    """Counts of one program."""

    references: int
    literals: int

    @property
    def ratio(self) -> float:
        total = self.references + self.literals
        return self.references / total if total else 1.0


def _is_modeling_call(node: ast.Call) -> bool:
    func = node.func
    return isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name) and func.value.id == "part"


def _count(node: ast.AST) -> tuple[int, int]:
    refs = lits = 0
    stack = [node]
    while stack:
        item = stack.pop()
        if isinstance(item, ast.Subscript) and isinstance(item.value, ast.Name) and item.value.id == "params":
            refs += 1
            continue
        if isinstance(item, ast.Constant) and isinstance(item.value, (int, float)) and not isinstance(item.value, bool):
            lits += 1
            continue
        stack.extend(ast.iter_child_nodes(item))
    return refs, lits


def parametric_coverage(text: str) -> Coverage:
    """Coverage of a program's text (FormatError on a syntax error)."""
    try:
        tree = ast.parse(text)
    except SyntaxError as exc:
        raise FormatError(f"syntax error: {exc.msg}", line=exc.lineno) from None
    return calls_coverage(node for node in ast.walk(tree) if isinstance(node, ast.Call))


def calls_coverage(calls: Iterable[ast.Call]) -> Coverage:
    """Coverage of a parsed program given its calls (every ``ast.Call`` of its tree; the others are skipped),
    for a caller that walked the tree already."""
    refs = lits = 0
    for node in calls:
        if _is_modeling_call(node):
            for keyword in node.keywords:
                r, n = _count(keyword.value)
                refs, lits = refs + r, lits + n
    return Coverage(refs, lits)
