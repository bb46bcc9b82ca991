"""STEP AP214 writing (atomic, with a deterministic header) and reading."""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path

import cadquery as cq
from OCP.IFSelect import IFSelect_RetDone
from OCP.Interface import Interface_Static
from OCP.STEPControl import STEPControl_AsIs, STEPControl_Reader, STEPControl_Writer

from .errors import BuildError

_TIMESTAMP_RE = re.compile(r"(FILE_NAME\('[^']*',')[^']*(')")
_PRODUCT_RE = re.compile(r"PRODUCT\('[^']*',\s*'[^']*'")


def write_step(shape, path: str | os.PathLike, product: str = "part") -> Path:
    """Write ``shape`` as STEP AP214 to ``path``.

    The file is written to a temporary file in the same folder, fsynced and renamed into place.
    The header's time stamp and the product name are fixed, so the same shape always gives the
    same bytes, whichever process writes it.
    """
    path = Path(path)
    Interface_Static.SetCVal_s("write.step.schema", "AP214IS")
    writer = STEPControl_Writer()
    if writer.Transfer(shape.wrapped, STEPControl_AsIs) != IFSelect_RetDone:
        raise BuildError("STEP transfer failed")
    fd, tmp = tempfile.mkstemp(prefix=".step-", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        if writer.Write(tmp) != IFSelect_RetDone:
            raise BuildError(f"STEP write to {path} failed")
        text = Path(tmp).read_text(encoding="utf-8", errors="surrogateescape")
        text = _TIMESTAMP_RE.sub(r"\g<1>1970-01-01T00:00:00\g<2>", text, count=1)
        # OCCT numbers products per process ('... 1', '... 2'); name it ourselves for stable bytes.
        safe = re.sub(r"[^A-Za-z0-9_.\-]", "_", product)
        text = _PRODUCT_RE.sub(f"PRODUCT('{safe}','{safe}'", text)
        with open(tmp, "w", encoding="utf-8", errors="surrogateescape") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def read_step(path: str | os.PathLike) -> cq.Shape:
    """Read a STEP file back into one shape."""
    reader = STEPControl_Reader()
    if reader.ReadFile(str(path)) != IFSelect_RetDone:
        raise BuildError(f"cannot read STEP file {path}")
    reader.TransferRoots()
    return cq.Shape.cast(reader.OneShape())
