"""Canonical construction signature: a hash that identifies a construction.

The signature hashes the sequence of operations with their evaluated arguments. It is

* invariant to feature ids and program variable names (references become history positions),
* invariant to parameter names and declaration order (arguments are hashed by value; a derived
  parameter and the same expression written inline hash alike),
* invariant to feature names, semantic types, labels and roles (they describe, they do not construct),
* changed by any operation, its order, a dependency, a selector, a choice, a count, or a
  parameter value that moves after quantization.

Quantization: every numeric value (literal or evaluated expression) is rounded to
:data:`SIGNIFICANT_DIGITS` significant digits (``float(f"{v:.4g}")``), with ``-0.0`` as ``0.0``.
Two samples whose every dimension agrees to 4 significant digits are duplicates.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

SIGNIFICANT_DIGITS = 4
SIGNATURE_VERSION = "sig-2"


def quantize(value: float) -> float:
    """Round to :data:`SIGNIFICANT_DIGITS` significant digits."""
    q = float(f"{float(value):.{SIGNIFICANT_DIGITS}g}")
    return 0.0 if q == 0 else q


def _values(tree: dict[str, Any]) -> dict[str, float]:
    """Parameter values as written (a derived parameter's value is its expression's, rounded as written)."""
    return {p["name"]: float(p["value"]) for p in tree["parameters"]}


def _canonical(data: Any, values: dict[str, float], index: dict[str, int]) -> Any:
    if isinstance(data, bool) or data is None or isinstance(data, str):
        return data
    if isinstance(data, (int, float)):
        return quantize(data)
    if isinstance(data, list):
        return [_canonical(v, values, index) for v in data]
    if "param" in data:
        return quantize(values[data["param"]])
    if "neg" in data:
        return quantize(-values[data["neg"]])
    if "ref" not in data:
        return {k: _canonical(v, values, index) for k, v in sorted(data.items())}
    out = {"ref": index[data["ref"]]}
    for key in ("select", "faces", "edges"):
        if key in data:
            out[key] = data[key]
    return out


def canonical_construction(tree: dict[str, Any]) -> dict[str, Any]:
    """The id-free, name-free, quantized form of a tree that the signature hashes."""
    values = _values(tree)
    index = {node["id"]: i for i, node in enumerate(tree["features"])}
    steps = []
    for node in tree["features"]:
        steps.append({"op": node["op"],
                      "args": {k: _canonical(v, values, index) for k, v in sorted(node["args"].items())},
                      "deps": sorted(index[d] for d in node["deps"])})  # the op token (variants included) constructs
    return {"version": SIGNATURE_VERSION, "units": tree["part"]["units"], "steps": steps}


def construction_signature(tree: dict[str, Any]) -> str:
    """sha256 hex digest of :func:`canonical_construction`."""
    text = json.dumps(canonical_construction(tree), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()
