"""Code values <-> linear light, for image processing on decoded stimuli.

Blur, band-pass, mosaic, masks and luminance equalisation must average *light*, not code
values: averaging two code values of a gamma-encoded file darkens edges and shifts the mean
luminance.  So every degradation decodes a frame to linear light, processes it in float64, and
encodes once at the end.

Decoding uses a 256-entry table per transfer function; encoding float images uses the
closed-form functions (a table cannot take float input).  The formulas are the standard ones
that colour-science implements for the encode stage (:mod:`stimuli.encode.colour`):

* ``"bt709"``: ITU-R BT.709 OETF, V = 4.5 L below L = 0.018, else 1.099 L^0.45 - 0.099
  (colour-science's ``oetf_BT709`` constants);
* ``"srgb"``: IEC 61966-2-1;
* ``"gamma-2.2"``: V = L^(1/2.2), what the renderer's shader writes.

A test checks both directions against colour-science at every 8-bit code.
"""

from __future__ import annotations

import numpy as np

from visemes.errors import LipstimError

TRANSFERS = ("bt709", "srgb", "gamma-2.2")
BT709_WEIGHTS = np.array([0.2126, 0.7152, 0.0722])


def _check(transfer: str) -> None:
    if transfer not in TRANSFERS:
        raise LipstimError(f"unknown transfer '{transfer}'; valid: {', '.join(TRANSFERS)}")


def decode(code: np.ndarray, transfer: str) -> np.ndarray:
    """Float code values in [0, 1] -> linear light (same shape, float64)."""
    _check(transfer)
    v = np.clip(np.asarray(code, dtype=np.float64), 0.0, 1.0)
    if transfer == "bt709":
        return np.where(v < 4.5 * 0.018, v / 4.5, ((v + 0.099) / 1.099) ** (1 / 0.45))
    if transfer == "srgb":
        return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)
    return v**2.2


def encode(linear: np.ndarray, transfer: str) -> np.ndarray:
    """Linear light -> float code values in [0, 1] (input clipped to [0, 1] first)."""
    _check(transfer)
    lin = np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0)
    if transfer == "bt709":
        return np.where(lin < 0.018, 4.5 * lin, 1.099 * lin**0.45 - 0.099)
    if transfer == "srgb":
        return np.where(lin <= 0.0031308, 12.92 * lin, 1.055 * lin ** (1 / 2.4) - 0.055)
    return lin ** (1 / 2.2)


def to_linear_lut(transfer: str) -> np.ndarray:
    """``(256,)`` float64: 8-bit code value -> linear light."""
    return decode(np.arange(256) / 255.0, transfer)


def to_linear(frame: np.ndarray, transfer: str) -> np.ndarray:
    """``(H, W, 3)`` uint8 in ``transfer`` -> float64 linear light."""
    if frame.dtype != np.uint8:
        raise ValueError("frame must be uint8")
    return to_linear_lut(transfer)[frame]


def to_code(linear: np.ndarray, transfer: str) -> np.ndarray:
    """Float linear light -> uint8 code values (clipped, rounded to nearest)."""
    return np.round(encode(linear, transfer) * 255.0).astype(np.uint8)


def luminance(linear: np.ndarray) -> np.ndarray:
    """Relative luminance Y (BT.709 weights) of linear RGB ``(..., 3)`` -> ``(...)``."""
    return np.asarray(linear, dtype=np.float64) @ BT709_WEIGHTS
