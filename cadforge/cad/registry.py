"""The operation vocabulary: argument kinds, operation specs and their registry.

An operation is declared once, next to its kernel code, with :func:`operation`. The declaration
gives what the real FllumaOne dialect needs of it: its ``OP_*`` token, the id base of its
features (``hole`` -> ``hole_001``), the variable base of the canonical program (``holes``), its
role (one of the seven :data:`ROLES`), its default semantic type, and its keyword arguments in
their one fixed order (``name=`` comes first and ``semantic_type=`` last in every call). Part
exposes every registered operation as a method with exactly that signature (generated from this
registry into :mod:`cadforge.cad.part_operations` by ``python -m cadforge.cad.codegen``).
Importing :mod:`cadforge.cad.vocabulary` registers the whole vocabulary, in its fixed order.

Arguments are stored in the feature tree as JSON:

===============================================  ==============================================
``12`` / ``0.55``                                 a literal
``{"param": "width"}``                            ``params['width']``
``{"neg": "width"}``                              ``-params['width']``
``"through"`` / ``true`` / ``null``               a choice, a flag, None
``{"ref": "plate_001"}``                          another feature
``{"ref": "plate_001", "select": "top_face"}``    a named selector on a feature (``plate.top_face()``)
``{"ref": "plate_001", "edges": "%LINE"}``        a raw CadQuery selector (not writable in the IR)
``[..]``                                          a point, a list of points or of features
===============================================  ==============================================

An arithmetic expression passed in a call is not stored: :meth:`Scope.hoist` declares it as a
derived parameter (real programs carry no arithmetic inside calls) and the call references it.
"""

from __future__ import annotations

import functools
import inspect
import math
import re
from collections.abc import Callable, Container
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, TypeVar, cast

from cadforge.cad.expressions import Expr, Name, Neg
from cadforge.cad.handles import NAMED_SELECTORS, EdgeSelection, FaceSelection, Handle
from cadforge.errors import ArgumentTypeError, OperationError, ParameterError

if TYPE_CHECKING:  # pragma: no cover
    from cadforge.cad.parameters import Parameters

REQUIRED = object()

ROLES = ("primary_body", "secondary_feature", "functional_feature", "functional_cut", "finishing_feature",
         "pattern_feature", "profile_definition")
"""The seven roles of the real dataset's feature lines."""


class Scope(Protocol):
    """What checking an argument needs of the part that records it."""

    @property
    def params(self) -> Container[str]: ...

    def hoist(self, expr: Expr) -> str:
        """Declare an arithmetic argument as a derived parameter; returns its name."""
        ...


class Resolver(Protocol):
    """What resolving a stored argument needs of a build: parameter values and earlier features."""

    @property
    def params(self) -> Parameters: ...

    def value(self, ref: str) -> Any: ...

    def select(self, data: dict[str, Any], single: bool, edges_wanted: bool = False) -> Any: ...


@dataclass(frozen=True)
class _NoParameters:
    """The scope a default value is checked in (defaults are literals: no parameter, no feature)."""

    params: frozenset[str] = frozenset()

    def hoist(self, expr: Expr) -> str:  # pragma: no cover - defaults are literals
        raise ArgumentTypeError("a default value cannot be an expression")


# argument kinds -------------------------------------------------------------------------------
class Kind:
    """How one kind of argument is checked, stored and resolved for the kernel.

    ``python_type`` is the annotation of the argument in :mod:`cadforge.cad.part_operations`;
    ``place`` is where the training IR writes it: ``params`` (PARAMS), ``target`` (TARGET and
    DEP) or ``dep`` (DEP only).
    """

    name = "value"
    python_type = "object"
    place = "params"

    def encode(self, value: Any, where: str, part: Scope) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError

    def resolve(self, data: Any, ctx: Resolver) -> Any:
        return data

    def refs(self, data: Any) -> list[str]:
        return []


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _encode_scalar(value: Any, where: str, part: Scope, what: str) -> Any:
    if isinstance(value, Expr):
        for name in value.names():
            if name not in part.params:
                raise ParameterError(f"{where}: unknown parameter {name!r}")
        if isinstance(value, Name):
            return {"param": value.name}
        if isinstance(value, Neg) and isinstance(value.operand, Name):
            return {"neg": value.operand.name}
        return {"param": part.hoist(value)}
    if _is_number(value):
        if not math.isfinite(value):
            raise ArgumentTypeError(f"{where}: {value!r} is not a finite number")
        return value
    raise ArgumentTypeError(f"{where}: expected a {what} (params['name'] or a number), got {type(value).__name__} {value!r}")


def resolve_scalar(data: Any, ctx: Resolver) -> float:
    """The number a stored scalar stands for under the current parameter values."""
    if isinstance(data, dict):
        if "param" in data:
            return ctx.params.value(data["param"])
        return -ctx.params.value(data["neg"])
    return float(data)


class Length(Kind):
    """A dimension, offset or coordinate: ``params['x']``, ``-params['x']`` or a literal."""

    name = "length"
    python_type = "Expr | float"

    def __init__(self, optional: bool = False):
        self.optional = optional
        if optional:
            self.name = "length|None"
            self.python_type = "Expr | float | None"

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if value is None and self.optional:
            return None
        return _encode_scalar(value, where, part, "length")

    def resolve(self, data: Any, ctx: Resolver) -> Any:
        return None if data is None else resolve_scalar(data, ctx)


class Scalar(Length):
    """A dimensionless number or an angle in degrees."""

    name = "scalar"


class Depth(Kind):
    """``'through'`` (through all; the kernel receives None) or a length."""

    name = "depth"
    python_type = "Expr | float | str | None"

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if value is None or (isinstance(value, str) and value.lower() == "through"):
            return "through"
        return _encode_scalar(value, where, part, "depth ('through' or a length)")

    def resolve(self, data: Any, ctx: Resolver) -> Any:
        return None if data == "through" else resolve_scalar(data, ctx)


class Count(Kind):
    """A count: an int literal (or a parameter, rounded to the nearest int), at least ``minimum``."""

    name = "count"
    python_type = "int | Expr"

    def __init__(self, minimum: int = 1):
        self.minimum = minimum

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if isinstance(value, Expr):
            return _encode_scalar(value, where, part, "count")
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ArgumentTypeError(f"{where}: expected an int count, got {type(value).__name__} {value!r}")
        if value < self.minimum:
            raise ArgumentTypeError(f"{where}: count {value} is below the minimum {self.minimum}")
        return value

    def resolve(self, data: Any, ctx: Resolver) -> Any:
        count = int(math.floor(resolve_scalar(data, ctx) + 0.5))
        if count < self.minimum:
            raise ArgumentTypeError(f"count {count} is below the minimum {self.minimum}")
        return count


class Choice(Kind):
    """One of a fixed set of strings."""

    python_type = "str"

    def __init__(self, *options: str):
        self.options = options
        self.name = "|".join(options)

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if value not in self.options:
            raise ArgumentTypeError(f"{where}: expected one of {', '.join(map(repr, self.options))}, got {value!r}")
        return value


class OptionalChoice(Choice):
    """None or one of a fixed set of strings (the dialect's ``plane=None``)."""

    python_type = "str | None"

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        return None if value is None else super().encode(value, where, part)


class Flag(Kind):
    """A boolean."""

    name = "bool"
    python_type = "bool"

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if not isinstance(value, bool):
            raise ArgumentTypeError(f"{where}: expected True or False, got {value!r}")
        return value


class Point(Kind):
    """A 2D or 3D point (a list of lengths)."""

    def __init__(self, dims: int):
        self.dims = dims
        self.name = f"point{dims}"
        self.python_type = "Sequence[Expr | float]"

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if not isinstance(value, (tuple, list)) or len(value) != self.dims:
            raise ArgumentTypeError(f"{where}: expected a list of {self.dims} coordinates, got {value!r}")
        return [LENGTH.encode(v, f"{where}[{i}]", part) for i, v in enumerate(value)]

    def resolve(self, data: Any, ctx: Resolver) -> Any:
        return tuple(resolve_scalar(v, ctx) for v in data)


class PointList(Kind):
    """A list of 2D points (positions, a polygon's vertices)."""

    name = "points2"
    python_type = "Sequence[Sequence[Expr | float]]"

    def __init__(self, minimum: int = 1):
        self.minimum = minimum

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if not isinstance(value, (list, tuple)) or len(value) < self.minimum:
            raise ArgumentTypeError(f"{where}: expected a list of at least {self.minimum} [x, y] points, got {value!r}")
        return [POINT2.encode(p, f"{where}[{i}]", part) for i, p in enumerate(value)]

    def resolve(self, data: Any, ctx: Resolver) -> Any:
        return [POINT2.resolve(p, ctx) for p in data]


class IntList(Kind):
    """A list of int literals (face indices)."""

    name = "ints"
    python_type = "Sequence[int]"

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if not isinstance(value, (list, tuple)) or any(isinstance(v, bool) or not isinstance(v, int) for v in value):
            raise ArgumentTypeError(f"{where}: expected a list of ints, got {value!r}")
        return list(value)


class FeatureRef(Kind):
    """Another feature's handle of a given kind (``solid``, ``sketch``, ``plane``, ``path``; ``solid|sketch``)."""

    place = "target"

    def __init__(self, kind: str, place: str = "target"):
        self.kinds = tuple(kind.split("|"))
        self.name = kind
        self.python_type = "Handle"
        self.place = place

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if isinstance(value, (FaceSelection, EdgeSelection)) and "solid" in self.kinds and value.handle.part is part:
            if value.selector not in NAMED_SELECTORS:  # a real program's `target=plate.top_face()`: the solid
                raise ArgumentTypeError(f"{where}: a selection standing for its solid must use a named selector")
            return {"ref": value.handle.id, "select": value.selector}
        if not isinstance(value, Handle) or value.part is not part:
            raise ArgumentTypeError(f"{where}: expected a {self.name} feature of this part, got {value!r}")
        if value.kind not in self.kinds:
            raise ArgumentTypeError(f"{where}: expected a {self.name} feature, {value.id} is a {value.kind}")
        return {"ref": value.id}

    def resolve(self, data: Any, ctx: Resolver) -> Any:
        return ctx.value(data["ref"])  # a selection given for a solid stands for the whole solid

    def refs(self, data: Any) -> list[str]:
        return [data["ref"]]


class FeatureList(Kind):
    """A list of features of one kind (the profiles of a loft)."""

    def __init__(self, kind: str, minimum: int = 2, place: str = "dep"):
        self.item = FeatureRef(kind)
        self.minimum = minimum
        self.name = f"list[{kind}]"
        self.python_type = "Sequence[Handle]"
        self.place = place

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if not isinstance(value, (list, tuple)) or len(value) < self.minimum:
            raise ArgumentTypeError(f"{where}: expected a list of at least {self.minimum} {self.item.name} features")
        return [self.item.encode(v, f"{where}[{i}]", part) for i, v in enumerate(value)]

    def resolve(self, data: Any, ctx: Resolver) -> Any:
        return [ctx.value(d["ref"]) for d in data]

    def refs(self, data: Any) -> list[str]:
        return [d["ref"] for d in data]


class PlaneRef(Kind):
    """A sketch plane: a named base plane (``'XY'``, ``'XZ'``, ``'YZ'``) or a workplane feature."""

    name = "plane"
    python_type = "str | Handle"
    NAMES = ("XY", "XZ", "YZ")

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if isinstance(value, str):
            if value not in self.NAMES:
                raise ArgumentTypeError(f"{where}: plane name must be one of {', '.join(self.NAMES)}, got {value!r}")
            return value
        return FeatureRef("plane").encode(value, where, part)

    def resolve(self, data: Any, ctx: Resolver) -> Any:
        import cadquery as cq

        if isinstance(data, str):
            return cq.Plane.named(data)
        return ctx.value(data["ref"])

    def refs(self, data: Any) -> list[str]:
        return [] if isinstance(data, str) else [data["ref"]]

    @property
    def place(self) -> str:  # type: ignore[override]
        return "params"


class Selection(Kind):
    """A face or edge selection on a feature: the kernel gets FaceOn / EdgesOn / FacesOn.

    An edge selection also takes a face selection (a real program's ``chamfer(target=x.top_face())``):
    the kernel then gets the edges of that face.
    """

    place = "target"

    def __init__(self, entity: str, single: bool = False):
        self.entity = entity
        self.single = single
        self.name = "face" if single else entity
        self.python_type = "FaceSelection" if entity == "faces" else "EdgeSelection"

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        ok = isinstance(value, FaceSelection) or (self.entity == "edges" and isinstance(value, EdgeSelection))
        if not ok or not isinstance(value, (FaceSelection, EdgeSelection)) or value.handle.part is not part:
            hint = "x.top_face()" if self.entity == "faces" else "x.top_outer_edges()"
            raise ArgumentTypeError(f"{where}: expected a {self.entity[:-1]} selection such as {hint}, got {value!r}")
        if value.selector in NAMED_SELECTORS:
            return {"ref": value.handle.id, "select": value.selector}
        return {"ref": value.handle.id, self.entity: value.selector}

    def resolve(self, data: Any, ctx: Resolver) -> Any:
        return ctx.select(data, self.single, self.entity == "edges")

    def refs(self, data: Any) -> list[str]:
        return [data["ref"]]


LENGTH = Length()
OPTIONAL_LENGTH = Length(optional=True)
SCALAR = Scalar()
DEPTH = Depth()
POINT2 = Point(2)
POINT3 = Point(3)
POINTS2 = PointList()
FACE = Selection("faces", single=True)
FACES = Selection("faces")
EDGES = Selection("edges")


# operation specs ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Arg:
    """One keyword argument of an operation."""

    name: str
    kind: Kind
    default: Any = REQUIRED
    doc: str = ""

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


@dataclass(frozen=True)
class Variant:
    """What an operation writes when an argument picks its token (``extrude_on_face``'s ``operation``)."""

    base: str
    role: str
    variable: str
    semantic: str


@dataclass(frozen=True)
class OpSpec:
    """Declaration of one modeling operation."""

    token: str
    method: str
    returns: str
    base: str
    variable: str
    role: str
    semantic: str
    args: tuple[Arg, ...]
    kernel: Callable[..., Any] = field(repr=False, compare=False)
    doc: str = ""
    first_solid_rule: bool = False
    ir_fixed: dict[str, Any] = field(default_factory=dict)
    ir_extra: Callable[[dict[str, Any]], dict[str, Any]] | None = field(default=None, repr=False, compare=False)
    variants: dict[str, Variant] = field(default_factory=dict)
    token_for: Callable[[dict[str, Any]], str] | None = field(default=None, repr=False, compare=False)

    @property
    def label(self) -> str:
        """The CamelCase feature label (``hole_pattern`` -> ``HolePattern``)."""
        return "".join(part.capitalize() for part in self.method.split("_"))

    @property
    def tokens(self) -> tuple[str, ...]:
        """Every token the operation may write."""
        return (self.token, *[t for t in self.variants if t != self.token])

    def variant(self, args: dict[str, Any]) -> tuple[str, Variant]:
        """The token and its base, role, variable and semantic for stored arguments."""
        token = self.token_for(args) if self.token_for else self.token
        if token in self.variants:
            return token, self.variants[token]
        return token, Variant(self.base, self.role, self.variable, self.semantic)

    def arg(self, name: str) -> Arg:
        for a in self.args:
            if a.name == name:
                return a
        raise OperationError(f"{self.method} has no argument {name!r}")

    def describe(self) -> dict[str, Any]:
        """JSON-ready description (for ``cadforge ops`` and the vocabulary file)."""
        return {
            "token": self.token, "tokens": list(self.tokens), "method": self.method, "returns": self.returns,
            "id_base": self.base, "variable": self.variable, "role": self.role,
            "first_solid_rule": self.first_solid_rule, "semantic_type": self.semantic, "label": self.label,
            "doc": self.doc, "ir_fixed": self.ir_fixed,
            "args": [{"name": a.name, "kind": a.kind.name, "ir": a.kind.place,
                      "default": None if a.required else a.default, "required": a.required,
                      "doc": a.doc} for a in self.args],
        }


OPERATIONS: dict[str, OpSpec] = {}
"""Registered operations by token, every variant token included; a token several operations write
(``OP_SKETCH``) maps to the first (complete once :mod:`cadforge.cad.vocabulary` is imported)."""

BY_TOKEN: dict[str, list[OpSpec]] = {}
"""Every operation that writes a token (the sketches share ``OP_SKETCH``, told apart by ``ir_fixed``)."""

BY_METHOD: dict[str, OpSpec] = {}
"""Registered operations by Part method name."""

KernelFn = TypeVar("KernelFn", bound=Callable[..., Any])
_WORD = re.compile(r"^[a-z][a-z0-9_]*$")


def operation(token: str, *, returns: str, base: str, variable: str, role: str, semantic: str, args: list[Arg],
              first_solid_rule: bool = False, ir_fixed: dict[str, Any] | None = None,
              ir_extra: Callable[[dict[str, Any]], dict[str, Any]] | None = None,
              variants: dict[str, Variant] | None = None,
              token_for: Callable[[dict[str, Any]], str] | None = None) -> Callable[[KernelFn], KernelFn]:
    """Register a kernel function as a modeling operation (decorator).

    The decorated function receives resolved keyword arguments (floats, cadquery objects,
    :mod:`cadforge.cad.targets` values) and returns the feature's value. Its name becomes the Part
    method name. ``first_solid_rule``: the role is ``primary_body`` when no earlier feature made a
    solid, else ``secondary_feature``. ``ir_fixed``: PARAMS the IR always writes (``profile_type``);
    ``ir_extra(args)``: PARAMS it writes from the stored arguments when the call did not pass them
    (``count``). ``variants`` with ``token_for(args)``: an argument picks the token.
    """

    def decorate(fn: KernelFn) -> KernelFn:
        method = fn.__name__
        all_variants = dict(variants or {})
        for tok in [token, *all_variants]:
            if any(other.ir_fixed == (ir_fixed or {}) for other in BY_TOKEN.get(tok, [])):
                raise OperationError(f"operation token {tok} registered twice with the same ir_fixed")
        if method in BY_METHOD:
            raise OperationError(f"operation method {method} registered twice")
        for r in [role, *[v.role for v in all_variants.values()]]:
            if r not in ROLES:
                raise OperationError(f"{token}: unknown role {r!r}")
        if not (_WORD.match(base) and _WORD.match(variable) and _WORD.match(semantic)):
            raise OperationError(f"{token}: base, variable and semantic must be snake words")
        names = [a.name for a in args]
        if "name" in names or "semantic_type" in names:
            raise OperationError(f"{token}: 'name' and 'semantic_type' are every call's own keywords")
        doc = inspect.getdoc(fn) or ""
        spec = OpSpec(token, method, returns, base, variable, role, semantic, tuple(args), fn, doc.split("\n")[0],
                      first_solid_rule, dict(ir_fixed or {}), ir_extra, all_variants, token_for)
        for tok in spec.tokens:
            OPERATIONS.setdefault(tok, spec)
            BY_TOKEN.setdefault(tok, []).append(spec)
        BY_METHOD[method] = spec
        return fn

    return decorate


class Recorder(Protocol):
    """A part that records operation calls (what an operation method of :class:`Part` calls)."""

    def _record(self, spec: OpSpec, kwargs: dict[str, Any], fixed: dict[str, str] | None = None) -> Handle: ...


Method = TypeVar("Method", bound=Callable[..., Handle])


def recorded(method_name: str) -> Callable[[Method], Method]:
    """Mark a Part method as the call of operation ``method_name`` (decorator of the generated methods).

    Every call is handed to ``Part._record``, which checks the keywords against the declaration
    and names the feature and the unexpected or missing argument (an :class:`OperationError`, as
    for a tree or IR that names a wrong argument), rather than Python's bare ``TypeError``.
    """

    def decorate(method: Method) -> Method:
        @functools.wraps(method)
        def call(self: Recorder, *args: Any, **kwargs: Any) -> Handle:
            if args:
                raise OperationError(f"part.{method_name}() takes keyword arguments only (name=..., ..., semantic_type=...)")
            return self._record(BY_METHOD[method_name], kwargs)

        return cast(Method, call)

    return decorate
