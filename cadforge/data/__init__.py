"""Reading a release (or its Hub-ready export) for training: :func:`open_release`.

>>> from cadforge.data import open_release, collate_samples
>>> ds = open_release("out/release", split="validation", modalities=("code", "pointcloud"), levels=[3])
>>> item = ds[0]            # {"sample_id": ..., "level": 3, "program": ..., "points": float32 (2048, 3), ...}
"""

from __future__ import annotations

from cadforge.data.release_dataset import (
    DEFAULT_MODALITIES,
    MODALITIES,
    ReleaseDataset,
    collate_samples,
    open_release,
    resolve_split,
)

__all__ = ["DEFAULT_MODALITIES", "MODALITIES", "ReleaseDataset", "collate_samples", "open_release", "resolve_split"]
