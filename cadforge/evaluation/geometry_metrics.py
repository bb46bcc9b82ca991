"""Geometry metrics: normalized Chamfer distance and F-score between two point clouds.

Both clouds are normalized with the *reference* bounding box: its centre ``c`` is subtracted and
the result divided by ``s``, half of its largest side, so the reference spans two units along
its longest axis. With ``P`` the predicted and ``R`` the reference cloud (normalized)::

    d(P->R) = mean_{p in P} min_{r in R} ||p - r||^2
    CD      = 0.5 * d(P->R) + 0.5 * d(R->P)

i.e. the mean of the two directed mean squared nearest-neighbour distances (the real harness
writes this as ``0.5 * mean d^2`` in each direction: the same number). The F-score at
threshold ``tau`` (Euclidean, normalized units; default 0.01, 1% of the normalized scale ``s``)
is the harmonic mean of precision (share of ``P`` within ``tau`` of ``R``) and recall (share
of ``R`` within ``tau`` of ``P``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

FSCORE_TAU = 0.01
CHAMFER_FORMULA = ("CD = 0.5 * mean_{p in P} min_{r in R} ||p - r||^2 + 0.5 * mean_{r in R} min_{p in P} ||r - p||^2, "
                   "after subtracting the reference bbox centre from both clouds and dividing both by half the "
                   "reference bbox's largest side (the mean of the two directed mean squared nearest-neighbour "
                   "distances; the 0.5 factors are that mean, not a further halving)")
FSCORE_FORMULA = ("F = 2PR/(P+R); P = share of predicted points within tau of the reference cloud, R = share of "
                  "reference points within tau of the predicted cloud; Euclidean distances in normalized units, "
                  "tau = 0.01 (1% of the normalized scale, half the reference bbox's largest side)")


def normalization(bbox_min: Iterable[float], bbox_max: Iterable[float]) -> tuple[np.ndarray, float]:
    """Centre and scale (half the largest side; 1 for a degenerate box) of a reference bbox."""
    lo, hi = np.asarray(list(bbox_min), dtype=np.float64), np.asarray(list(bbox_max), dtype=np.float64)
    half = float(np.max(hi - lo)) / 2.0
    return (lo + hi) / 2.0, (half if half > 0 and math.isfinite(half) else 1.0)


def normalize(points: np.ndarray, centre: np.ndarray, scale: float) -> np.ndarray:
    """``(points - centre) / scale`` in float64."""
    normalized: np.ndarray = (np.asarray(points, dtype=np.float64) - centre) / scale
    return normalized


def directed_sq(a: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray]:
    """Mean squared nearest-neighbour distance from ``a`` to ``b``, and the distances themselves."""
    dist, _ = cKDTree(b, balanced_tree=False, compact_nodes=False).query(a, k=1)  # quicker to build; exact either way
    return float(np.mean(dist ** 2)), dist


def cloud_metrics(pred: np.ndarray, ref: np.ndarray, bbox_min: Iterable[float], bbox_max: Iterable[float],
                  tau: float = FSCORE_TAU) -> dict[str, Any]:
    """Chamfer distance and F-score of a predicted cloud against the reference (both raw)."""
    centre, scale = normalization(bbox_min, bbox_max)
    p, r = normalize(pred, centre, scale), normalize(ref, centre, scale)
    d_pr, dist_pr = directed_sq(p, r)
    d_rp, dist_rp = directed_sq(r, p)
    precision = float(np.mean(dist_pr <= tau))
    recall = float(np.mean(dist_rp <= tau))
    fscore = 0.0 if precision + recall == 0 else 2 * precision * recall / (precision + recall)
    return {"chamfer": 0.5 * d_pr + 0.5 * d_rp, "chamfer_pred_to_ref": d_pr, "chamfer_ref_to_pred": d_rp,
            "fscore": fscore, "fscore_precision": precision, "fscore_recall": recall}


def summarize(values: Iterable[float]) -> dict[str, Any]:
    """``n``, mean, median, P90, P95 (linear interpolation) and max; None when empty."""
    arr = np.asarray([v for v in values if v is not None], dtype=np.float64)
    if arr.size == 0:
        return {"n": 0, "mean": None, "median": None, "p90": None, "p95": None, "max": None}
    return {"n": int(arr.size), "mean": float(arr.mean()), "median": float(np.median(arr)),
            "p90": float(np.percentile(arr, 90)), "p95": float(np.percentile(arr, 95)), "max": float(arr.max())}
