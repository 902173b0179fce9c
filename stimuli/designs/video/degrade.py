"""Image degradations for lip-reading studies, on float64 linear-light frames.

Every function here takes and returns ``(H, W, 3)`` float64 **linear light** (decode with
:func:`stimuli.designs.video.light.to_linear`, encode with :func:`~stimuli.designs.video.light.to_code`).
Filters and averages therefore act on light, as the eye receives it, not on code values.
Which operations actually depend on that (``linear_light`` in the sidecar record):

=============  ============  ==========================================================
operation      linear light  notes
=============  ============  ==========================================================
blur           yes           Gaussian, reflecting borders (scipy.ndimage)
bandpass       yes           FFT filter in cycles per face; raised-cosine edges in
                             log frequency; the mean (DC) is kept by default
mosaic         yes           each block's mean light
noise          either        additive Gaussian, in linear light or in code values
oval           yes           outside the ellipse: a uniform fill; feathered edge
crop           no            pixel selection (a rectangle, even size)
invert         no            pixel permutation (rotate 180 degrees, or flip)
equalise       yes           affine map of light to a target mean and RMS contrast
=============  ============  ==========================================================

Units: positions and sizes in pixels of the frame; spatial frequency in cycles per face
(``face_px`` = the face's width in pixels, see :mod:`stimuli.designs.video.framing`); luminance
as relative luminance Y in [0, 1] (BT.709 weights); RMS contrast = std(Y) / mean(Y).
"""

from __future__ import annotations

import math

import numpy as np

from stimuli.designs.video.light import BT709_WEIGHTS, decode, encode, luminance
from visemes.errors import LipstimError

# Gaussian gain exp(-2 pi^2 sigma^2 f^2) = 1/2 at f = HALF_AMPLITUDE / (pi sigma)
HALF_AMPLITUDE = math.sqrt(math.log(2.0) / 2.0)


def _as_image(img: np.ndarray) -> np.ndarray:
    img = np.asarray(img, dtype=np.float64)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"expected an (H, W, 3) image, got {img.shape}")
    return img


def sigma_for_cutoff(cycles_per_face: float, face_px: float) -> float:
    """The Gaussian sigma (pixels) whose gain is 1/2 at ``cycles_per_face``."""
    return HALF_AMPLITUDE * face_px / (math.pi * cycles_per_face)


def blur(img: np.ndarray, sigma_px: float) -> np.ndarray:
    """Gaussian blur with standard deviation ``sigma_px`` (same in x and y)."""
    from scipy.ndimage import gaussian_filter

    img = _as_image(img)
    if sigma_px <= 0:
        return img.copy()
    return gaussian_filter(img, sigma=(sigma_px, sigma_px, 0.0), mode="reflect", truncate=4.0)


def bandpass_gain(
    shape: tuple[int, int], low: float, high: float, face_px: float, rolloff: float = 0.5
) -> np.ndarray:
    """The band-pass filter's gain on an ``(H, W)`` FFT grid (``numpy.fft`` layout).

    Gain 1 between ``low`` and ``high`` cycles per face, 0 further than ``rolloff`` octaves
    outside them, a raised cosine in log2 frequency in between.  ``low = 0`` means a
    low-pass (``high`` only); DC's gain is 0 unless ``low = 0``.
    """
    h, w = shape
    fy = np.fft.fftfreq(h)[:, None]
    fx = np.fft.fftfreq(w)[None, :]
    cpf = np.hypot(fy, fx) * face_px  # cycles per pixel -> cycles per face
    gain = np.ones((h, w))
    with np.errstate(divide="ignore"):
        octave = np.log2(np.maximum(cpf, 1e-12))
    if rolloff > 0:
        above = np.clip((octave - math.log2(high)) / rolloff, 0.0, 1.0)
        gain *= 0.5 * (1 + np.cos(np.pi * above))
    else:
        gain *= cpf <= high
    if low > 0:
        if rolloff > 0:
            below = np.clip((math.log2(low) - octave) / rolloff, 0.0, 1.0)
            gain *= 0.5 * (1 + np.cos(np.pi * below))
        else:
            gain *= cpf >= low
        gain[0, 0] = 0.0
    return gain


def bandpass(
    img: np.ndarray,
    low: float,
    high: float,
    face_px: float,
    rolloff: float = 0.5,
    keep_mean: bool = True,
) -> np.ndarray:
    """Keep spatial frequencies between ``low`` and ``high`` cycles per face.

    The image is mirrored to twice its size before the FFT (so the borders do not wrap
    around into a false edge), filtered with :func:`bandpass_gain`, and cropped back.
    ``keep_mean`` adds each channel's mean back (a band-pass without it has mean 0, which
    is black).  Values that leave [0, 1] are clipped when the frame is encoded.
    """
    img = _as_image(img)
    h, w, _ = img.shape
    mirrored = np.concatenate([img, img[::-1]], axis=0)
    mirrored = np.concatenate([mirrored, mirrored[:, ::-1]], axis=1)
    gain = bandpass_gain((2 * h, 2 * w), low, high, face_px, rolloff)
    spectrum = np.fft.fft2(mirrored, axes=(0, 1))
    out = np.fft.ifft2(spectrum * gain[:, :, None], axes=(0, 1)).real[:h, :w]
    if keep_mean and low > 0:
        out += img.mean(axis=(0, 1))
    return out


def mosaic(img: np.ndarray, block: int) -> np.ndarray:
    """Replace each ``block`` x ``block`` tile (from the top left) by its mean light.

    Tiles cut by the right and bottom edges average only the pixels they hold.
    """
    img = _as_image(img)
    h, w, c = img.shape
    b = int(block)
    if b <= 1:
        return img.copy()
    ph, pw = -h % b, -w % b
    padded = np.pad(img, ((0, ph), (0, pw), (0, 0)))
    weight = np.pad(np.ones((h, w)), ((0, ph), (0, pw)))
    tiles = padded.reshape((h + ph) // b, b, (w + pw) // b, b, c).sum(axis=(1, 3))
    counts = weight.reshape((h + ph) // b, b, (w + pw) // b, b).sum(axis=(1, 3))
    means = tiles / counts[:, :, None]
    return np.repeat(np.repeat(means, b, axis=0), b, axis=1)[:h, :w]


def noise_field(shape: tuple[int, ...], sigma: float, seed: int, frame: int) -> np.ndarray:
    """Gaussian noise for one frame: numpy PCG64 seeded by ``SeedSequence([seed, frame])``.

    The same luminance noise is added to R, G and B (grey noise, no colour speckle).
    """
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(seed), int(frame)])))
    h, w = shape[:2]
    return np.repeat(rng.normal(0.0, sigma, size=(h, w, 1)), 3, axis=2)


def add_noise(
    img: np.ndarray,
    sigma: float,
    seed: int,
    frame: int = 0,
    space: str = "linear",
    transfer="bt709",
) -> np.ndarray:
    """Additive Gaussian noise with standard deviation ``sigma`` (fraction of full scale).

    ``space="linear"`` adds it to linear light; ``"encoded"`` to the code values of
    ``transfer`` (noise that looks uniform across dark and light regions).
    """
    img = _as_image(img)
    n = noise_field(img.shape, sigma, seed, frame)
    if space == "linear":
        return img + n
    return decode(np.clip(encode(img, transfer) + n, 0.0, 1.0), transfer)


def ellipse_weight(
    shape: tuple[int, int], cx: float, cy: float, w: float, h: float, feather: float = 0.0
) -> np.ndarray:
    """``(H, W)`` weight, 1 inside the ellipse (centre ``cx, cy``, full axes ``w, h``, in
    pixels, pixel centres at integer + 0.5), 0 outside, a linear ramp ``feather`` pixels wide
    (measured along the radius at the ellipse's edge) in between."""
    rows, cols = shape
    y = (np.arange(rows) + 0.5)[:, None] - cy
    x = (np.arange(cols) + 0.5)[None, :] - cx
    r = np.sqrt((x / (w / 2)) ** 2 + (y / (h / 2)) ** 2)  # 1 on the ellipse
    if feather <= 0:
        return (r <= 1.0).astype(np.float64)
    scale = min(w, h) / 2
    return np.clip(0.5 - (r - 1.0) * scale / feather, 0.0, 1.0)


def oval(
    img: np.ndarray,
    cx: float,
    cy: float,
    w: float,
    h: float,
    feather: float = 0.0,
    fill: float = 0.18,
) -> np.ndarray:
    """Show only an elliptical window; outside it a uniform grey of linear light ``fill``."""
    img = _as_image(img)
    weight = ellipse_weight(img.shape[:2], cx, cy, w, h, feather)[:, :, None]
    return img * weight + fill * (1.0 - weight)


def crop_box(
    frame_shape: tuple[int, int], cx: float, cy: float, w: int, h: int
) -> tuple[int, int, int, int]:
    """``(top, left, height, width)`` of a ``w`` x ``h`` box centred on ``cx, cy``, moved to
    lie inside the frame and rounded down to even sizes (H.264 yuv420p needs them).  A box
    larger than the frame is a one-line LipstimError (it is not shrunk to fit)."""
    rows, cols = frame_shape
    if w > cols or h > rows:
        raise LipstimError(f"crop {int(w)}x{int(h)} is larger than the {cols}x{rows} frame; "
                           f"give w <= {cols} and h <= {rows}")  # fmt: skip
    w = min(int(w) - int(w) % 2, cols - cols % 2)
    h = min(int(h) - int(h) % 2, rows - rows % 2)
    left = int(round(cx - w / 2))
    top = int(round(cy - h / 2))
    left = min(max(left, 0), cols - w)
    top = min(max(top, 0), rows - h)
    return top, left, h, w


def crop(img: np.ndarray, box: tuple[int, int, int, int]) -> np.ndarray:
    """The ``(top, left, height, width)`` rectangle of the image."""
    top, left, h, w = box
    return np.asarray(img)[top : top + h, left : left + w].copy()


def invert(img: np.ndarray, mode: str = "rotate") -> np.ndarray:
    """Upside-down: ``"rotate"`` 180 degrees in the picture plane (the usual face-inversion
    manipulation; left and right swap too) or ``"flip"`` top to bottom only."""
    img = np.asarray(img)
    if mode == "rotate":
        return img[::-1, ::-1].copy()
    if mode == "flip":
        return img[::-1].copy()
    raise ValueError(f"invert mode must be rotate or flip, got {mode!r}")


def light_stats(images) -> tuple[float, float]:
    """Mean relative luminance and RMS contrast (std / mean of Y) over all pixels of one
    image or an iterable of images (pooled, as one stimulus)."""
    if isinstance(images, np.ndarray):
        images = [images]
    total = total_sq = count = 0.0
    for img in images:
        y = luminance(_as_image(img))
        total += float(y.sum())
        total_sq += float((y * y).sum())
        count += y.size
    if count == 0:
        raise ValueError("no pixels")
    mean = total / count
    var = max(total_sq / count - mean * mean, 0.0)
    return mean, (math.sqrt(var) / mean if mean > 0 else 0.0)


def equalise(
    img: np.ndarray,
    source: tuple[float, float],
    target_mean: float,
    target_rms: float,
) -> np.ndarray:
    """Map light affinely so that an image (or stimulus) with luminance statistics
    ``source = (mean, rms)`` gets ``target_mean`` and ``target_rms``.

    RGB' = k RGB + (m_t - k m), the offset added equally to R, G and B; since the BT.709
    weights sum to 1, Y' = k Y + (m_t - k m) exactly, so mean and std of Y move to the
    targets (until clipping at 0 or 1, which the sidecar record counts).
    """
    img = _as_image(img)
    mean, rms = source
    std, target_std = rms * mean, target_rms * target_mean
    k = target_std / std if std > 0 else 1.0
    return k * img + (target_mean - k * mean)


def clipped_fraction(img: np.ndarray) -> float:
    """Fraction of values outside [0, 1] (they will be clipped when encoded)."""
    img = np.asarray(img)
    return float(np.mean((img < 0.0) | (img > 1.0)))


__all__ = [
    "BT709_WEIGHTS",
    "add_noise",
    "bandpass",
    "bandpass_gain",
    "blur",
    "clipped_fraction",
    "crop",
    "crop_box",
    "ellipse_weight",
    "equalise",
    "invert",
    "light_stats",
    "mosaic",
    "noise_field",
    "oval",
    "sigma_for_cutoff",
]
