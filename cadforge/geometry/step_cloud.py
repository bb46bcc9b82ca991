"""The STEP file and the point cloud of a sample, made one way by the release pipeline and by ``cadforge replay``.

The cloud is sampled on the solid read back from the written ``model.step`` (so its ``face_ids``
index the STEP file's faces in ``TopExp`` order), meshed once by
:func:`cadforge.geometry.tessellation.triangulated_copy`, with the sample's seed and point count.
Sampling the built solid instead gives other points (same faces, another parametrisation), so
both callers go through these functions:

- :func:`reread_step` writes ``model.step`` and reads it back;
- :func:`write_surface_cloud` meshes the re-read solid (unless the caller already did: the
  pipeline shares the mesh with the views and the GLB), samples it and writes ``point_cloud.npz``;
- :func:`write_step_and_cloud` is the two in sequence, for a replay.

With the same feature tree, product name, point count and seed, the files are byte-identical.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cadforge.geometry.face_geometry import SolidGeometry
from cadforge.geometry.pointcloud import PointCloud, sample_surface, write_pointcloud_npz
from cadforge.geometry.step import read_step, write_step
from cadforge.geometry.tessellation import triangulated_copy

__all__ = ["CloudInputs", "StepCloud", "reread_step", "write_step_and_cloud", "write_surface_cloud"]

STEP_NAME = "model.step"
CLOUD_NAME = "point_cloud.npz"


@dataclass(frozen=True)
class CloudInputs:
    """What decides a sample's STEP bytes and cloud besides its solid.

    Attributes:
        product: The STEP product name (the release writes the template family's name).
        point_count: Points in the cloud.
        seed: The sampling seed (the release uses the sample's ``seed``).
    """

    product: str
    point_count: int
    seed: int


@dataclass(frozen=True)
class StepCloud:
    """What :func:`write_step_and_cloud` made: the files, the re-read solid, its mesh and the cloud."""

    step_path: Path
    cloud_path: Path
    solid: Any
    meshed: Any
    cloud: PointCloud


def reread_step(shape: Any, path: str | os.PathLike[str], *, product: str, fsync: bool = True) -> Any:
    """Write ``shape`` as STEP to ``path`` (deterministic bytes) and return the solid read back from it."""
    return read_step(write_step(shape, path, product=product, fsync=fsync))


def write_surface_cloud(solid: Any, path: str | os.PathLike[str], *, point_count: int, seed: int,
                        meshed: Any = None, geometry: SolidGeometry | None = None,
                        atomic: bool = True, triangulations: list[Any] | None = None) -> tuple[Any, PointCloud]:
    """Sample the re-read STEP ``solid`` and write the npz: ``(the mesh used, the cloud)``.

    ``meshed`` is the solid's :func:`triangulated_copy` and ``geometry`` its
    :func:`cadforge.geometry.face_geometry.solid_geometry` when the caller has them (made here
    otherwise: the cloud is the same); ``atomic=False`` for a staging folder that is fsynced and
    renamed as a whole. ``triangulations``: ``meshed``'s face triangulations, read once and shared
    with the mesh (:func:`cadforge.geometry.pointcloud.sample_surface`); only used with ``meshed``.
    """
    if meshed is None:
        meshed, triangulations = triangulated_copy(solid), None
    cloud = sample_surface(solid, point_count=point_count, seed=seed, meshed=meshed, geometry=geometry,
                           triangulations=triangulations)
    write_pointcloud_npz(path, cloud, atomic=atomic)
    return meshed, cloud


def write_step_and_cloud(shape: Any, folder: str | os.PathLike[str], inputs: CloudInputs, *,
                         durable: bool = True) -> StepCloud:
    """``model.step`` and ``point_cloud.npz`` of a built solid in ``folder``, as the release pipeline makes them.

    ``durable=False`` neither fsyncs nor renames (a staging folder committed as a whole).
    """
    folder = Path(folder)
    step_path, cloud_path = folder / STEP_NAME, folder / CLOUD_NAME
    solid = reread_step(shape, step_path, product=inputs.product, fsync=durable)
    meshed, cloud = write_surface_cloud(solid, cloud_path, point_count=inputs.point_count, seed=inputs.seed,
                                        atomic=durable)
    return StepCloud(step_path, cloud_path, solid, meshed, cloud)
