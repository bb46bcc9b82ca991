"""``Part``: a construction history recorded from operation calls, and its kernel replay.

Each operation method (``part.box(...)``, ``part.hole(...)``, see ``cadforge ops``; explicit, typed
methods generated from the registry into :mod:`cadforge.cad.part_operations`) checks its
arguments, records one :class:`Feature` and returns a :class:`~cadforge.cad.handles.Handle`. Nothing
touches the kernel until :meth:`Part.build`, which replays the history with the current
parameter values; so a parameter edit is simply ``params.set(...)`` followed by ``build()``.
"""

from __future__ import annotations

import json
import keyword
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import cadquery as cq

from cadforge.cad.expressions import Expr, parse_expression
from cadforge.cad.handles import Handle
from cadforge.cad.parameters import RESERVED_NAMES, Parameters
from cadforge.cad.part_operations import PartOperations
from cadforge.cad.registry import ROLES, OpSpec
from cadforge.cad.render import render_program, tree_to_ir
from cadforge.cad.signature import construction_signature
from cadforge.cad.validity import check_solid
from cadforge.cad.vocabulary import OPERATIONS
from cadforge.errors import BuildError, CadforgeError, DependencyError, OperationError, SelectorError

SCHEMA_VERSION = "1.0"
_Stamp = tuple[tuple[float, ...], tuple[Any, ...]]
"""What a feature's last build depended on: the values of the parameters it reads, its dependencies' stamps."""
_TOKEN_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")


@dataclass
class Feature:
    """One recorded modeling step (a node of the feature tree)."""

    id: str
    op: str
    label: str
    role: str
    args: dict[str, Any]
    deps: list[str]
    selectors: list[dict[str, str]] = field(default_factory=list)

    @property
    def spec(self) -> OpSpec:
        return OPERATIONS[self.op]

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "op": self.op, "label": self.label, "role": self.role,
                "args": self.args, "deps": list(self.deps), "selectors": list(self.selectors)}


def _walk_refs(data: Any) -> Iterator[dict[str, Any]]:
    if isinstance(data, list):
        for item in data:
            yield from _walk_refs(item)
    elif isinstance(data, dict) and "ref" in data:
        yield data


class _BuildContext:
    def __init__(self, part: Part):
        self.part = part
        self.params = part.params
        self.values: dict[str, Any] = {}
        self.current = ""
        self._exprs: dict[str, Expr] = {}

    def expression(self, text: str) -> Expr:
        if text not in self._exprs:
            self._exprs[text] = parse_expression(text)
        return self._exprs[text]

    def value(self, ref: str) -> Any:
        return self.values[ref]

    def select(self, ref: str, entity: str, selector: str) -> list[Any]:
        shape = self.values[ref]
        try:
            found: list[Any] = getattr(cq.Workplane().add(shape), entity)(selector).vals()
        except Exception as exc:  # a malformed selector string
            raise SelectorError(f"{self.current}: selector {ref}.{entity}({selector!r}) failed: {exc}") from None
        if not found:
            raise SelectorError(f"{self.current}: selector {ref}.{entity}({selector!r}) resolved to no {entity}")
        return found


class Part(PartOperations):
    """A parametric part: parameters plus an ordered construction history.

    Args:
        name: part name (letters, digits, ``_ . -``).
        params: the declared parameters (a new empty set when omitted).
        category: part category, e.g. ``'bracket'``.
        units: length units, ``'mm'`` by default.
        seed: the seed the part was sampled from (recorded, not used by the kernel).
    """

    def __init__(self, name: str, params: Parameters | None = None, category: str = "generic",
                 units: str = "mm", seed: int = 0):
        for what, value in (("name", name), ("category", category), ("units", units)):
            if not isinstance(value, str) or not _TOKEN_RE.match(value):
                raise OperationError(f"Part {what} {value!r} must be a non-empty word of letters, digits, _ . -")
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise OperationError(f"Part seed must be an int, got {seed!r}")
        self.name, self.category, self.units, self.seed = name, category, units, seed
        self.params = params if params is not None else Parameters()
        self.nodes: list[Feature] = []
        self._counters: dict[str, int] = {}
        self._node_cache: dict[str, tuple[_Stamp, Any]] = {}
        self._reads_cache: dict[tuple[str, int], list[str]] = {}
        self.last_validation: dict[str, Any] = {}

    # recording --------------------------------------------------------------------------------
    def _new_id(self, method: str) -> str:
        taken = {n.id for n in self.nodes}
        k = self._counters.get(method, 0)
        while True:
            k += 1
            candidate = f"{method}_{k}"
            if candidate not in taken:
                self._counters[method] = k
                return candidate

    def _record(self, spec: OpSpec, kwargs: dict[str, Any], node_id: str | None = None) -> Handle:
        label = kwargs.pop("label", None)
        role = kwargs.pop("role", None)
        known = {a.name for a in spec.args}
        node_id = node_id or self._new_id(spec.method)
        where = f"{node_id} ({spec.token})"
        for name in kwargs:
            if name not in known:
                raise OperationError(f"{where}: unexpected keyword argument {name!r}; "
                                     f"{spec.method} takes {', '.join(a.name for a in spec.args)}")
        args: dict[str, Any] = {}
        deps: list[str] = []
        selectors: list[dict[str, str]] = []
        for arg in spec.args:
            if arg.name in kwargs:
                value = kwargs[arg.name]
            elif arg.required:
                raise OperationError(f"{where}: missing required argument {arg.name!r}")
            else:
                value = arg.default
            data = arg.kind.encode(value, f"{where} argument {arg.name!r}", self)
            args[arg.name] = data
            for ref in arg.kind.refs(data):
                if ref not in deps:
                    deps.append(ref)
            selectors += [dict(d) for d in _walk_refs(data) if len(d) == 2]
        label = spec.default_label if label is None else label
        if label not in spec.labels:
            raise OperationError(f"{where}: label {label!r} is not one of {', '.join(spec.labels)}")
        role = spec.role if role is None else role
        if role not in ROLES:
            raise OperationError(f"{where}: role {role!r} is not one of {', '.join(ROLES)}")
        self._check_id(node_id)
        self.nodes.append(Feature(node_id, spec.token, label, role, args, deps, selectors))
        return Handle(self, len(self.nodes) - 1, spec.returns)

    def _check_id(self, node_id: str) -> None:
        if not node_id.isidentifier() or keyword.iskeyword(node_id) or node_id in RESERVED_NAMES:
            raise OperationError(f"feature id {node_id!r} is not a valid identifier")
        if node_id in self.params:
            raise OperationError(f"feature id {node_id!r} clashes with a parameter name")
        if any(n.id == node_id for n in self.nodes):
            raise OperationError(f"feature id {node_id!r} is used twice")

    def rename(self, index: int, new_id: str) -> None:
        """Rename a feature, updating every reference to it."""
        old = self.nodes[index].id
        if new_id == old:
            return
        self._check_id(new_id)
        self.nodes[index].id = new_id
        self._node_cache.clear()
        for node in self.nodes[index + 1:]:
            node.deps = [new_id if d == old else d for d in node.deps]
            for ref in list(_walk_refs(list(node.args.values()))) + node.selectors:
                if ref["ref"] == old:
                    ref["ref"] = new_id

    def handle(self, node_id: str) -> Handle:
        """The handle of an existing feature."""
        for i, node in enumerate(self.nodes):
            if node.id == node_id:
                return Handle(self, i, node.spec.returns)
        raise DependencyError(f"no feature {node_id!r}")

    @property
    def result_id(self) -> str:
        """Id of the feature whose solid is the part (the last solid-producing feature)."""
        for node in reversed(self.nodes):
            if node.spec.returns == "solid":
                return node.id
        raise BuildError(f"part {self.name!r} has no solid feature")

    # kernel -----------------------------------------------------------------------------------
    def build_features(self) -> dict[str, Any]:
        """Replay the history; returns every feature's value by id (solids, sketches, planes, paths).

        Replay is incremental: a feature is rebuilt only when a parameter it reads, or a feature it
        depends on, changed since the last build (so a parameter edit re-runs only its downstream).
        """
        ctx = _BuildContext(self)
        stamps: dict[str, _Stamp] = {}
        for node in self.nodes:
            spec = node.spec
            ctx.current = f"{node.id} ({node.op})"
            stamp: _Stamp = (tuple(self.params.value(n) for n in self._reads(node)), tuple(stamps[d] for d in node.deps))
            stamps[node.id] = stamp
            cached = self._node_cache.get(node.id)
            if cached is not None and cached[0] == stamp:
                ctx.values[node.id] = cached[1]
                continue
            resolved = {a.name: a.kind.resolve(node.args[a.name], ctx) for a in spec.args}
            try:
                value = spec.kernel(**resolved)
            except CadforgeError as exc:
                if isinstance(exc, SelectorError) or str(exc).startswith(node.id):
                    raise
                raise BuildError(f"{ctx.current}: {exc}") from None
            except Exception as exc:  # OCCT raises Standard_Failure subclasses and others
                raise BuildError(f"{ctx.current}: kernel error {type(exc).__name__}: {exc}") from None
            if spec.returns == "solid" and (value is None or value.isNull() or not value.Solids()):
                raise BuildError(f"{ctx.current}: produced no solid")
            ctx.values[node.id] = value
            self._node_cache[node.id] = (stamp, value)
        return ctx.values

    def clear_cache(self) -> None:
        """Forget built feature values (the next build replays everything)."""
        self._node_cache.clear()

    def _reads(self, node: Feature) -> list[str]:
        """Names of the parameters a feature's arguments read (cached per feature)."""
        key = (node.id, id(node.args))
        if key not in self._reads_cache:
            names: list[str] = []

            def walk(data: Any) -> None:
                if isinstance(data, list):
                    for item in data:
                        walk(item)
                elif isinstance(data, dict):
                    if "param" in data:
                        names.append(data["param"])
                    elif "expr" in data:
                        names.extend(parse_expression(data["expr"]).names())

            walk(list(node.args.values()))
            self._reads_cache[key] = sorted(set(names))
        return self._reads_cache[key]

    def build(self) -> cq.Shape:
        """Build the part and return its solid (a cadquery ``Shape``)."""
        solid: cq.Shape = self.build_features()[self.result_id]
        return solid

    def validate(self) -> bool:
        """True when the part builds into exactly one valid, closed solid of positive volume.

        Details of the last check are in :attr:`last_validation`.
        """
        try:
            shape = self.build()
        except CadforgeError as exc:
            self.last_validation = {"ok": False, "reason": "build_error", "message": str(exc)}
            return False
        self.last_validation = check_solid(shape)
        return bool(self.last_validation["ok"])

    # conversions ------------------------------------------------------------------------------
    def to_tree(self) -> dict[str, Any]:
        """The feature tree (JSON-ready dict, see ``cadforge/schema/feature_tree.schema.json``).

        :func:`cadforge.cad.feature_tree.tree_to_part` reads it back.
        """
        return {
            "schema_version": SCHEMA_VERSION,
            "part": {"name": self.name, "category": self.category, "units": self.units, "seed": self.seed},
            "parameters": [{"name": p.name, "value": p.value, "min": p.min, "max": p.max,
                            "semantic_type": p.semantic_type, "expr": p.expr.to_text() if p.expr else None}
                           for p in self.params],
            "features": [json.loads(json.dumps(n.to_dict())) for n in self.nodes],
            "result": self.result_id if self.nodes else "",
        }

    def to_program(self) -> str:
        """The canonical Python program of this part."""
        return render_program(self.to_tree())

    def to_ir(self) -> str:
        """The training IR of this part."""
        return tree_to_ir(self.to_tree())

    def signature(self) -> str:
        """The canonical construction signature (see :mod:`cadforge.cad.signature`)."""
        return construction_signature(self.to_tree())

    def __repr__(self) -> str:
        return f"Part({self.name!r}, {len(self.params)} parameters, {len(self.nodes)} features)"


__all__ = ["Part", "Feature", "SCHEMA_VERSION"]
