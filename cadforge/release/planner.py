"""Deterministic planning: slot levels by quota, templates within levels, seeds per attempt."""

from __future__ import annotations

import hashlib
import random
from collections.abc import Sequence
from functools import lru_cache

from cadforge.release.records import Candidate
from cadforge.release.spec import ReleaseSpec
from cadforge.templates import LEVELS, all_templates

__all__ = ["Candidate", "Planner", "derive_seed", "level_targets", "planner_for"]


def level_targets(samples: int, quotas: Sequence[float]) -> dict[int, int]:
    """Samples per level by largest-remainder rounding (ties go to the lower level)."""
    exact = [samples * q / 100.0 for q in quotas]
    counts = [int(x) for x in exact]
    order = sorted(range(4), key=lambda i: (-(exact[i] - counts[i]), i))
    for i in order[: samples - sum(counts)]:
        counts[i] += 1
    return {LEVELS[i]: counts[i] for i in range(4)}


def derive_seed(*parts: object) -> int:
    """A 31-bit seed from any parts (stable across platforms and Python versions)."""
    digest = hashlib.sha256(":".join(map(str, parts)).encode()).digest()
    return int.from_bytes(digest[:4], "big") & 0x7FFFFFFF


class Planner:
    """Plans slots 1..N of a release (pure function of the spec)."""

    def __init__(self, spec: ReleaseSpec):
        self.spec = spec
        self.targets = level_targets(spec.samples, spec.quotas)
        levels = [lvl for lvl in LEVELS for _ in range(self.targets[lvl])]
        random.Random(derive_seed(spec.seed, "levels")).shuffle(levels)
        self.slot_levels = levels  # slot k (1-based) has level levels[k-1]
        self.ordinal: list[int] = []
        seen = dict.fromkeys(LEVELS, 0)
        for lvl in levels:
            self.ordinal.append(seen[lvl])
            seen[lvl] += 1
        chosen = set(spec.templates) if spec.templates is not None else None
        self.templates: dict[int, list[str]] = {}
        for lvl in LEVELS:
            names = sorted(t.name for t in all_templates() if t.level == lvl and (chosen is None or t.name in chosen))
            random.Random(derive_seed(spec.seed, "templates", lvl)).shuffle(names)
            self.templates[lvl] = names

    @property
    def slots(self) -> range:
        return range(1, self.spec.samples + 1)

    def level(self, slot: int) -> int:
        return self.slot_levels[slot - 1]

    def candidate(self, slot: int, attempt: int) -> Candidate:
        """The candidate for a slot's attempt: templates rotate evenly within the level, and after two
        failed attempts on one family the slot moves on to the next family of its level."""
        lvl = self.level(slot)
        names = self.templates[lvl]
        rotation = self.ordinal[slot - 1] + attempt // 2
        return Candidate(slot, attempt, lvl, names[rotation % len(names)], derive_seed(self.spec.seed, slot, attempt))


@lru_cache(maxsize=8)
def planner_for(spec_json: str) -> Planner:
    return Planner(ReleaseSpec.model_validate_json(spec_json))
