"""Keep ``import vtk`` from loading all of VTK until something uses it.

cadquery imports ``OCP.IVtkOCC`` and ``OCP.IVtkVTK``, whose first line is ``import vtk``: the
``vtk`` package imports every VTK module (about 100 extension modules and their libraries,
~1,500 of the ~3,400 memory mappings of a pipeline worker, ~80 MB resident, ~1 s of import).
cadforge never draws through VTK (cadquery's own VTK calls import the ``vtkmodules`` they need),
but every candidate's ``fork`` copies, and every child's exit tears down, each of those mappings.

:func:`defer_vtk_import` puts a stand-in ``vtk`` module in ``sys.modules`` before cadquery is
imported; the first attribute read from it imports the real package, replaces the stand-in in
``sys.modules`` and copies its names into the stand-in (so ``vtk.X`` works through either).
Measured after ``preload_pipeline`` (2-core VM, CPU time, separate processes interleaved): 3,420
-> 1,892 mappings, a bare fork 6.4-7.0 -> 4.4-4.9 ms, the child's exit 7.4-7.8 -> 5.2-5.9 ms.
Set ``CADFORGE_EAGER_VTK=1`` to import VTK as before.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
import types
from typing import Any

__all__ = ["defer_vtk_import"]


def defer_vtk_import() -> bool:
    """Install the stand-in ``vtk`` module; False where VTK is imported already, absent, or eager is asked for."""
    if "vtk" in sys.modules or os.environ.get("CADFORGE_EAGER_VTK") == "1":
        return False
    try:
        spec = importlib.util.find_spec("vtk")
    except (ImportError, ValueError):
        return False
    if spec is None:
        return False
    stub = types.ModuleType("vtk", "VTK: imported in full on first use (cadforge._deferred_vtk)")
    stub.__spec__ = spec
    stub.__file__ = spec.origin

    def __getattr__(name: str) -> Any:  # PEP 562: only names the stand-in does not hold yet
        if name.startswith("__") and name.endswith("__"):
            raise AttributeError(name)  # introspection (copy, pickle, doctest) does not load VTK
        if sys.modules.get("vtk") is stub:
            del sys.modules["vtk"]
            try:
                real = importlib.import_module("vtk")
            except BaseException:
                sys.modules["vtk"] = stub
                raise
            stub.__dict__.update((k, v) for k, v in real.__dict__.items() if k not in ("__getattr__", "__spec__"))
        return getattr(sys.modules["vtk"], name)

    stub.__getattr__ = __getattr__  # type: ignore[method-assign]
    sys.modules["vtk"] = stub
    return True
