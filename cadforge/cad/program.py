"""Programs in the real dialect: run one into a Part.

A real program has no import line: the harness runs it in a namespace that already holds the
runtime's public names. :data:`RUNTIME_NAMES` are those names here (``Parameters``, ``Part``); a
program that imports them from ``cadforge`` runs as well. A program is rendered from a feature
tree by :func:`cadforge.cad.render.render_program`; rendering a loaded canonical program gives the
same text back.
"""

from __future__ import annotations

from typing import Any

from cadforge.cad.handles import Handle
from cadforge.cad.parameters import Parameters
from cadforge.cad.part import Part
from cadforge.errors import FormatError

RUNTIME_NAMES: dict[str, Any] = {"Parameters": Parameters, "Part": Part}
"""What a program's namespace holds before it runs (the real harness provides the same names)."""


def runtime_namespace() -> dict[str, Any]:
    """A fresh namespace for running a program: the runtime's names and a module name."""
    return {"__name__": "__cadforge_program__", **RUNTIME_NAMES}


def load_program(text: str, filename: str = "program.py") -> Part:
    """Execute a program and return its module-level ``part``; features keep the variables they were bound to.

    This runs the code: use the evaluation sandbox for untrusted programs.

    Raises:
        FormatError: a syntax error (with its line) or no module-level ``part``.
        CadforgeError: whatever the operation calls raise (naming the feature and argument).
    """
    try:
        code = compile(text, filename, "exec")
    except SyntaxError as exc:
        raise FormatError(f"syntax error: {exc.msg}", line=exc.lineno) from None
    namespace = runtime_namespace()
    exec(code, namespace)
    part = namespace.get("part")
    if not isinstance(part, Part):
        raise FormatError("the program defines no module-level `part` (a Part)")
    named: set[int] = set()
    for var, value in namespace.items():
        if isinstance(value, Handle) and value.part is part and value.index not in named and not var.startswith("_"):
            if var not in ("part", "params"):
                part.rename_variable(value.index, var)
                named.add(value.index)
    return part
