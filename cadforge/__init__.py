"""cadforge: open generator of code-native multimodal CAD datasets on OpenCASCADE.

The modeling API is ``Part`` and ``Parameters``::

    from cadforge import Part, Parameters

They are imported lazily (on first use), so ``import cadforge`` stays cheap for tools that do
not touch the kernel.
"""

__version__ = "0.1.0"

from cadforge._deferred_vtk import defer_vtk_import as _defer_vtk_import

_defer_vtk_import()  # before anything imports cadquery: its `import vtk` would load all of VTK

_LAZY = {
    "Part": ("cadforge.cad.part", "Part"),
    "Parameters": ("cadforge.cad.parameters", "Parameters"),
}

__all__ = ["Part", "Parameters", "__version__"]


def __getattr__(name: str) -> object:
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'cadforge' has no attribute {name!r}")
