"""Kept importable for callers not yet moved: the embedded state is :mod:`cadforge.release.sqlite_store`."""

from cadforge.errors import SpecMismatch
from cadforge.release.sqlite_store import SqliteReleaseStore as ReleaseState

__all__ = ["ReleaseState", "SpecMismatch"]
