"""Canonical Python programs: load a program into a Part.

A program is rendered from a feature tree by :func:`cadforge.cad.render.render_program`;
rendering a loaded canonical program gives the same text back.
"""

from __future__ import annotations

from typing import Any

from cadforge.cad.handles import Handle
from cadforge.cad.part import Part
from cadforge.errors import FormatError


def load_program(text: str, filename: str = "program.py") -> Part:
    """Execute a program and return its module-level ``part``, features named by their variables.

    This runs the code: use the evaluation sandbox for untrusted programs.

    Raises:
        FormatError: a syntax error (with its line) or no module-level ``part``.
        CadforgeError: whatever the operation calls raise (naming the feature and argument).
    """
    try:
        code = compile(text, filename, "exec")
    except SyntaxError as exc:
        raise FormatError(f"syntax error: {exc.msg}", line=exc.lineno) from None
    namespace: dict[str, Any] = {"__name__": "__cadforge_program__"}
    exec(code, namespace)
    part = namespace.get("part")
    if not isinstance(part, Part):
        raise FormatError("the program defines no module-level `part` (a cadforge.Part)")
    named: set[int] = set()
    for var, value in namespace.items():
        if isinstance(value, Handle) and value.part is part and value.index not in named and not var.startswith("_"):
            if var not in part.params and var not in ("part", "params"):
                part.rename(value.index, var)
                named.add(value.index)
    return part
