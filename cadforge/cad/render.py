"""The canonical text forms of a feature tree: its Python program and its training IR.

Both are rendered from the tree's JSON alone (no :class:`~cadforge.cad.part.Part`, no kernel), in
the real FllumaOne-100K dialect (``shared/reference/fllumaone-dialect.md``):

* the **program** has no import line (the runtime provides ``Parameters`` and ``Part``), declares
  the parameters alphabetically (``params.add(name, value, min=, max=, [expression=,]
  semantic_type=)``), creates ``part``, makes one modeling call per line bound to the feature's
  variable (keyword arguments in the operation's declared order, ``name=`` first and
  ``semantic_type=`` last; exactly the arguments the call passed), and ends with
  ``__all__ = ['part']``;
* the **training IR** follows the real grammar, checked strictly by :mod:`cadforge.cad.ir_grammar`::

      PART <sample_id> CAT <category> UNITS mm SEED <int>
      PARAM <name> <value> MIN <v> MAX <v> [EXPR <expression without spaces>] SEM <semantic_type>
      F <id> OP_<TOKEN> SEM <semantic_type> ROLE <role> [DEP <id>,...] [TARGET <ref>,...] [PARAMS k=v ...]
      END

  PARAMS holds the passed arguments that are not references, plus what the operation's IR
  always writes (``ir_fixed``, e.g. ``profile_type``) or computes (``ir_extra``, e.g. the
  ``count`` of a hole pattern), keys sorted; ``@name`` for a parameter, numbers in shortest form,
  lists without spaces, ``'through'`` as ``THROUGH``, other strings bare, booleans ``1``/``0``,
  dicts ``{k:v,...}``. In hole positions, a literal equal to a parameter's value (or its
  negation) is written ``@name`` (``-@name``), as the real IR does; the first such parameter in
  alphabetical order is named.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from cadforge.cad.ir_grammar import format_number as ir_number
from cadforge.cad.registry import OpSpec
from cadforge.cad.vocabulary import BY_METHOD
from cadforge.errors import FormatError

SYMBOLIC_KEYS = ("positions", "hole_positions")
"""PARAMS keys whose literals the IR writes as ``@name`` when they equal a parameter's value."""


def _py_number(value: int | float) -> str:
    if isinstance(value, int):
        return str(value)
    text = repr(float(value))
    return "0.0" if text == "-0.0" else text


def py_value(data: Any, var: Callable[[str], str]) -> str:
    """Program text of a stored argument value (``var`` maps a feature id to its variable)."""
    if data is None or isinstance(data, bool):
        return repr(data)
    if isinstance(data, (int, float)):
        return _py_number(data)
    if isinstance(data, str):
        return repr(data)
    if isinstance(data, list):
        return "[" + ", ".join(py_value(v, var) for v in data) + "]"
    if "param" in data:
        return f"params[{data['param']!r}]"
    if "neg" in data:
        return f"-params[{data['neg']!r}]"
    if "ref" not in data:
        return "{" + ", ".join(f"{k!r}: {py_value(v, var)}" for k, v in data.items()) + "}"
    ref = var(str(data["ref"]))
    if "select" in data:
        return f"{ref}.{data['select']}()"
    if "faces" in data:
        return f"{ref}.faces({data['faces']!r})"
    if "edges" in data:
        return f"{ref}.edges({data['edges']!r})"
    return ref


def _param_line(p: dict[str, Any]) -> str:
    parts = [repr(p["name"]), _py_number(p["value"])]
    if p["min"] is not None:
        parts.append(f"min={_py_number(p['min'])}")
    if p["max"] is not None:
        parts.append(f"max={_py_number(p['max'])}")
    if p.get("expression"):
        parts.append(f"expression={p['expression']!r}")
    parts.append(f"semantic_type={p['semantic_type']!r}")
    return f"params.add({', '.join(parts)})"


def render_program(tree: dict[str, Any]) -> str:
    """The canonical program text of a feature tree (the real dialect)."""
    info = tree["part"]
    variables = {node["id"]: node["variable"] for node in tree["features"]}
    lines = ["params = Parameters()"]
    lines += [_param_line(p) for p in sorted(tree["parameters"], key=lambda p: p["name"])]
    sid = info["sample_id"]
    lines += ["", f"part = Part({sid!r}, category={info['category']!r}, parameters=params, seed={info['seed']}, "
                  f"sample_id={sid!r}, units={info['units']!r})"]
    for node in tree["features"]:
        spec = BY_METHOD[node["method"]]
        rendered = [f"name={node['name']!r}"]
        rendered += [f"{a.name}={py_value(node['args'][a.name], variables.__getitem__)}" for a in spec.args if a.name in node["args"]]
        rendered.append(f"semantic_type={node['semantic_type']!r}")
        lines.append(f"{node['variable']} = part.{spec.method}({', '.join(rendered)})")
    lines += ["", "__all__ = ['part']"]
    return "\n".join(lines) + "\n"


# training IR ------------------------------------------------------------------------------------
def ir_value(data: Any, symbols: Callable[[float], str | None] | None = None) -> str:
    """IR text of a stored argument value (``symbols`` names a literal that equals a parameter)."""
    if data is None:
        return "None"
    if isinstance(data, bool):
        return "1" if data else "0"
    if isinstance(data, (int, float)):
        named = symbols(data) if symbols else None
        return named if named else ir_number(data)
    if isinstance(data, str):
        return "THROUGH" if data.lower() == "through" else data
    if isinstance(data, list):
        return "[" + ",".join(ir_value(v, symbols) for v in data) + "]"
    if "param" in data:
        return f"@{data['param']}"
    if "neg" in data:
        return f"-@{data['neg']}"
    if "ref" in data:
        if "faces" in data or "edges" in data:
            raise FormatError(f"a raw CadQuery selector on {data['ref']} cannot be written in the IR; use a named selector")
        return f"{data['ref']}.{data['select']}" if "select" in data else str(data["ref"])
    return "{" + ",".join(f"{k}:{ir_value(v)}" for k, v in data.items()) + "}"


def _symbols(parameters: list[dict[str, Any]]) -> Callable[[float], str | None]:
    ordered = sorted(parameters, key=lambda p: p["name"])

    def name_of(value: float) -> str | None:
        if value == 0:
            return None
        for p in ordered:
            if math.isclose(p["value"], value, rel_tol=0, abs_tol=1e-12):
                return f"@{p['name']}"
        for p in ordered:
            if math.isclose(p["value"], -value, rel_tol=0, abs_tol=1e-12):
                return f"-@{p['name']}"
        return None

    return name_of


def _ir_param(p: dict[str, Any]) -> str:
    fields = ["PARAM", p["name"], ir_number(p["value"])]
    if p["min"] is not None:
        fields += ["MIN", ir_number(p["min"])]
    if p["max"] is not None:
        fields += ["MAX", ir_number(p["max"])]
    if p.get("expression"):
        fields += ["EXPR", "".join(p["expression"].split())]
    fields += ["SEM", p["semantic_type"]]
    return " ".join(fields)


def ir_params(spec: OpSpec, args: dict[str, Any]) -> dict[str, Any]:
    """The PARAMS an F line writes, by key (not yet sorted): passed values, then fixed and computed extras."""
    out = {a.name: args[a.name] for a in spec.args if a.name in args and a.kind.place == "params"}
    for key, value in spec.ir_fixed.items():
        out.setdefault(key, value)
    if spec.ir_extra is not None:
        for key, value in spec.ir_extra(args).items():
            out.setdefault(key, value)
    return out


def feature_line(node: dict[str, Any], symbols: Callable[[float], str | None]) -> str:
    """One F line."""
    spec = BY_METHOD[node["method"]]
    fields = ["F", node["id"], node["op"], "SEM", node["semantic_type"], "ROLE", node["role"]]
    if node["deps"]:
        fields += ["DEP", ",".join(node["deps"])]
    if node["target"]:
        raw = [t for t in node["target"] if "(" in t]
        if raw:
            raise FormatError(f"{node['id']}: the training IR cannot write the CadQuery selector {raw[0]}; "
                              "use a named selector (x.top_face(), x.vertical_edges(), ...: cadforge ops)")
        fields += ["TARGET", ",".join(node["target"])]
    params = ir_params(spec, node["args"])
    if params:
        fields.append("PARAMS")
        fields += [f"{k}={ir_value(params[k], symbols if k in SYMBOLIC_KEYS else None)}" for k in sorted(params)]
    return " ".join(fields)


def tree_to_ir(tree: dict[str, Any]) -> str:
    """The training IR of a feature tree."""
    info = tree["part"]
    lines = [f"PART {info['sample_id']} CAT {info['category']} UNITS {info['units']} SEED {info['seed']}"]
    parameters = sorted(tree["parameters"], key=lambda p: p["name"])
    lines += [_ir_param(p) for p in parameters]
    symbols = _symbols(parameters)
    lines += [feature_line(node, symbols) for node in tree["features"]]
    lines.append("END")
    return "\n".join(lines) + "\n"
