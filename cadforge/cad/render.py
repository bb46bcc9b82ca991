"""The canonical text forms of a feature tree: its Python program and its training IR.

Both are rendered from the tree's JSON alone (no :class:`~cadforge.cad.part.Part`, no kernel).
The program declares the parameters first, then creates ``part``, then makes one modeling call
per line, bound to a variable named by the feature id, with keyword arguments in the
operation's declared order; the IR follows the grammar documented in
:mod:`cadforge.cad.training_ir`. In both, arguments equal to their defaults are left out.
"""

from __future__ import annotations

import json
from typing import Any

from cadforge.cad.expressions import format_number, parse_expression
from cadforge.cad.registry import Arg
from cadforge.cad.vocabulary import OPERATIONS

HEADER = "from cadforge import Part, Parameters\n"


def is_default(arg: Arg, data: Any) -> bool:
    """True when a stored argument is exactly its default (360 is not 360.0: compared as JSON)."""
    return not arg.required and json.dumps(data) == json.dumps(arg.default_data())


def _param_line(p: dict[str, Any]) -> str:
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


def render_program(tree: dict[str, Any]) -> str:
    """The canonical program text of a feature tree."""
    info = tree["part"]
    lines = [HEADER, "params = Parameters()"]
    lines += [_param_line(p) for p in tree["parameters"]]
    lines += ["", f"part = Part({info['name']!r}, params=params, category={info['category']!r}, "
                  f"units={info['units']!r}, seed={info['seed']})"]
    for node in tree["features"]:
        spec = OPERATIONS[node["op"]]
        rendered = [f"{arg.name}={arg.kind.render(node['args'][arg.name])}"
                    for arg in spec.args if not is_default(arg, node["args"][arg.name])]
        if node["label"] != spec.default_label:
            rendered.append(f"label={node['label']!r}")
        if node["role"] != spec.role:
            rendered.append(f"role={node['role']!r}")
        lines.append(f"{node['id']} = part.{spec.method}({', '.join(rendered)})")
    return "\n".join(lines) + "\n"


def ir_value(data: Any) -> str:
    """IR text of a stored argument value."""
    if data is None or isinstance(data, bool):
        return repr(data)
    if isinstance(data, (int, float)):
        return format_number(data)
    if isinstance(data, str):
        return repr(data)
    if isinstance(data, list):
        return "[" + ",".join(ir_value(v) for v in data) + "]"
    if "param" in data:
        return str(data["param"])
    if "expr" in data:
        return str(data["expr"])
    if "faces" in data:
        return f"@{data['ref']}.faces({data['faces']!r})"
    if "edges" in data:
        return f"@{data['ref']}.edges({data['edges']!r})"
    return f"@{data['ref']}"


def _ir_param(p: dict[str, Any]) -> str:
    fields = ["PARAM", p["name"], format_number(p["value"])]
    if p["min"] is not None:
        fields += ["MIN", format_number(p["min"])]
    if p["max"] is not None:
        fields += ["MAX", format_number(p["max"])]
    if p["expr"] is not None:
        fields += ["EXPR", p["expr"]]
    fields += ["SEM", p["semantic_type"]]
    return " ".join(fields)


def tree_to_ir(tree: dict[str, Any]) -> str:
    """The training IR of a feature tree."""
    info = tree["part"]
    lines = [f"PART {info['name']} CAT {info['category']} UNITS {info['units']} SEED {info['seed']}"]
    lines += [_ir_param(p) for p in tree["parameters"]]
    for node in tree["features"]:
        spec = OPERATIONS[node["op"]]
        fields = ["F", node["id"], node["op"], "SEM", node["label"], "ROLE", node["role"], "DEP"]
        fields += node["deps"] or ["-"]
        args = [f"{a.name}={ir_value(node['args'][a.name])}" for a in spec.args if not is_default(a, node["args"][a.name])]
        if args:
            fields += ["ARGS"] + args
        lines.append(" ".join(fields))
    lines.append("END")
    return "\n".join(lines) + "\n"
