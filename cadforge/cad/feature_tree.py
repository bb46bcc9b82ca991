"""The feature tree: the JSON form of a part's construction history.

``Part.to_tree`` writes it, ``tree_to_part`` reads it back through the same checked operation
calls a program makes, so every tree that loads is a valid construction.
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any

import jsonschema

from cadforge.cad.handles import NAMED_SELECTORS, EdgeSelection, FaceSelection
from cadforge.cad.parameters import Parameters
from cadforge.cad.part import Part
from cadforge.cad.vocabulary import BY_METHOD
from cadforge.errors import DependencyError, FormatError, OperationError


@cache
def load_schema(name: str = "feature_tree") -> dict[str, Any]:
    """A JSON Schema shipped in ``cadforge/schema/``."""
    schema: dict[str, Any] = json.loads(resources.files("cadforge.schema").joinpath(f"{name}.schema.json").read_text())
    return schema


def _path(error: jsonschema.ValidationError) -> str:
    out = "$"
    for item in error.absolute_path:
        out += f"[{item}]" if isinstance(item, int) else f".{item}"
    return out


def validate_tree(tree: Any) -> None:
    """Validate a feature tree against its JSON Schema.

    Raises:
        FormatError: naming the JSON path of the first violation.
    """
    validator = jsonschema.Draft202012Validator(load_schema())
    errors = sorted(validator.iter_errors(tree), key=lambda e: (len(list(e.absolute_path)), str(e.absolute_path)))
    if errors:
        best = jsonschema.exceptions.best_match(errors)
        raise FormatError(f"schema violation: {best.message[:300]}", field=_path(best))


def _decode(data: Any, part: Part, ids: set[str], where: str) -> Any:
    if isinstance(data, list):
        return [_decode(v, part, ids, f"{where}[{i}]") for i, v in enumerate(data)]
    if not isinstance(data, dict):
        return data
    if "param" in data:
        return part.params[data["param"]]
    if "neg" in data:
        return -part.params[data["neg"]]
    if "ref" not in data:
        raise FormatError(f"{where}: unknown stored value {data!r}")
    ref = data["ref"]
    if ref not in ids:
        raise DependencyError(f"{where} refers to {ref!r}, which is not an earlier feature")
    handle = part.handle(ref)
    if "select" in data:
        if data["select"] not in NAMED_SELECTORS:
            raise FormatError(f"{where}: unknown selector {data['select']!r}")
        return getattr(handle, data["select"])()
    if "faces" in data:
        return FaceSelection(handle, data["faces"]) if handle.kind == "solid" else handle.faces(data["faces"])
    if "edges" in data:
        return EdgeSelection(handle, data["edges"]) if handle.kind == "solid" else handle.edges(data["edges"])
    return handle


def part_shell(tree: dict[str, Any]) -> Part:
    """A Part with the tree's header and parameters and no features yet (schema not checked)."""
    params = Parameters()
    for i, p in enumerate(tree["parameters"]):
        try:
            params.add(p["name"], p["value"], min=p["min"], max=p["max"], expression=p.get("expression"),
                       semantic_type=p["semantic_type"])
        except FormatError as exc:
            raise FormatError(str(exc), field=f"$.parameters[{i}]") from None
    info = tree["part"]
    return Part(info["sample_id"], category=info["category"], parameters=params, seed=info["seed"],
                sample_id=info["sample_id"], units=info["units"])


def add_feature(part: Part, node: dict[str, Any], where: str) -> None:
    """Record one tree node on ``part`` through the checked operation call, and check its links."""
    spec = BY_METHOD.get(node["method"])
    if spec is None:
        raise OperationError(f"{where}: unknown operation method {node['method']!r}")
    ids = {n.id for n in part.nodes}
    kwargs = {name: _decode(data, part, ids, f"{where} argument {name!r}") for name, data in node["args"].items()}
    kwargs.update(name=node["name"], semantic_type=node["semantic_type"])
    fixed = {"id": node["id"], "role": node["role"], "variable": node.get("variable") or ""}
    handle = part._record(spec, kwargs, fixed={k: v for k, v in fixed.items() if v})
    recorded = part.nodes[handle.index]
    if recorded.op != node["op"]:
        raise OperationError(f"{where}: op {node['op']} does not match {spec.method}'s arguments ({recorded.op})")
    if recorded.deps != node["deps"]:
        raise DependencyError(f"{where}: deps {node['deps']} do not match the arguments' references {recorded.deps}")
    if "target" in node and recorded.target != node["target"]:
        raise DependencyError(f"{where}: target {node['target']} does not match the arguments' {recorded.target}")


def tree_to_part(tree: Any) -> Part:
    """Rebuild a :class:`Part` from a feature tree.

    Raises:
        FormatError: schema violations, with the JSON path.
        OperationError, DependencyError, ParameterError, ArgumentTypeError: a semantic problem,
            naming the feature and field.
    """
    validate_tree(tree)
    part = part_shell(tree)
    for i, node in enumerate(tree["features"]):
        add_feature(part, node, f"$.features[{i}] ({node['id']})")
    if tree["features"] and tree["result"] != part.result_id:
        raise FormatError(f"result {tree['result']!r} is not the last solid feature {part.result_id!r}", field="$.result")
    return part


def dumps_tree(tree: dict[str, Any]) -> str:
    """Canonical JSON text of a tree (stable key order from construction, 2-space indent)."""
    return json.dumps(tree, indent=2, ensure_ascii=False) + "\n"


def loads_tree(text: str) -> Any:
    """Parse tree JSON text (its shape is checked by :func:`tree_to_part`); malformed JSON is a FormatError with the line."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise FormatError(f"malformed JSON: {exc.msg} (column {exc.colno})", line=exc.lineno) from None
