"""Still frames through OpenImageIO (the one module that uses it).

Formats (``--frames``):

==========  ======  ==========================  =====================================
name        file    samples                     encoding
==========  ======  ==========================  =====================================
png8        .png    8-bit                       sRGB
png16       .png    16-bit                      sRGB
tiff16      .tif    16-bit, zip                 sRGB
exr-half    .exr    half float, zip             linear light, BT.709 chromaticities
exr-float   .exr    32-bit float, zip           linear light, BT.709 chromaticities
==========  ======  ==========================  =====================================

Each file carries its stimulus metadata the way its format can: EXR as typed attributes
(``lipstim:frame`` int, ``lipstim:time`` rational seconds, ``FramesPerSecond`` rational,
strings for the rest), PNG as text chunks, TIFF as JSON in ``ImageDescription``.  OpenImageIO
would stamp TIFF and EXR files with the current time; the stamp is fixed instead (the
sidecar is the record), so the same frame gives the same bytes.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

from visemes.errors import LipstimError

FIXED_DATETIME = "1970:01:01 00:00:00"
BT709_CHROMATICITIES = (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290)


@dataclass(frozen=True)
class FrameFormat:
    """A still-image format: file suffix, sample type, transfer function."""

    name: str
    suffix: str
    dtype: str
    transfer: str

    @property
    def bits(self) -> str:
        return {"uint8": "8-bit", "uint16": "16-bit", "float16": "half float",
                "float32": "32-bit float"}[self.dtype]  # fmt: skip


FORMATS = {
    f.name: f
    for f in (
        FrameFormat("png8", ".png", "uint8", "srgb"),
        FrameFormat("png16", ".png", "uint16", "srgb"),
        FrameFormat("tiff16", ".tif", "uint16", "srgb"),
        FrameFormat("exr-half", ".exr", "float16", "linear"),
        FrameFormat("exr-float", ".exr", "float32", "linear"),
    )
}


def frame_format(name: str) -> FrameFormat:
    """A format by name; LipstimError lists the valid ones."""
    if name not in FORMATS:
        raise LipstimError(f"unknown frame format '{name}'; valid: {', '.join(FORMATS)}")
    return FORMATS[name]


def _attributes(spec, fmt: FrameFormat, metadata: dict) -> None:
    import OpenImageIO as oiio

    spec.attribute("DateTime", FIXED_DATETIME)
    if fmt.suffix == ".exr":
        spec.attribute("compression", "zip")
        spec.attribute("oiio:ColorSpace", "lin_rec709_scene")
        spec.attribute("chromaticities", oiio.TypeDesc("float[8]"), BT709_CHROMATICITIES)
        for key, value in sorted(metadata.items()):
            if isinstance(value, Fraction):
                spec.attribute(key, oiio.TypeDesc("rational"), (value.numerator, value.denominator))
            elif isinstance(value, bool) or not isinstance(value, int | float):
                spec.attribute(key, str(value))
            elif isinstance(value, int):
                spec.attribute(key, oiio.TypeDesc("int"), value)
            else:
                spec.attribute(key, oiio.TypeDesc("float"), float(value))
        return
    spec.attribute("oiio:ColorSpace", "srgb_rec709_scene")
    text = {k: str(v) for k, v in metadata.items()}
    if fmt.suffix == ".tif":
        spec.attribute("compression", "zip")
        spec.attribute("ImageDescription", json.dumps(text, sort_keys=True))
    else:
        for key, value in sorted(text.items()):
            spec.attribute(key, value)


def write_frame(
    path: str | Path, image: np.ndarray, fmt: str | FrameFormat, metadata: dict
) -> Path:
    """Write one frame, atomically.

    Parameters
    ----------
    image : (H, W, 3), already in ``fmt``'s encoding and sample type (uint8 / uint16 code
        values, or float16 / float32 linear light).
    metadata : key -> str / int / float / Fraction (``lipstim:frame``, ``lipstim:time`` ...).
    """
    import OpenImageIO as oiio

    fmt = frame_format(fmt) if isinstance(fmt, str) else fmt
    path = Path(path)
    if image.dtype != np.dtype(fmt.dtype) or image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"{fmt.name} needs (H, W, 3) {fmt.dtype}, got {image.shape} {image.dtype}")
    tmp = path.with_name(f".{path.name}.partial-{os.getpid()}{fmt.suffix}")
    h, w, c = image.shape
    pixel = {"uint8": oiio.UINT8, "uint16": oiio.UINT16, "float16": oiio.HALF,
             "float32": oiio.FLOAT}[fmt.dtype]  # fmt: skip
    spec = oiio.ImageSpec(w, h, c, pixel)
    _attributes(spec, fmt, metadata)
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


def write_png(path: str | Path, image: np.ndarray, metadata: dict[str, str]) -> Path:
    """Write an 8-bit sRGB PNG with text ``metadata``, atomically (``write_frame`` png8)."""
    return write_frame(path, image, "png8", metadata)


def read_frame(path: str | Path) -> tuple[np.ndarray, dict]:
    """An image file's pixels (its own sample type) and its attributes (for checks)."""
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise LipstimError(f"OpenImageIO cannot read {path}: {oiio.geterror()}")
    try:
        spec = inp.spec()
        pixels = inp.read_image(format=spec.format)
        attrs = {a.name: a.value for a in spec.extra_attribs}
    finally:
        inp.close()
    return np.asarray(pixels), attrs
