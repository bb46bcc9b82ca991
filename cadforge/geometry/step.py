"""STEP AP214 writing (atomic and durable, with a deterministic header) and reading."""

from __future__ import annotations

import os
import re
from pathlib import Path

import cadquery as cq
from OCP.IFSelect import IFSelect_RetDone
from OCP.Interface import Interface_Static
from OCP.STEPControl import STEPControl_AsIs, STEPControl_Reader, STEPControl_Writer

from cadforge.cad.part import Part
from cadforge.errors import BuildError
from cadforge.fsio import temp_name, write_bytes

_TIMESTAMP_RE = re.compile(rb"(FILE_NAME\('[^']*',')[^']*(')")
_PRODUCT_RE = re.compile(rb"PRODUCT\('[^']*',\s*'[^']*'")


def write_step(shape, path: str | os.PathLike, product: str = "part", *, fsync: bool = True) -> Path:
    """Write ``shape`` as STEP AP214 to ``path``.

    OCCT writes to a temporary name beside ``path``; the header's time stamp and the product name
    are then fixed, so the same shape always gives the same bytes, whichever process writes it,
    and the result is written durably by :func:`cadforge.fsio.write_bytes` (``fsync=False``:
    atomic but not fsynced, for a staging folder that is fsynced as a whole).
    """
    path = Path(path)
    Interface_Static.SetCVal_s("write.step.schema", "AP214IS")
    writer = STEPControl_Writer()
    if writer.Transfer(shape.wrapped, STEPControl_AsIs) != IFSelect_RetDone:
        raise BuildError("STEP transfer failed")
    raw = temp_name(path)
    try:
        if writer.Write(str(raw)) != IFSelect_RetDone:
            raise BuildError(f"STEP write to {path} failed")
        data = raw.read_bytes()
    finally:
        raw.unlink(missing_ok=True)
    data = _TIMESTAMP_RE.sub(rb"\g<1>1970-01-01T00:00:00\g<2>", data, count=1)
    # OCCT numbers products per process ('... 1', '... 2'); name it ourselves for stable bytes.
    safe = re.sub(r"[^A-Za-z0-9_.\-]", "_", product).encode("ascii")
    data = _PRODUCT_RE.sub(lambda _m: b"PRODUCT('" + safe + b"','" + safe + b"'", data)
    write_bytes(path, data, fsync=fsync)
    return path


def export_step(part: Part, path: str | os.PathLike) -> Path:
    """Build a part and write its solid as STEP AP214 (atomically; deterministic header, product named after the part)."""
    return write_step(part.build(), path, product=part.name)


def read_step(path: str | os.PathLike) -> cq.Shape:
    """Read a STEP file back into one shape."""
    reader = STEPControl_Reader()
    if reader.ReadFile(str(path)) != IFSelect_RetDone:
        raise BuildError(f"cannot read STEP file {path}")
    reader.TransferRoots()
    return cq.Shape.cast(reader.OneShape())
