"""Degradations, measured on the processed images (numpy FFT, moments, block means)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stimuli.designs.video import degrade
from stimuli.designs.video.light import decode, encode, luminance, to_code, to_linear
from visemes.errors import LipstimError


def radial_power(img: np.ndarray, face_px: float):
    """Power of the mean-free luminance at each FFT bin, and the bin's cycles per face."""
    y = luminance(img)
    spec = np.abs(np.fft.fft2(y - y.mean())) ** 2
    h, w = y.shape
    f = np.hypot(np.fft.fftfreq(h)[:, None], np.fft.fftfreq(w)[None, :]) * face_px
    return spec, f


def white_noise(shape=(128, 128), seed=0):
    rng = np.random.default_rng(seed)
    return np.repeat(rng.uniform(0.2, 0.8, shape)[:, :, None], 3, axis=2)


# -- light -------------------------------------------------------------------------------


@pytest.mark.parametrize("transfer", ["bt709", "srgb"])
def test_transfer_functions_agree_with_colour_science(transfer):
    import colour

    code = np.arange(256) / 255.0
    theirs = {
        "bt709": (colour.models.oetf_inverse_BT709, colour.models.oetf_BT709),
        "srgb": (colour.models.eotf_sRGB, colour.models.eotf_inverse_sRGB),
    }[transfer]
    assert np.allclose(decode(code, transfer), theirs[0](code), atol=1e-12)
    assert np.allclose(encode(code, transfer), theirs[1](code), atol=1e-12)


@pytest.mark.parametrize("transfer", ["bt709", "srgb", "gamma-2.2"])
def test_every_code_value_survives_decode_encode(transfer):
    codes = np.arange(256, dtype=np.uint8).reshape(16, 16, 1).repeat(3, axis=2)
    assert np.array_equal(to_code(to_linear(codes, transfer), transfer), codes)


# -- blur --------------------------------------------------------------------------------


def test_blur_of_an_impulse_has_variance_sigma_squared_and_keeps_the_light():
    img = np.zeros((81, 81, 3))
    img[40, 40] = 1.0
    out = degrade.blur(img, 2.5)[:, :, 0]
    yy, xx = np.mgrid[:81, :81] - 40
    assert out.sum() == pytest.approx(1.0, abs=1e-9)
    assert (out * xx**2).sum() / out.sum() == pytest.approx(2.5**2, rel=0.01)
    assert (out * yy**2).sum() / out.sum() == pytest.approx(2.5**2, rel=0.01)


def test_blur_in_cycles_per_face_halves_the_amplitude_at_that_frequency():
    face_px, cpf = 256.0, 16.0
    sigma = degrade.sigma_for_cutoff(cpf, face_px)
    img = np.zeros((256, 256, 3))
    img[128, 128] = 1.0
    gain = np.abs(np.fft.fft2(degrade.blur(img, sigma)[:, :, 0]))
    f = np.fft.fftfreq(256) * face_px  # cycles per face along one axis
    k = int(np.argmin(np.abs(f - cpf)))
    assert f[k] == cpf
    assert gain[0, k] == pytest.approx(0.5, abs=0.01)
    assert gain[k, 0] == pytest.approx(0.5, abs=0.01)


def test_blur_averages_light_not_code_values():
    # One-pixel black/white stripes blurred flat are half the light: the BT.709 code for
    # linear 0.5 is 180, not the 128 that averaging code values would give.
    stripes = np.zeros((32, 32, 3), dtype=np.uint8)
    stripes[:, ::2] = 255
    out = to_code(degrade.blur(to_linear(stripes, "bt709"), 4.0), "bt709")
    assert abs(int(np.median(out)) - round(encode(0.5, "bt709") * 255)) <= 1
    assert int(np.median(out)) > 170


# -- band-pass ---------------------------------------------------------------------------


def test_bandpass_keeps_the_band_and_removes_the_rest():
    img = white_noise()
    face_px, low, high, rolloff = 128.0, 4.0, 16.0, 0.5
    out = degrade.bandpass(img, low, high, face_px, rolloff)
    p_in, f = radial_power(img, face_px)
    p_out, _ = radial_power(out, face_px)
    inside = (f >= low) & (f <= high)
    outside = (f < low / 2**rolloff) | (f > high * 2**rolloff)
    assert p_out[inside].sum() / p_in[inside].sum() > 0.8
    assert p_out[outside].sum() / p_in[outside].sum() < 0.01
    assert out.mean() == pytest.approx(img.mean(), abs=1e-9)  # the mean light is kept


def test_bandpass_without_keep_mean_is_mean_free_and_is_deterministic():
    img = white_noise(seed=3)
    a = degrade.bandpass(img, 2.0, 8.0, 100.0, keep_mean=False)
    b = degrade.bandpass(img, 2.0, 8.0, 100.0, keep_mean=False)
    assert np.array_equal(a, b)
    assert abs(a.mean()) < 1e-3


def test_low_pass_keeps_dc_and_ideal_filter_has_hard_edges():
    g = degrade.bandpass_gain((64, 64), 0.0, 8.0, 64.0, rolloff=0.0)
    f = np.hypot(np.fft.fftfreq(64)[:, None], np.fft.fftfreq(64)[None, :]) * 64
    assert g[0, 0] == 1.0
    assert np.array_equal(g, (f <= 8.0).astype(float))


# -- mosaic ------------------------------------------------------------------------------


def test_mosaic_blocks_hold_their_mean_light():
    img = white_noise((50, 70), seed=2)
    out = degrade.mosaic(img, 8)
    for top in range(0, 50, 8):
        for left in range(0, 70, 8):
            tile = out[top : top + 8, left : left + 8]
            assert np.ptp(tile) == 0.0
            src = img[top : top + 8, left : left + 8]
            assert tile[0, 0, 0] == pytest.approx(src[:, :, 0].mean(), abs=1e-12)


# -- noise -------------------------------------------------------------------------------


def test_noise_is_seeded_per_frame_and_has_the_asked_sigma():
    grey = np.full((200, 200, 3), 0.4)
    a = degrade.add_noise(grey, 0.05, seed=7, frame=0)
    assert np.array_equal(a, degrade.add_noise(grey, 0.05, seed=7, frame=0))
    assert not np.array_equal(a, degrade.add_noise(grey, 0.05, seed=8, frame=0))
    assert not np.array_equal(a, degrade.add_noise(grey, 0.05, seed=7, frame=1))
    assert (a - grey).std() == pytest.approx(0.05, rel=0.03)
    assert np.array_equal(a[:, :, 0], a[:, :, 2])  # grey noise, no colour speckle
    enc = degrade.add_noise(grey, 0.05, seed=7, space="encoded", transfer="bt709")
    assert (encode(enc, "bt709") - encode(grey, "bt709")).std() == pytest.approx(0.05, rel=0.03)


# -- oval, crop, invert ------------------------------------------------------------------


def test_oval_shows_only_the_ellipse():
    img = white_noise((120, 160), seed=4)
    out = degrade.oval(img, cx=80, cy=60, w=80, h=40, feather=0.0, fill=0.18)
    inside = degrade.ellipse_weight((120, 160), 80, 60, 80, 40) == 1.0
    assert np.array_equal(out[inside], img[inside])
    assert np.all(out[~inside] == 0.18)
    assert inside.mean() == pytest.approx(math.pi / 4 * 80 * 40 / (120 * 160), rel=0.02)


def test_feathered_oval_ramps_over_the_feather_width():
    w = degrade.ellipse_weight((101, 201), 100.5, 50.5, 100, 100, feather=10.0)
    row = w[50, 100:]  # from the centre to the right edge; the ellipse edge is 50 px out
    assert row[0] == 1.0 and row[-1] == 0.0
    ramp = np.flatnonzero((row > 0) & (row < 1))
    assert 9 <= len(ramp) <= 11 and abs(ramp.mean() - 50) <= 1


@settings(max_examples=60, deadline=None)
@given(
    st.integers(16, 200),
    st.integers(16, 200),
    st.floats(-50, 250),
    st.floats(-50, 250),
    st.integers(2, 300),
    st.integers(2, 300),
)
def test_crop_box_is_even_and_inside_the_frame(rows, cols, cx, cy, w, h):
    """A box that fits is even and moved inside the frame; one larger than the frame is an
    error (it is not shrunk to fit)."""
    if w > cols or h > rows:
        with pytest.raises(LipstimError, match=f"is larger than the {cols}x{rows} frame"):
            degrade.crop_box((rows, cols), cx, cy, w, h)
        return
    top, left, bh, bw = degrade.crop_box((rows, cols), cx, cy, w, h)
    assert bh % 2 == 0 and bw % 2 == 0 and bh >= 2 and bw >= 2
    assert 0 <= top and top + bh <= rows and 0 <= left and left + bw <= cols


def test_crop_takes_the_box():
    img = np.arange(40 * 60 * 3, dtype=float).reshape(40, 60, 3)
    box = degrade.crop_box((40, 60), 30, 20, 20, 10)
    assert box == (15, 20, 10, 20)
    assert np.array_equal(degrade.crop(img, box), img[15:25, 20:40])


def test_inversion_rotates_or_flips():
    img = white_noise((30, 40), seed=5)
    rot = degrade.invert(img, "rotate")
    assert np.array_equal(rot[0, 0], img[-1, -1]) and np.array_equal(rot[-1, 0], img[0, -1])
    assert np.array_equal(degrade.invert(rot, "rotate"), img)
    flip = degrade.invert(img, "flip")
    assert np.array_equal(flip[0], img[-1]) and np.array_equal(flip[:, 0], img[::-1, 0])


# -- equalisation ------------------------------------------------------------------------


def test_equalise_reaches_the_target_mean_and_rms_contrast():
    img = white_noise((64, 64), seed=6) * 0.5
    src = degrade.light_stats(img)
    out = degrade.equalise(img, src, target_mean=0.3, target_rms=0.2)
    y = luminance(out)
    assert y.mean() == pytest.approx(0.3, rel=1e-9)
    assert y.std() / y.mean() == pytest.approx(0.2, rel=1e-9)
    assert degrade.clipped_fraction(out) == 0.0


def test_light_stats_pool_frames_as_one_stimulus():
    a, b = np.full((4, 4, 3), 0.2), np.full((4, 4, 3), 0.6)
    mean, rms = degrade.light_stats([a, b])
    assert mean == pytest.approx(0.4)
    assert rms == pytest.approx(0.2 / 0.4)
