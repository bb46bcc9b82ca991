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


def feature_labels() -> list[str]:
    """Every CamelCase feature label of the vocabulary (one per operation), in registration order."""
    return [spec.label for spec in BY_METHOD.values()]
