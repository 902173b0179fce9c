"""Colour encoding, the one module that uses colour-science.

colour-science is too slow for the per-frame loop (100-200 ms per 640x480 frame), so it is
used once to build 256-entry lookup tables from the renderer's output encoding to a file's
transfer function; applying a table to a frame is a single indexing operation.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from visemes.errors import LipstimError

# file transfer function -> description recorded in sidecars
TRANSFERS = {
    "srgb": "IEC 61966-2-1 sRGB",
    "bt709": "ITU-R BT.709 OETF",
    "linear": "linear light",
}
SOURCES = ("gamma-2.2",)


@dataclass(frozen=True)
class Encoding:
    """How pixel values relate to light: ``source`` (renderer output) -> ``transfer`` (file)."""

    source: str
    transfer: str

    def describe(self) -> dict:
        return {
            "renderer_output": self.source,
            "transfer": self.transfer,
            "transfer_description": TRANSFERS[self.transfer],
            "primaries": "bt709",
        }


@lru_cache(maxsize=8)
def transfer_lut(source: str, transfer: str) -> np.ndarray:
    """``(256,)`` uint8 table: renderer code value -> file code value.

    ``source`` ``"gamma-2.2"`` decodes as L = V**2.2 (pyrender's shader writes V = L**(1/2.2));
    ``transfer`` ``"srgb"`` or ``"bt709"`` encodes with colour-science's sRGB inverse EOTF or
    BT.709 OETF.  Raises LipstimError for an unknown name.
    """
    import colour

    if source not in SOURCES:
        raise LipstimError(f"unknown renderer encoding '{source}'; valid: {', '.join(SOURCES)}")
    if transfer not in ("srgb", "bt709"):
        raise LipstimError(f"unknown transfer '{transfer}' for 8-bit output; valid: srgb, bt709")
    code = np.arange(256) / 255.0
    linear = colour.models.gamma_function(code, 2.2)
    if transfer == "srgb":
        encoded = colour.models.eotf_inverse_sRGB(linear)
    else:
        encoded = colour.models.oetf_BT709(linear)
    return np.clip(np.round(np.asarray(encoded) * 255.0), 0, 255).astype(np.uint8)


def encode_frame(frame: np.ndarray, lut: np.ndarray) -> np.ndarray:
    """Apply a transfer table: ``(H, W, 3)`` uint8 -> ``(H, W, 3)`` uint8."""
    return lut[frame]


def mean_luminance(frame: np.ndarray, lut_to_linear: np.ndarray | None = None) -> float:
    """Mean relative luminance Y (BT.709 weights) of an 8-bit frame in the renderer encoding."""
    lin = lut_to_linear if lut_to_linear is not None else (np.arange(256) / 255.0) ** 2.2
    rgb = lin[frame]
    return float(np.mean(rgb @ np.array([0.2126, 0.7152, 0.0722])))
