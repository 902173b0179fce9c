"""Still frames through OpenImageIO (the one module that uses it)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from visemes.errors import LipstimError


def write_png(path: str | Path, image: np.ndarray, metadata: dict[str, str]) -> Path:
    """Write an 8-bit sRGB PNG with text ``metadata``, atomically.

    Parameters
    ----------
    image : (H, W, 3) uint8, already sRGB-encoded.
    metadata : str -> str, stored as PNG text chunks.
    """
    import OpenImageIO as oiio

    path = Path(path)
    tmp = path.with_name(f".{path.name}.partial-{os.getpid()}.png")
    h, w, c = image.shape
    spec = oiio.ImageSpec(w, h, c, oiio.UINT8)
    spec.attribute("oiio:ColorSpace", "sRGB")
    for key, value in sorted(metadata.items()):
        spec.attribute(key, str(value))
    out = oiio.ImageOutput.create(str(tmp))
    if out is None or not out.open(str(tmp), spec):
        raise LipstimError(f"OpenImageIO cannot write {path}: {oiio.geterror()}")
    ok = out.write_image(np.ascontiguousarray(image))
    out.close()
    if not ok:
        tmp.unlink(missing_ok=True)
        raise LipstimError(f"OpenImageIO failed writing {path}: {oiio.geterror()}")
    os.replace(tmp, path)
    return path
