"""The operation vocabulary: every operation module imported, in the vocabulary's fixed order.

Importing this module registers every operation; its :data:`OPERATIONS` is then complete. The
order (primitives, composite bodies, sketches, solid operations, then features) is the order of ``cadforge ops``,
of a release's ``vocab/op_tokens.txt`` and ``vocab/feature_labels.txt`` and of the IR
vocabulary, so it never changes.
"""

from __future__ import annotations

# isort: off
from cadforge.cad import ops_primitive, ops_composite, ops_sketch, ops_solid  # noqa: F401  (the vocabulary order)
from cadforge.cad import ops_feature  # noqa: F401  (registered last)
# isort: on
from cadforge.cad.registry import BY_METHOD, BY_TOKEN, OPERATIONS, OpSpec

__all__ = ["BY_METHOD", "BY_TOKEN", "OPERATIONS", "OpSpec", "feature_labels"]

MODULE_ORDER = ("ops_primitive", "ops_composite", "ops_sketch", "ops_solid", "ops_feature")


def _canonical_order() -> None:
    """Put the registries in the vocabulary's order (module order, then declaration order in the module),
    whichever operation module some caller happened to import first."""
    def key(spec: OpSpec) -> tuple[int, int]:
        module = spec.kernel.__module__.rpartition(".")[2]
        return (MODULE_ORDER.index(module) if module in MODULE_ORDER else len(MODULE_ORDER), spec.kernel.__code__.co_firstlineno)

    specs = sorted(BY_METHOD.values(), key=key)
    BY_METHOD.clear()
    BY_METHOD.update({spec.method: spec for spec in specs})
    tokens = {tok: [s for s in specs if tok in s.tokens] for spec in specs for tok in spec.tokens}
    BY_TOKEN.clear()
    BY_TOKEN.update(tokens)
    OPERATIONS.clear()
    OPERATIONS.update({tok: found[0] for tok, found in tokens.items()})


_canonical_order()


def feature_labels() -> list[str]:
    """Every CamelCase feature label of the vocabulary (one per operation), in registration order."""
    return [spec.label for spec in BY_METHOD.values()]
