"""The operation vocabulary: argument kinds, operation specs and their registry.

An operation is declared once, next to its kernel code, with :func:`operation`. The
declaration gives its ``OP_*`` token, what it returns, the feature labels and default semantic
role it may carry, and its keyword arguments in their one fixed order. :class:`cadforge.Part`
exposes every registered operation as a method with exactly that signature (generated from this
registry into :mod:`cadforge.cad.part_operations` by ``python -m cadforge.cad.codegen``).
Importing :mod:`cadforge.cad.vocabulary` registers the whole vocabulary, in its fixed order.

Arguments are stored in the feature tree as JSON:

========================  ===============================================
``12`` / ``90.0``         a literal (counts, angles, true constants, 0)
``{"param": "width"}``    a reference to a declared parameter
``{"expr": "width/2"}``   an expression of parameters
``"XY"`` / ``true``       a choice or a flag
``{"ref": "base"}``       another feature
``{"ref": "base", "faces": ">Z"}``  a face selector on a feature
``{"ref": "base", "edges": "|Z"}``  an edge selector on a feature
``[..]``                  a point, a list of points or a list of features
========================  ===============================================
"""

from __future__ import annotations

import functools
import inspect
import math
from collections.abc import Callable, Container
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, TypeVar, cast

from cadforge.cad.expressions import Expr, Name, format_number, parse_expression
from cadforge.cad.handles import FACE_NAMES, EdgeSelection, FaceSelection, Handle
from cadforge.errors import ArgumentTypeError, OperationError, ParameterError

if TYPE_CHECKING:  # pragma: no cover
    from cadforge.cad.parameters import Parameters

REQUIRED = object()

ROLES = ("base_feature", "primary_feature", "secondary_feature", "detail_feature",
         "pattern_feature", "finishing_feature", "construction")
"""Semantic roles a feature may play in the construction."""


class Scope(Protocol):
    """What checking an argument needs of the part that records it: its declared parameter names."""

    @property
    def params(self) -> Container[str]: ...


class Resolver(Protocol):
    """What resolving a stored argument needs of a build: parameter values and earlier features."""

    @property
    def params(self) -> Parameters: ...

    def expression(self, text: str) -> Expr: ...

    def value(self, ref: str) -> Any: ...

    def select(self, ref: str, entity: str, selector: str) -> list[Any]: ...


@dataclass(frozen=True)
class _NoParameters:
    """The scope a default value is checked in (defaults are literals: no parameter, no feature)."""

    params: frozenset[str] = frozenset()


# argument kinds -------------------------------------------------------------------------------
class Kind:
    """How one kind of argument is checked, stored, rendered and resolved for the kernel.

    ``python_type`` is the annotation of the argument in :mod:`cadforge.cad.part_operations`.
    """

    name = "value"
    python_type = "object"

    def encode(self, value: Any, where: str, part: Scope) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError

    def resolve(self, data: Any, ctx: Resolver) -> Any:
        return data

    def refs(self, data: Any) -> list[str]:
        return []

    def render(self, data: Any) -> str:
        return render_value(data)


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _encode_scalar(value: Any, where: str, part: Scope, literal_ok: Callable[[float], bool], what: str) -> Any:
    if isinstance(value, Expr):
        for name in value.names():
            if name not in part.params:
                raise ParameterError(f"{where}: unknown parameter {name!r}")
        if isinstance(value, Name):
            return {"param": value.name}
        return {"expr": value.to_text()}
    if _is_number(value):
        if not math.isfinite(value):
            raise ArgumentTypeError(f"{where}: {value!r} is not a finite number")
        if not literal_ok(value):
            raise ArgumentTypeError(
                f"{where}: literal {value!r} is not allowed for a {what}; declare a parameter "
                "(params.add(...)) and pass params['name'] or an expression of parameters")
        return value
    raise ArgumentTypeError(f"{where}: expected a {what} (params['name'], an expression or a number), "
                            f"got {type(value).__name__} {value!r}")


def _resolve_scalar(data: Any, ctx: Resolver) -> float:
    if isinstance(data, dict):
        if "param" in data:
            return ctx.params.value(data["param"])
        return ctx.params.evaluate(ctx.expression(data["expr"]))
    return float(data)


class Length(Kind):
    """A dimension, offset or coordinate: must come from parameters (the literal 0 is allowed)."""

    name = "length"
    python_type = "Expr | float"

    def __init__(self, optional: bool = False, positive: bool = False):
        self.optional = optional
        self.positive = positive
        if optional:
            self.name = "length|None"
            self.python_type = "Expr | float | None"

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if value is None and self.optional:
            return None
        return _encode_scalar(value, where, part, lambda v: v == 0, "dimension")

    def resolve(self, data: Any, ctx: Resolver) -> Any:
        if data is None:
            return None
        return _resolve_scalar(data, ctx)


class Scalar(Kind):
    """A dimensionless number or an angle in degrees: literals allowed, parameters too."""

    name = "scalar"
    python_type = "Expr | float"

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        return _encode_scalar(value, where, part, lambda v: True, "number")

    def resolve(self, data: Any, ctx: Resolver) -> Any:
        return _resolve_scalar(data, ctx)


class Count(Kind):
    """A count fixed by the design (an int literal, at least ``minimum``)."""

    name = "count"
    python_type = "int"

    def __init__(self, minimum: int = 1):
        self.minimum = minimum

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ArgumentTypeError(f"{where}: expected an int count, got {type(value).__name__} {value!r}")
        if value < self.minimum:
            raise ArgumentTypeError(f"{where}: count {value} is below the minimum {self.minimum}")
        return value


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


class Flag(Kind):
    """A boolean."""

    name = "bool"
    python_type = "bool"

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if not isinstance(value, bool):
            raise ArgumentTypeError(f"{where}: expected True or False, got {value!r}")
        return value


class Point(Kind):
    """A 2D or 3D point whose coordinates are lengths."""

    def __init__(self, dims: int):
        self.dims = dims
        self.name = f"point{dims}"
        self.python_type = "Sequence[Expr | float]"

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if not isinstance(value, (tuple, list)) or len(value) != self.dims:
            raise ArgumentTypeError(f"{where}: expected a tuple of {self.dims} coordinates, got {value!r}")
        return [LENGTH.encode(v, f"{where}[{i}]", part) for i, v in enumerate(value)]

    def resolve(self, data: Any, ctx: Resolver) -> Any:
        return tuple(_resolve_scalar(v, ctx) for v in data)

    def render(self, data: Any) -> str:
        return "(" + ", ".join(render_value(v) for v in data) + ")"


class PointList(Kind):
    """A list of 2D points (a polyline or spline profile)."""

    name = "points2"
    python_type = "Sequence[Sequence[Expr | float]]"

    def __init__(self, minimum: int = 2):
        self.minimum = minimum

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if not isinstance(value, (list, tuple)) or len(value) < self.minimum:
            raise ArgumentTypeError(f"{where}: expected a list of at least {self.minimum} points, got {value!r}")
        return [POINT2.encode(p, f"{where}[{i}]", part) for i, p in enumerate(value)]

    def resolve(self, data: Any, ctx: Resolver) -> Any:
        return [POINT2.resolve(p, ctx) for p in data]

    def render(self, data: Any) -> str:
        return "[" + ", ".join(POINT2.render(p) for p in data) + "]"


class FeatureRef(Kind):
    """Another feature's handle of a given kind (``solid``, ``sketch``, ``plane``, ``path``)."""

    def __init__(self, kind: str):
        self.kind = kind
        self.name = kind
        self.python_type = "Handle"

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if not isinstance(value, Handle) or value.part is not part:
            raise ArgumentTypeError(f"{where}: expected a {self.kind} feature of this part, got {value!r}")
        if value.kind != self.kind:
            raise ArgumentTypeError(f"{where}: expected a {self.kind} feature, {value.id} is a {value.kind}")
        return {"ref": value.id}

    def resolve(self, data: Any, ctx: Resolver) -> Any:
        return ctx.value(data["ref"])

    def refs(self, data: Any) -> list[str]:
        return [data["ref"]]


class FeatureList(Kind):
    """A list of features of one kind (e.g. the sections of a loft)."""

    def __init__(self, kind: str, minimum: int = 2):
        self.item = FeatureRef(kind)
        self.minimum = minimum
        self.name = f"list[{kind}]"
        self.python_type = "Sequence[Handle]"

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if not isinstance(value, (list, tuple)) or len(value) < self.minimum:
            raise ArgumentTypeError(f"{where}: expected a list of at least {self.minimum} {self.item.kind} features")
        return [self.item.encode(v, f"{where}[{i}]", part) for i, v in enumerate(value)]

    def resolve(self, data: Any, ctx: Resolver) -> Any:
        return [ctx.value(d["ref"]) for d in data]

    def refs(self, data: Any) -> list[str]:
        return [d["ref"] for d in data]

    def render(self, data: Any) -> str:
        return "[" + ", ".join(render_value(d) for d in data) + "]"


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


class Selection(Kind):
    """A face or edge selector on a feature; ``single`` picks one face (the largest match)."""

    def __init__(self, entity: str, single: bool = False):
        self.entity = entity
        self.single = single
        self.name = "face" if single else entity
        self.python_type = "FaceSelection" if entity == "faces" else "EdgeSelection"

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        expected = FaceSelection if self.entity == "faces" else EdgeSelection
        if not isinstance(value, expected) or value.handle.part is not part:
            hint = "base.top_face() or base.faces('>Z')" if self.entity == "faces" else "base.edges('|Z')"
            raise ArgumentTypeError(f"{where}: expected a {self.entity[:-1]} selector such as {hint}, got {value!r}")
        return {"ref": value.handle.id, self.entity: value.selector}

    def resolve(self, data: Any, ctx: Resolver) -> Any:
        found = ctx.select(data["ref"], self.entity, data[self.entity])
        if self.single:
            return max(found, key=lambda f: (round(f.Area(), 9), tuple(round(c, 9) for c in f.Center().toTuple())))
        return found

    def refs(self, data: Any) -> list[str]:
        return [data["ref"]]


LENGTH = Length()
OPTIONAL_LENGTH = Length(optional=True)
SCALAR = Scalar()
POINT2 = Point(2)
POINT3 = Point(3)


def render_value(data: Any) -> str:
    """Canonical Python text of a stored argument value."""
    if data is None or isinstance(data, bool):
        return repr(data)
    if _is_number(data):
        return format_number(data)
    if isinstance(data, str):
        return repr(data)
    if isinstance(data, list):
        return "[" + ", ".join(render_value(v) for v in data) + "]"
    if "param" in data:
        return f"params[{data['param']!r}]"
    if "expr" in data:
        return parse_expression(data["expr"]).to_python()
    ref = cast(str, data["ref"])
    if "faces" in data:
        named = FACE_NAMES.get(data["faces"])
        return f"{ref}.{named}()" if named else f"{ref}.faces({data['faces']!r})"
    if "edges" in data:
        return f"{ref}.edges({data['edges']!r})"
    return ref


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

    def default_data(self) -> Any:
        """The stored form of the default value (an argument equal to it is left out of programs and IRs)."""
        return self.kind.encode(self.default, "default", _NoParameters())


@dataclass(frozen=True)
class OpSpec:
    """Declaration of one modeling operation."""

    token: str
    method: str
    returns: str
    labels: tuple[str, ...]
    role: str
    args: tuple[Arg, ...]
    kernel: Callable[..., Any] = field(repr=False, compare=False)
    doc: str = ""

    @property
    def default_label(self) -> str:
        return self.labels[0]

    def arg(self, name: str) -> Arg:
        for a in self.args:
            if a.name == name:
                return a
        raise OperationError(f"{self.method} has no argument {name!r}")

    def describe(self) -> dict[str, Any]:
        """JSON-ready description (for ``cadforge ops`` and the vocabulary file)."""
        return {
            "token": self.token, "method": self.method, "returns": self.returns,
            "labels": list(self.labels), "default_role": self.role, "doc": self.doc,
            "args": [{"name": a.name, "kind": a.kind.name,
                      "default": None if a.required else a.default, "required": a.required,
                      "doc": a.doc} for a in self.args],
        }


OPERATIONS: dict[str, OpSpec] = {}
"""Registered operations by token (complete once :mod:`cadforge.cad.vocabulary` is imported)."""

BY_METHOD: dict[str, OpSpec] = {}
"""Registered operations by Part method name."""

KernelFn = TypeVar("KernelFn", bound=Callable[..., Any])


def operation(token: str, *, returns: str, labels: tuple[str, ...], role: str,
              args: list[Arg]) -> Callable[[KernelFn], KernelFn]:
    """Register a kernel function as a modeling operation (decorator).

    The decorated function receives resolved keyword arguments (floats, cadquery objects) and
    returns the feature's value. Its name becomes the Part method name.
    """

    def decorate(fn: KernelFn) -> KernelFn:
        method = fn.__name__
        if token in OPERATIONS or method in BY_METHOD:
            raise OperationError(f"operation {token} / {method} registered twice")
        if role not in ROLES:
            raise OperationError(f"{token}: unknown role {role!r}")
        doc = inspect.getdoc(fn) or ""
        spec = OpSpec(token, method, returns, tuple(labels), role, tuple(args), fn, doc.split("\n")[0])
        OPERATIONS[token] = spec
        BY_METHOD[method] = spec
        return fn

    return decorate


class Recorder(Protocol):
    """A part that records operation calls (what an operation method of :class:`Part` calls)."""

    def _record(self, spec: OpSpec, kwargs: dict[str, Any], node_id: str | None = None) -> Handle: ...


Method = TypeVar("Method", bound=Callable[..., Handle])


def recorded(token: str) -> Callable[[Method], Method]:
    """Mark a Part method as the call of operation ``token`` (decorator of the generated methods).

    A call whose keywords do not fit the method's signature is handed to ``Part._record``, which
    names the feature and the unexpected or missing argument (an :class:`OperationError`, as for
    a tree or IR that names a wrong argument), rather than Python's bare ``TypeError``.
    """

    def decorate(method: Method) -> Method:
        signature = inspect.signature(method)

        @functools.wraps(method)
        def call(self: Recorder, *args: Any, **kwargs: Any) -> Handle:
            try:
                signature.bind(self, *args, **kwargs)
            except TypeError:
                if args:
                    raise
                return self._record(OPERATIONS[token], kwargs)
            return method(self, *args, **kwargs)

        return cast(Method, call)

    return decorate
