"""Encoding with the real ffmpeg, OpenImageIO and colour-science, checked by probing the files."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from conftest import decode_luma, probe
from stimuli.encode.colour import transfer_lut
from stimuli.encode.ffmpeg import VideoWriter
from visemes.errors import LipstimError


def _write(path, frames, fps):
    with VideoWriter(path, (frames[0].shape[1], frames[0].shape[0]), fps, preset="ultrafast") as w:
        for f in frames:
            w.write(f)


@pytest.mark.parametrize("fps", [Fraction(25), Fraction(30000, 1001), Fraction(60)])
def test_h264_cfr_yuv420p_with_exact_rate(tmp_path, fps):
    frames = [np.full((48, 64, 3), 10 * i, np.uint8) for i in range(12)]
    path = tmp_path / "v.mp4"
    _write(path, frames, fps)
    info = probe(path)
    assert info["codec"] == "h264" and info["pix_fmt"] == "yuv420p"
    assert info["r_frame_rate"] == info["avg_frame_rate"] == fps
    assert info["decoded_frames"] == info["nb_frames"] == 12
    assert (info["width"], info["height"]) == (64, 48)
    assert info["duration_s"] == pytest.approx(float(12 / fps), abs=1e-3)


def test_bt709_matrix_and_tags_pure_red_is_63(tmp_path):
    # BT.709 limited range: Y' = 16 + 219 * 0.2126 = 62.56 -> 63 (BT.601 would give 81).
    red = np.zeros((64, 64, 3), np.uint8)
    red[..., 0] = 255
    path = tmp_path / "red.mp4"
    _write(path, [red] * 3, Fraction(30))
    info = probe(path)
    assert (info["color_primaries"], info["color_trc"], info["colorspace"]) == (1, 1, 1)  # bt709
    y = decode_luma(path)[0]
    assert int(np.median(y)) == 63


def test_same_frames_give_the_same_bytes(tmp_path):
    rng = np.random.default_rng(7)
    frames = [rng.integers(0, 256, (48, 64, 3), dtype=np.uint8) for _ in range(8)]
    _write(tmp_path / "a.mp4", frames, Fraction(30))
    _write(tmp_path / "b.mp4", frames, Fraction(30))
    assert (tmp_path / "a.mp4").read_bytes() == (tmp_path / "b.mp4").read_bytes()


def test_failed_write_leaves_no_file(tmp_path):
    path = tmp_path / "x.mp4"
    with pytest.raises(RuntimeError):
        with VideoWriter(path, (64, 48), Fraction(30)) as w:
            w.write(np.zeros((48, 64, 3), np.uint8))
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(LipstimError, match="must be even"):
        VideoWriter(path, (63, 48), Fraction(30))


def test_transfer_tables_match_the_standards():
    # Hand formulas: L = (v/255)^2.2; sRGB: 12.92 L below 0.0031308, else 1.055 L^(1/2.4) - 0.055;
    # BT.709 OETF: 4.5 L below 0.018, else 1.099 L^0.45 - 0.099.
    srgb, bt709 = transfer_lut("gamma-2.2", "srgb"), transfer_lut("gamma-2.2", "bt709")
    for v in (0, 1, 5, 64, 128, 200, 255):
        lin = (v / 255) ** 2.2
        s = 12.92 * lin if lin <= 0.0031308 else 1.055 * lin ** (1 / 2.4) - 0.055
        b = 4.5 * lin if lin < 0.018 else 1.099 * lin**0.45 - 0.099
        assert srgb[v] == round(s * 255), v
        assert bt709[v] == round(b * 255), v
    with pytest.raises(LipstimError, match="valid: srgb, bt709"):
        transfer_lut("gamma-2.2", "pq")


def test_png_frames_carry_metadata(tmp_path):
    import OpenImageIO as oiio

    from stimuli.encode.frames import write_png

    img = np.zeros((10, 12, 3), np.uint8)
    img[2, 3] = (255, 128, 7)
    path = write_png(tmp_path / "f.png", img, {"lipstim:frame": "4", "lipstim:fps": "30/1"})
    inp = oiio.ImageInput.open(str(path))
    spec = inp.spec()
    back = inp.read_image(format=oiio.UINT8)
    inp.close()
    assert spec.getattribute("lipstim:frame") == "4"
    assert np.array_equal(back, img)
    assert [p.name for p in tmp_path.iterdir()] == ["f.png"]
