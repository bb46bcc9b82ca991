"""Parametric template families: seeded programs that build a :class:`~cadforge.cad.part.Part`.

A family is a function decorated with :func:`template`; it receives a :class:`Sampler` (seeded
random choices that also declare parameters) and a fresh ``Part``, and records the construction.
Families vary feature counts, operation order and roles with the seed, not only dimensions.

    >>> from cadforge.templates import generate
    >>> part = generate("drilled_plate", seed=7)
"""

from __future__ import annotations

import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from cadforge.cad.expressions import Name
from cadforge.cad.parameters import Parameters
from cadforge.cad.part import Part
from cadforge.errors import OperationError

LEVELS = (1, 2, 3, 4)


@dataclass(frozen=True)
class Template:
    """A registered family."""

    name: str
    level: int
    category: str
    description: str
    build: Callable[[Sampler, Part], None]

    def generate(self, seed: int, name: str | None = None) -> Part:
        """Build the family's part for a seed (deterministic)."""
        sampler = Sampler(seed, self.name)
        sample_id = name or self.name
        part = Part(sample_id, category=self.category, parameters=sampler.params, seed=seed, sample_id=sample_id)
        self.build(sampler, part)
        return part


TEMPLATES: dict[str, Template] = {}


def template(name: str, *, level: int, category: str):
    """Register a family build function under ``name`` (decorator)."""

    def decorate(fn: Callable[[Sampler, Part], None]):
        if name in TEMPLATES:
            raise OperationError(f"template {name!r} registered twice")
        if level not in LEVELS:
            raise OperationError(f"template {name!r}: level must be 1-4")
        doc = (fn.__doc__ or "").strip().split("\n")[0]
        TEMPLATES[name] = Template(name, level, category, doc, fn)
        return fn

    return decorate


class Sampler:
    """Seeded random choices for one template instance, declaring parameters as it samples.

    Values are drawn from the inner 80% of each declared [min, max] range and rounded to a step,
    so every sampled value sits strictly inside its range and a +-10% edit always moves it.
    """

    def __init__(self, seed: int, salt: str = ""):
        self.seed = seed
        self.rng = random.Random(f"{salt}:{seed}")
        self.params = Parameters()

    def param(self, name: str, lo: float, hi: float, semantic_type: str, step: float = 0.5) -> Name:
        """Declare a parameter with range [lo, hi] and a sampled value; returns ``params[name]``."""
        inner_lo, inner_hi = lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo)
        raw = self.rng.uniform(inner_lo, inner_hi)
        value = round(round(raw / step) * step, 6)
        if not inner_lo <= value <= inner_hi:
            value = round(raw, 6)
        self.params.add(name, float(value), min=float(lo), max=float(hi), semantic_type=semantic_type)
        return self.params[name]

    def derived(self, name: str, expr, semantic_type: str, min: float | None = None, max: float | None = None) -> Name:
        """Declare a derived parameter (recorded with its expression; bounds computed from its inputs' when omitted)."""
        self.params.add(name, expr, min=min, max=max, semantic_type=semantic_type)
        return self.params[name]

    def integer(self, lo: int, hi: int) -> int:
        """A design count in [lo, hi]."""
        return self.rng.randint(lo, hi)

    def choice(self, options: Sequence):
        return options[self.rng.randrange(len(options))]

    def chance(self, p: float) -> bool:
        return self.rng.random() < p


_FAMILIES_LOADED = False


def _load_families() -> None:
    """Import every ``families_*`` module of this package (each registers its families), once per process."""
    global _FAMILIES_LOADED
    if _FAMILIES_LOADED:  # the package scan cost 0.15 ms a call, on every get_template
        return
    import importlib
    import pkgutil

    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("families_"):
            importlib.import_module(f"{__name__}.{info.name}")
    _FAMILIES_LOADED = True  # not set when an import raised: the next call tries again


def get_template(name: str) -> Template:
    """A registered family by name (ValueError naming it when unknown)."""
    _load_families()
    if name not in TEMPLATES:
        raise OperationError(f"unknown template {name!r}; known: {', '.join(sorted(TEMPLATES))}")
    return TEMPLATES[name]


def all_templates() -> list[Template]:
    """Every registered family, by level then name."""
    _load_families()
    return sorted(TEMPLATES.values(), key=lambda t: (t.level, t.name))


def generate(name: str, seed: int) -> Part:
    """Build family ``name`` for ``seed``."""
    return get_template(name).generate(seed)


def template_operations(t: Template, seeds: Sequence[int] = range(8)) -> list[str]:
    """Operation tokens a family uses over a few seeds (in first-use order)."""
    ops: list[str] = []
    for seed in seeds:
        for node in t.generate(seed).nodes:
            if node.op not in ops:
                ops.append(node.op)
    return ops
