"""Colour encoding, the one module that uses colour-science.

lipstim renders in linear light (BT.709 / sRGB primaries, D65) and encodes once, per output:

* **video**: the ITU-R BT.709 OETF, then (in ffmpeg) the BT.709 R'G'B' -> Y'CbCr matrix in
  limited range, and the stream tagged bt709;
* **images** (PNG, TIFF): the IEC 61966-2-1 sRGB encoding (inverse EOTF), 8 or 16 bits;
* **EXR**: linear light, half or float, unencoded.

colour-science is far too slow for the per-frame loop (100-200 ms per 640x480 frame), so it
only *builds* tables, once: a transfer table sampled at L = (k / (N - 1))**2 (dense where the
curves are steep), which the renderer's resolve pass interpolates on the GPU, and the exact
256-entry inverse of each 8-bit encoding.  Tests verify the tables against colour-science's
own functions and the rendered code values against the standards' formulas.

The tables are kept in lipstim's disk cache (:mod:`stimuli.cache`, ``colour/``), keyed by
the transfer, the table size, how it is sampled (:data:`TABLE_SCHEME`) and colour-science's
version.  Importing colour-science takes 0.6-1 s (it imports matplotlib); a process whose
tables are cached never imports it (a short ``lipstim say``: 3.7 s with it, 3.2 s
without).  A cached table is the same array, to the bit.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import lru_cache

import numpy as np

from stimuli.cache import cached_array
from visemes.errors import LipstimError

TABLE_SIZE = 4096
# How transfer tables are sampled (L = (k / (N - 1))**2) and inverses made (code / 255):
# part of their cache key, so change it whenever either changes.
TABLE_SCHEME = "sqrt-spaced-1"
# transfer -> description recorded in sidecars
TRANSFERS = {
    "srgb": "IEC 61966-2-1 sRGB (inverse EOTF)",
    "bt709": "ITU-R BT.709 OETF",
    "linear": "linear light (scene-referred, unencoded)",
}
PRIMARIES = "ITU-R BT.709 / sRGB, D65"


def _encode(transfer: str, linear: np.ndarray) -> np.ndarray:
    import colour

    if transfer == "srgb":
        return np.asarray(colour.models.eotf_inverse_sRGB(linear), dtype=np.float64)
    if transfer == "bt709":
        return np.asarray(colour.models.oetf_BT709(linear), dtype=np.float64)
    raise LipstimError(f"unknown transfer '{transfer}'; valid: srgb, bt709 (or linear for EXR)")


def _decode(transfer: str, code: np.ndarray) -> np.ndarray:
    import colour

    if transfer == "srgb":
        return np.asarray(colour.models.eotf_sRGB(code), dtype=np.float64)
    if transfer == "bt709":
        return np.asarray(colour.models.oetf_inverse_BT709(code), dtype=np.float64)
    raise LipstimError(f"unknown transfer '{transfer}'; valid: srgb, bt709")


def _cached_table(kind: str, transfer: str, size: int, compute) -> np.ndarray:
    """``compute()``, a ``(size,)`` float32 table non-decreasing in [0, 1], through the disk
    cache; read-only."""
    from importlib.metadata import version

    def valid(t: np.ndarray) -> bool:
        return (t.shape == (size,) and t.dtype == np.float32 and bool(np.all(np.isfinite(t)))
                and t.min() >= 0.0 and t.max() <= 1.0 and bool(np.all(np.diff(t) >= 0)))  # fmt: skip

    key = f"{kind}-{transfer}-{size}-{TABLE_SCHEME}-colour-science-{version('colour-science')}"
    table = cached_array("colour", key, compute, valid)
    table.flags.writeable = False
    return table


@lru_cache(maxsize=8)
def transfer_table(transfer: str, size: int = TABLE_SIZE) -> np.ndarray:
    """``(size,)`` float32 code values in [0, 1] of ``transfer`` at L = (k / (size - 1))**2.

    Interpolating linearly in sqrt(L), where the curves are nearly straight, stays within
    0.0002 of an 8-bit and 0.05 of a 16-bit sRGB code; for BT.709 within 0.04 of an 8-bit
    code, the worst case being the interval holding the OETF's small step at L = 0.018.
    """

    def compute():
        u = np.arange(size, dtype=np.float64) / (size - 1)
        return _encode(transfer, u * u).astype(np.float32)

    return _cached_table("transfer", transfer, size, compute)


@lru_cache(maxsize=8)
def inverse_table(transfer: str) -> np.ndarray:
    """``(256,)`` float32 linear light of each 8-bit code of ``transfer``."""

    def compute():
        return _decode(transfer, np.arange(256, dtype=np.float64) / 255.0).astype(np.float32)

    return _cached_table("inverse", transfer, 256, compute)


def describe(transfer: str, bits: str) -> dict:
    """The sidecar's record of one file's colour encoding."""
    return {
        "transfer": transfer,
        "transfer_description": TRANSFERS[transfer],
        "primaries": PRIMARIES,
        "sample_format": bits,
    }


def luminance_weights() -> np.ndarray:
    """Relative luminance Y of linear BT.709 RGB: the Y row of colour-science's RGB->XYZ
    matrix for ITU-R BT.709 (0.2126, 0.7152, 0.0722)."""
    import colour

    return np.asarray(colour.RGB_COLOURSPACES["ITU-R BT.709"].matrix_RGB_to_XYZ[1])


def mean_luminance(image: np.ndarray, transfer: str) -> float:
    """Mean relative luminance of an image (for checks; the renderer measures each frame on
    the GPU): ``uint8`` decoded through :func:`inverse_table`, floats taken as linear."""
    if transfer == "linear":
        lin = np.clip(np.asarray(image, dtype=np.float64), 0.0, 1.0)
    elif image.dtype == np.uint8:
        lin = inverse_table(transfer).astype(np.float64)[image]
    else:
        lin = _decode(transfer, np.asarray(image, dtype=np.float64) / 65535.0)
    return float(np.mean(lin @ luminance_weights()))


def equalising_exposures(
    measured: Mapping[str, float], target: float, exposures: Mapping[str, float] | None = None
) -> dict[str, float]:
    """The exposure that brings each stimulus's mean luminance to ``target``.

    ``measured[name]`` is the mean relative luminance (0..1) rendered at ``exposures[name]``
    (default 1).  Luminance is proportional to exposure until pixels clip at 1, so this is
    exact without clipping and a step of a secant iteration with it.
    """
    if not 0.0 < target < 1.0:
        raise LipstimError(f"target luminance {target} must be between 0 and 1 (e.g. 0.15)")
    out = {}
    for name, y in measured.items():
        if not y > 0.0:
            raise LipstimError(f"stimulus '{name}' has mean luminance {y}; it cannot be scaled")
        out[name] = float((exposures or {}).get(name, 1.0)) * target / float(y)
    return out
