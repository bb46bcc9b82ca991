"""``Part``: a construction history recorded from operation calls, and its kernel replay.

The real dialect's ``Part('<sample_id>', category=, parameters=, seed=, sample_id=, units=)``. Each
operation method (``part.plate(name=..., ..., semantic_type=...)``, see ``cadforge ops``; explicit,
typed methods generated from the registry into :mod:`cadforge.cad.part_operations`) checks its
arguments, records one :class:`Feature` with the id ``<base>_NNN`` and returns a
:class:`~cadforge.cad.handles.Handle`. Nothing touches the kernel until :meth:`Part.build`, which
replays the history with the current parameter values; so a parameter edit is simply
``params.set(...)`` followed by ``build()``.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from typing import Any

import cadquery as cq

from cadforge.cad.expressions import Expr
from cadforge.cad.handles import NAMED_SELECTORS, Handle
from cadforge.cad.parameters import SEMANTIC_RE, Parameters
from cadforge.cad.part_operations import PartOperations
from cadforge.cad.registry import ROLES, Arg, OpSpec, Selection
from cadforge.cad.render import render_program, tree_to_ir
from cadforge.cad.signature import construction_signature
from cadforge.cad.targets import EdgesOn, FaceOn, FacesOn
from cadforge.cad.validity import check_solid
from cadforge.cad.vocabulary import BY_METHOD
from cadforge.errors import BuildError, CadforgeError, DependencyError, OperationError, SelectorError

SCHEMA_VERSION = "2.0"
_Stamp = tuple[tuple[float, ...], tuple[Any, ...]]
"""What a feature's last build depended on: the values of the parameters it reads, its dependencies' stamps."""
_TOKEN_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")


@dataclass
class Feature:
    """One recorded modeling step (a node of the feature tree)."""

    id: str
    op: str
    method: str
    name: str
    semantic_type: str
    role: str
    variable: str
    args: dict[str, Any]
    deps: list[str]
    target: list[str] = field(default_factory=list)
    kind: str = "solid"
    """what the feature makes: solid, sketch, plane or path (a translate makes what it moves)"""

    @property
    def spec(self) -> OpSpec:
        return BY_METHOD[self.method]

    @property
    def label(self) -> str:
        """The CamelCase feature label (``HolePattern``)."""
        return self.spec.label

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "op": self.op, "method": self.method, "name": self.name,
                "semantic_type": self.semantic_type, "role": self.role, "label": self.label,
                "variable": self.variable, "args": self.args, "deps": list(self.deps), "target": list(self.target)}


def target_ref(data: dict[str, Any]) -> str:
    """The IR text of a reference: ``plate_001`` or ``plate_001.top_face``.

    A raw CadQuery selector is kept as ``plate_001.faces('>Z[-2]')`` in the tree; the training IR
    cannot write it (:func:`cadforge.cad.render.feature_line` refuses it, naming the selector).
    """
    if "select" in data:
        return f"{data['ref']}.{data['select']}"
    for entity in ("faces", "edges"):
        if entity in data:
            return f"{data['ref']}.{entity}({data[entity]!r})"
    return str(data["ref"])


def _default_data(arg: Arg) -> Any:
    from cadforge.cad.registry import _NoParameters

    return arg.kind.encode(arg.default, "default", _NoParameters())


class _BuildContext:
    def __init__(self, part: Part):
        self.part = part
        self.params = part.params
        self.values: dict[str, Any] = {}
        self.current = ""

    def value(self, ref: str) -> Any:
        return self.values[ref]

    def select(self, data: dict[str, Any], single: bool, edges_wanted: bool = False) -> Any:
        from cadforge.cad import selectors

        ref = data["ref"]
        shape = self.values[ref]
        node = self.part.nodes[self.part.index_of(ref)]
        before = next((self.values[d] for d in node.deps if self.part.nodes[self.part.index_of(d)].kind == "solid"), None)
        if "select" in data:
            entity, selector = NAMED_SELECTORS[data["select"]][0], data["select"]
        else:
            entity = "faces" if "faces" in data else "edges"
            selector = data[entity]
        try:
            if entity == "faces" and not edges_wanted:
                faces = selectors.resolve_faces(shape, selector, before)
                if single:
                    return FaceOn(shape, max(faces, key=lambda f: (round(f.Area(), 9), tuple(round(c, 9) for c in f.Center().toTuple()))))
                return FacesOn(shape, faces)
            if entity == "faces":  # an edge argument given a face: the face's edges
                edges = [e for f in selectors.resolve_faces(shape, selector, before) for e in f.Edges()]
                return EdgesOn(shape, list({e.hashCode(): e for e in edges}.values()))
            return EdgesOn(shape, selectors.resolve_edges(shape, selector, before))
        except SelectorError as exc:
            raise SelectorError(f"{self.current}: {exc}") from None


class Part(PartOperations):
    """A parametric part: parameters plus an ordered construction history.

    Args:
        name: the sample id (positional, as real programs write it; ``sample_id=`` says it again).
        category: the part family, e.g. ``'revolved_hub_mount'``.
        parameters: the declared :class:`Parameters` (a new empty set when omitted).
        seed: the seed the part was sampled from (recorded, not used by the kernel).
        sample_id: the sample id (must equal ``name`` when both are given).
        units: length units, ``'mm'``.
    """

    def __init__(self, name: str | None = None, *, category: str = "generic", parameters: Parameters | None = None,
                 seed: int = 0, sample_id: str | None = None, units: str = "mm"):
        if name is not None and sample_id is not None and name != sample_id:
            raise OperationError(f"Part name {name!r} and sample_id {sample_id!r} differ")
        ident = sample_id if sample_id is not None else (name if name is not None else "part")
        for what, value in (("sample_id", ident), ("category", category), ("units", units)):
            if not isinstance(value, str) or not _TOKEN_RE.match(value):
                raise OperationError(f"Part {what} {value!r} must be a non-empty word of letters, digits, _ . -")
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise OperationError(f"Part seed must be an int, got {seed!r}")
        if parameters is not None and not isinstance(parameters, Parameters):
            raise OperationError(f"Part parameters must be a Parameters, got {type(parameters).__name__}")
        self.sample_id, self.category, self.units, self.seed = ident, category, units, seed
        self.params = parameters if parameters is not None else Parameters()
        self.nodes: list[Feature] = []
        self._index: dict[str, int] = {}
        self._node_cache: dict[str, tuple[_Stamp, Any]] = {}
        self._hint = "value"
        self.last_validation: dict[str, Any] = {}

    @property
    def name(self) -> str:
        """The sample id."""
        return self.sample_id

    # recording --------------------------------------------------------------------------------
    def _counter(self, prefix: str, taken: set[str], first_bare: bool) -> str:
        k = 1
        while True:
            candidate = prefix if (first_bare and k == 1) else (f"{prefix}_{k}" if first_bare else f"{prefix}_{k:03d}")
            if candidate not in taken:
                return candidate
            k += 1

    def hoist(self, expr: Expr) -> str:
        """Declare an arithmetic call argument as a derived parameter (named after the call and argument)."""
        source = expr.to_source()
        for param in self.params:
            if param.expression == source:
                return param.name
        base = re.sub(r"[^a-z0-9_]", "_", self._hint.lower()).strip("_") or "value"
        if not base[0].isalpha():
            base = f"p_{base}"
        name = self._counter(base, {p.name for p in self.params}, first_bare=True)
        semantic = self._hint.rsplit("_", 1)[-1] if SEMANTIC_RE.match(self._hint.rsplit("_", 1)[-1]) else "derived_value"
        self.params.add(name, expr, semantic_type=semantic)
        return name

    def _record(self, spec: OpSpec, kwargs: dict[str, Any], fixed: dict[str, str] | None = None) -> Handle:
        """Check and record one call. ``fixed`` (a tree or IR being read) keeps its ``id``, ``role`` and ``variable``."""
        fixed = fixed or {}
        name = kwargs.pop("name", None)
        semantic = kwargs.pop("semantic_type", None)
        known = {a.name for a in spec.args}
        where = f"part.{spec.method}(name={name!r})"
        for key in kwargs:
            if key not in known:
                raise OperationError(f"{where}: unexpected keyword argument {key!r}; {spec.method} takes "
                                     f"name, {', '.join(a.name for a in spec.args)}, semantic_type")
        args: dict[str, Any] = {}
        for arg in spec.args:
            if arg.name in kwargs:
                self._hint = f"{name or spec.base}_{arg.name}"
                args[arg.name] = arg.kind.encode(kwargs[arg.name], f"{where} argument {arg.name!r}", self)
            elif arg.required:
                raise OperationError(f"{where}: missing required argument {arg.name!r}")
        token, variant = spec.variant({**{a.name: _default_data(a) for a in spec.args if not a.required}, **args})
        node_id = fixed.get("id") or self._counter(variant.base, set(self._index), first_bare=False)
        if node_id in self._index or node_id in self.params:
            raise OperationError(f"{where}: feature id {node_id!r} is used twice")
        if name is None:
            name = node_id
        if not isinstance(name, str) or not name.strip() or "'" in name or "\n" in name:
            raise OperationError(f"{where}: name must be a non-empty string without quotes or newlines")
        semantic = variant.semantic if semantic is None else semantic
        if not isinstance(semantic, str) or not SEMANTIC_RE.match(semantic):
            raise OperationError(f"{where}: semantic_type {semantic!r} must be a lowercase snake word")
        role = variant.role
        if spec.first_solid_rule and any(n.kind == "solid" for n in self.nodes):
            role = "secondary_feature"
        role = fixed.get("role", role)
        if role not in ROLES:
            raise OperationError(f"{where}: role {role!r} is not one of {', '.join(ROLES)}")
        target, deps = self._links(spec, args)
        kind = spec.returns
        if "|" in kind:  # a move returns what it moves
            kind = next((self.nodes[self._index[d]].kind for d in deps), kind.split("|")[0])
        taken = {n.variable for n in self.nodes} | {p.name for p in self.params} | {"part", "params", "Part", "Parameters"}
        variable = fixed.get("variable") or self._counter(variant.variable, taken, first_bare=True)
        self.nodes.append(Feature(node_id, token, spec.method, name, semantic, role, variable, args, deps, target, kind))
        self._index[node_id] = len(self.nodes) - 1
        return Handle(self, len(self.nodes) - 1, kind)

    @staticmethod
    def _links(spec: OpSpec, args: dict[str, Any]) -> tuple[list[str], list[str]]:
        """TARGET refs (sketches first, then the rest in argument order) and DEP ids (TARGET's, then the others)."""
        sketches: list[str] = []
        others: list[str] = []
        extra: list[str] = []
        for arg in spec.args:
            if arg.name not in args:
                continue
            data = args[arg.name]
            if arg.kind.place == "target":
                refs = [target_ref(data)]
                is_sketch = not isinstance(arg.kind, Selection) and getattr(arg.kind, "kinds", ()) == ("sketch",)
                (sketches if is_sketch else others).extend(refs)
            else:
                extra.extend(arg.kind.refs(data))
        target = sketches + others
        deps: list[str] = []
        for ref in [t.split(".")[0] for t in target] + extra:
            if ref not in deps:
                deps.append(ref)
        return target, deps

    def index_of(self, node_id: str) -> int:
        """The position of a feature in the history."""
        if node_id not in self._index:
            raise DependencyError(f"no feature {node_id!r}")
        return self._index[node_id]

    def handle(self, node_id: str) -> Handle:
        """The handle of an existing feature."""
        index = self.index_of(node_id)
        return Handle(self, index, self.nodes[index].kind)

    def rename_variable(self, index: int, variable: str) -> None:
        """Set the program variable a feature is bound to (what a loaded program called it)."""
        self.nodes[index].variable = variable

    @property
    def result_id(self) -> str:
        """Id of the feature whose solid is the part (the last solid-producing feature)."""
        for node in reversed(self.nodes):
            if node.kind == "solid":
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
            ctx.current = f"{node.id} ({node.op}, name={node.name!r})"
            stamp: _Stamp = (tuple(self.params.value(n) for n in self._reads(node)), tuple(stamps[d] for d in node.deps))
            stamps[node.id] = stamp
            cached = self._node_cache.get(node.id)
            if cached is not None and cached[0] == stamp:
                ctx.values[node.id] = cached[1]
                continue
            value = self._run(node, spec, ctx)
            ctx.values[node.id] = value
            self._node_cache[node.id] = (stamp, value)
        return ctx.values

    def _run(self, node: Feature, spec: OpSpec, ctx: _BuildContext) -> Any:
        try:
            resolved = {a.name: a.kind.resolve(node.args[a.name] if a.name in node.args else _default_data(a), ctx)
                        for a in spec.args}
            value = spec.kernel(**resolved)
        except CadforgeError as exc:
            if isinstance(exc, SelectorError) or str(exc).startswith(node.id):
                raise
            raise BuildError(f"{ctx.current}: {exc}") from None
        except Exception as exc:  # OCCT raises Standard_Failure subclasses and others
            raise BuildError(f"{ctx.current}: kernel error {type(exc).__name__}: {exc}") from None
        if node.kind == "solid" and (value is None or value.isNull() or not value.Solids()):
            raise BuildError(f"{ctx.current}: produced no solid")
        return value

    def clear_cache(self) -> None:
        """Forget built feature values (the next build replays everything)."""
        self._node_cache.clear()

    def _reads(self, node: Feature) -> list[str]:
        """Names of the parameters a feature's arguments read."""
        names: list[str] = []

        def walk(data: Any) -> None:
            if isinstance(data, list):
                for item in data:
                    walk(item)
            elif isinstance(data, dict):
                if "param" in data:
                    names.append(data["param"])
                elif "neg" in data:
                    names.append(data["neg"])

        walk(list(node.args.values()))
        return sorted(set(names))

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
            "part": {"sample_id": self.sample_id, "category": self.category, "units": self.units, "seed": self.seed},
            "parameters": [{"name": p.name, "value": p.value, "min": p.min, "max": p.max, "expression": p.expression,
                            "semantic_type": p.semantic_type} for p in sorted(self.params, key=lambda p: p.name)],
            "features": [json.loads(json.dumps(n.to_dict())) for n in self.nodes],
            "result": self.result_id if self.nodes else "",
        }

    def to_program(self) -> str:
        """The canonical Python program of this part (the real dialect, no import line)."""
        return render_program(self.to_tree())

    def to_ir(self) -> str:
        """The training IR of this part (the real dataset's grammar)."""
        return tree_to_ir(self.to_tree())

    def signature(self) -> str:
        """The canonical construction signature (see :mod:`cadforge.cad.signature`)."""
        return construction_signature(self.to_tree())

    def __repr__(self) -> str:
        return f"Part({self.sample_id!r}, {len(self.params)} parameters, {len(self.nodes)} features)"


__all__ = ["Part", "Feature", "SCHEMA_VERSION", "target_ref"]
