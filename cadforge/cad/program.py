"""Canonical Python programs: render a feature tree as a program, and load a program into a Part.

The canonical form declares the parameters first, then creates ``part``, then makes one
modeling call per line, bound to a variable named by the feature id, with keyword arguments in
the operation's declared order (arguments equal to their defaults are left out). Rendering a
loaded canonical program gives the same text back.
"""

from __future__ import annotations

import json
from typing import Any

from cadforge.cad.expressions import format_number, parse_expression
from cadforge.cad.handles import Handle
from cadforge.cad.part import Part
from cadforge.cad.registry import OPERATIONS, ensure_registered
from cadforge.errors import FormatError

HEADER = "from cadforge import Part, Parameters\n"


def _same(a: Any, b: Any) -> bool:
    """Equality that tells 360 from 360.0 (so defaults are only dropped when exactly equal)."""
    return json.dumps(a) == json.dumps(b)


def _param_line(p: dict) -> str:
    if p["expr"] is not None:
        value = parse_expression(p["expr"]).to_python()
    else:
        value = format_number(p["value"])
    parts = [repr(p["name"]), value]
    if p["min"] is not None:
        parts.append(f"min={format_number(p['min'])}")
    if p["max"] is not None:
        parts.append(f"max={format_number(p['max'])}")
    parts.append(f"semantic_type={p['semantic_type']!r}")
    return f"params.add({', '.join(parts)})"


def _default_data(arg, part_stub) -> Any:
    return arg.kind.encode(arg.default, "default", part_stub)


def render_program(tree: dict) -> str:
    """The canonical program text of a feature tree."""
    ensure_registered()
    info = tree["part"]
    lines = [HEADER, "params = Parameters()"]
    lines += [_param_line(p) for p in tree["parameters"]]
    lines += ["", f"part = Part({info['name']!r}, params=params, category={info['category']!r}, "
                  f"units={info['units']!r}, seed={info['seed']})"]
    stub = Part("stub")
    for node in tree["features"]:
        spec = OPERATIONS[node["op"]]
        rendered = []
        for arg in spec.args:
            data = node["args"][arg.name]
            if not arg.required and _same(data, _default_data(arg, stub)):
                continue
            rendered.append(f"{arg.name}={arg.kind.render(data)}")
        if node["label"] != spec.default_label:
            rendered.append(f"label={node['label']!r}")
        if node["role"] != spec.role:
            rendered.append(f"role={node['role']!r}")
        lines.append(f"{node['id']} = part.{spec.method}({', '.join(rendered)})")
    return "\n".join(lines) + "\n"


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


def program_to_tree(text: str) -> dict:
    """Feature tree of a program (executes it)."""
    return load_program(text).to_tree()
