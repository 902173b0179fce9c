"""Encoding with the real ffmpeg and OpenImageIO, checked by probing and decoding the files."""

from __future__ import annotations

import hashlib
from fractions import Fraction

import numpy as np
import pytest

from conftest import decode_audio, decode_luma, locate, probe, streams
from stimuli.encode.audio import Audio, place_audio, read_wav, write_wav
from stimuli.encode.ffmpeg import VideoWriter
from stimuli.encode.frames import FORMATS, read_frame, write_frame, write_png
from visemes.errors import LipstimError

RATE = 48000


def _write(path, frames, fps, **kw):
    size = (frames[0].shape[1], frames[0].shape[0])
    with VideoWriter(path, size, fps, preset="ultrafast", **kw) as w:
        for f in frames:
            w.write(f)


def _burst(n=480):
    """A 10 ms Hann-windowed chirp: one sharp, unique correlation peak."""
    t = np.arange(n) / RATE
    return (12000 * np.hanning(n) * np.sin(2 * np.pi * (500 * t + 375000 * t * t))).astype(np.int16)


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


def test_frame_n_is_stamped_at_n_over_fps(tmp_path):
    import av

    fps = Fraction(30000, 1001)
    _write(tmp_path / "v.mp4", [np.zeros((48, 64, 3), np.uint8)] * 10, fps)
    with av.open(str(tmp_path / "v.mp4")) as c:
        times = [Fraction(f.pts) * c.streams.video[0].time_base for f in c.decode(video=0)]
    assert times == [Fraction(n) / fps for n in range(10)]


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


def _chroma_planes(path):
    """The first frame's Cb and Cr planes, ``(H/2, W/2)`` uint8 each."""
    import av

    with av.open(str(path)) as c:
        frame = next(c.decode(video=0))
        planes = []
        for plane in frame.planes[1:3]:
            buf = np.frombuffer(bytes(plane), np.uint8).reshape(plane.height, plane.line_size)
            planes.append(buf[:, : plane.width].astype(int))
    return planes


def test_chroma_is_sited_left_where_h264_decoders_put_it(tmp_path):
    # A one-pixel red column on grey, at an even and at an odd luma column, coded losslessly
    # (crf 0) so only the 4:2:0 conversion shapes the chroma.  Sited "left", chroma sample j
    # lies on luma column 2j: a column at 2j peaks at sample j, symmetric about it; a column
    # at 2j + 1 falls halfway between samples j and j + 1, which get the same value.  Sited at
    # the block centre (swscale's default) both columns would land on sample j alone.
    from stimuli.designs.video.decode import iter_frames

    for x in (20, 21):
        img = np.full((16, 64, 3), 118, np.uint8)
        img[:, x] = (255, 0, 0)
        path = tmp_path / f"line{x}.mp4"
        _write(path, [img] * 2, Fraction(30), crf=0)
        cr = _chroma_planes(path)[1][4]
        j = x // 2
        if x % 2 == 0:
            assert cr[j] == cr.max() and cr[j] > 170
            assert abs(cr[j - 1] - cr[j + 1]) <= 1
        else:
            assert abs(cr[j] - cr[j + 1]) <= 1 and min(cr[j], cr[j + 1]) > 150
            assert abs(cr[j - 1] - cr[j + 2]) <= 1
        # Read back as RGB (the decoder lipstim's designs use), the column stays centred on x.
        rgb = next(iter_frames(path)).astype(int)[8]
        assert np.abs(rgb[x - 3 : x] - rgb[x + 3 : x : -1]).max() <= 2


def test_default_rate_control_is_veryfast_crf_without_macroblock_tree(tmp_path):
    # A still textured scene with one small textured patch moving across it, as a mouth moves
    # in a still face.  The options come from the stream itself (x264's SEI), and the moving
    # patch must come out nearly as well as the still background (crf 18).
    rng = np.random.default_rng(7)
    scene = (rng.random((96, 128, 1)) * 60 + 100).astype(np.uint8).repeat(3, axis=2)
    patch = (rng.random((16, 16, 1)) * 200 + 20).astype(np.uint8).repeat(3, axis=2)
    frames, moving = [], np.zeros((24, 96, 128), bool)
    for i in range(24):
        f = scene.copy()
        x = 16 + 3 * i
        f[40:56, x : x + 16] = patch
        moving[i, 40:56, x : x + 16] = True
        frames.append(f)
    path = tmp_path / "m.mp4"
    with VideoWriter(path, (128, 96), Fraction(30)) as w:
        for f in frames:
            w.write(f)
    options = path.read_bytes().split(b"options: ")[1].split(b"\x00")[0].decode().split()
    options = dict(o.split("=", 1) for o in options if "=" in o)
    assert options["rc"] == "crf" and float(options["crf"]) == 18
    assert options["mbtree"] == "0"
    assert (options["subme"], options["me"], options["ref"]) == ("2", "hex", "1")  # veryfast
    # Y' of the source through the same BT.709 limited-range matrix (grey: R = G = B).
    source = 16 + np.asarray(frames, np.float64)[..., 0] * 219 / 255
    decoded = np.asarray(decode_luma(path), np.float64)
    psnr = lambda m: 10 * np.log10(255**2 / np.mean((decoded[m] - source[m]) ** 2))  # noqa: E731
    # Measured: 37.3 dB moving, 44.3 still; x264's medium with its macroblock tree gives the
    # patch 35.6 against 44.7 (the tree starves what moves), which these bounds reject.
    assert psnr(moving) > 36
    assert psnr(moving) > psnr(~moving) - 8


def test_webm_is_vp9_bt709_with_every_frame(tmp_path):
    red = np.zeros((48, 64, 3), np.uint8)
    red[..., 0] = 255
    _write(tmp_path / "v.mp4", [red] * 9, Fraction(25), webm=tmp_path / "v.webm")
    info = probe(tmp_path / "v.webm")
    assert info["codec"] == "vp9" and info["pix_fmt"] == "yuv420p"
    assert info["decoded_frames"] == 9 and (info["width"], info["height"]) == (64, 48)
    assert (info["color_primaries"], info["color_trc"], info["colorspace"]) == (1, 1, 1)
    assert abs(int(np.median(decode_luma(tmp_path / "v.webm")[0])) - 63) <= 1
    # Matroska's chroma siting elements: ChromaSitingHorz 1 (left), ChromaSitingVert 2 (half).
    data = (tmp_path / "v.webm").read_bytes()
    assert b"\x55\xb7\x81\x01" in data and b"\x55\xb8\x81\x02" in data
    assert probe(tmp_path / "v.mp4")["decoded_frames"] == 9  # one ffmpeg, both files


def test_same_frames_and_audio_give_the_same_bytes(tmp_path):
    rng = np.random.default_rng(7)
    frames = [rng.integers(0, 256, (48, 64, 3), dtype=np.uint8) for _ in range(8)]
    audio = (rng.normal(0, 3000, 12800).astype(np.int16), RATE)
    for name in ("a", "b"):
        _write(tmp_path / f"{name}.mp4", frames, Fraction(30), webm=tmp_path / f"{name}.webm",
               audio=audio)  # fmt: skip
    for ext in ("mp4", "webm"):
        assert (tmp_path / f"a.{ext}").read_bytes() == (tmp_path / f"b.{ext}").read_bytes(), ext


def test_failed_write_leaves_no_file(tmp_path):
    path = tmp_path / "x.mp4"
    with pytest.raises(RuntimeError):
        with VideoWriter(path, (64, 48), Fraction(30), webm=tmp_path / "x.webm",
                         audio=(np.zeros(1600, np.int16), RATE)) as w:  # fmt: skip
            w.write(np.zeros((48, 64, 3), np.uint8))
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(LipstimError, match="must be even"):
        VideoWriter(path, (63, 48), Fraction(30))
    with pytest.raises(LipstimError, match=r"outside 0\.\.51"):
        VideoWriter(path, (64, 48), Fraction(30), crf=60)


@pytest.mark.parametrize("offset_ms", [0, 40, -40, 7])
@pytest.mark.parametrize("codec", ["aac", "flac", "opus"])
def test_audio_offset_is_exact_to_the_sample(tmp_path, offset_ms, codec):
    # The burst starts at source sample 12000 (0.25 s into the utterance).  With a lead-in of
    # 5 frames at 25 fps (0.2 s = 9600 samples) it must start at 21600 + 48 * offset_ms in
    # the decoded file, exactly: 1 ms is 48 samples at 48 kHz.
    fps, n_frames, lead = Fraction(25), 20, 5
    src = np.zeros(30000, np.int16)
    src[12000:12480] = _burst()
    placed, record = place_audio(Audio(src, RATE), n_frames, fps, offset_ms, lead_in_frames=lead)
    frames = [np.full((48, 64, 3), 8 * i, np.uint8) for i in range(n_frames)]
    mp4, webm = tmp_path / "v.mp4", tmp_path / "v.webm"
    _write(mp4, frames, fps, audio=(placed, RATE), audio_codec="aac" if codec == "opus" else codec,
           webm=webm if codec == "opus" else None)  # fmt: skip
    path = webm if codec == "opus" else mp4
    y, rate, name = decode_audio(path)
    assert rate == RATE and name == codec
    assert locate(y, _burst()) == 12000 + 9600 + 48 * offset_ms
    assert record["audio_start_sample"] == 9600 + 48 * offset_ms
    # Both streams span exactly the frame count: 20 / 25 s = 38400 samples.
    assert len(placed) == 38400
    if codec == "flac":
        assert len(y) == 38400 and np.array_equal(y.astype(np.int16), placed)  # lossless
    if codec == "opus":
        assert len(y) == 38400  # Matroska's discard-padding trims the last packet
    else:
        s = streams(mp4)
        assert s["audio"]["duration_s"] == s["video"]["duration_s"] == 0.8


def test_place_audio_pads_trims_and_resamples():
    fps = Fraction(30000, 1001)
    click = np.zeros(2205, np.int16)
    click[1000] = 30000
    # 22.05 kHz in: sample 1000 lands at 1000 * 48000 / 22050 = 2176.87 at 48 kHz.
    out, rec = place_audio(Audio(click, 22050), 10, fps)
    assert rec["resampled"] and rec["source_rate_hz"] == 22050 and rec["rate_hz"] == 48000
    assert len(out) == round(10 * 48000 * Fraction(1001, 30000)) == 16016
    assert abs(int(np.argmax(out)) - 1000 * 48000 / 22050) < 1
    # Audio first by 10 ms: its first 480 samples are cut, and silence pads the end.
    tone = np.full(48000, 1000, np.int16)
    out, rec = place_audio(Audio(tone, RATE), 10, fps, offset_ms=-10)
    assert rec["trimmed_at_start_samples"] == 480 and rec["audio_start_sample"] == -480
    assert np.all(out == 1000)  # the tone is longer than the video: cut at the end too
    assert rec["trimmed_at_end_samples"] == 48000 - 480 - 16016
    short = np.full(4800, 1000, np.int16)
    out, rec = place_audio(Audio(short, RATE), 10, fps, offset_ms=20)
    assert np.all(out[:960] == 0) and np.all(out[960:5760] == 1000) and np.all(out[5760:] == 0)
    assert rec["silence_before_samples"] == 960 and rec["silence_after_samples"] == 16016 - 5760


def test_wav_reading_and_its_errors(tmp_path):
    samples = (np.arange(100) * 300 - 15000).astype(np.int16)
    write_wav(tmp_path / "m.wav", samples, 22050)
    a = read_wav(tmp_path / "m.wav")
    assert a.rate == 22050 and np.array_equal(a.samples, samples)
    import wave

    with wave.open(str(tmp_path / "s.wav"), "wb") as w:
        w.setnchannels(2)
        w.setsampwidth(2)
        w.setframerate(44100)
        w.writeframes(np.zeros(200, np.int16).tobytes())
    with pytest.raises(LipstimError, match="2 channel.*mono 16-bit; convert it with: ffmpeg"):
        read_wav(tmp_path / "s.wav")
    with pytest.raises(LipstimError, match="no such audio file"):
        read_wav(tmp_path / "none.wav")
    with pytest.raises(LipstimError, match="mono int16"):
        Audio(np.zeros((10, 2), np.int16), RATE)


@pytest.mark.parametrize("fmt", sorted(FORMATS))
def test_frames_round_trip_with_their_metadata(tmp_path, fmt):
    f = FORMATS[fmt]
    rng = np.random.default_rng(3)
    if f.dtype.startswith("uint"):
        top = np.iinfo(f.dtype).max
        img = rng.integers(0, top + 1, (10, 12, 3)).astype(f.dtype)
    else:
        img = rng.random((10, 12, 3)).astype(f.dtype) * 2.0  # linear light may exceed 1
    meta = {"lipstim:stimulus": "aba", "lipstim:frame": 4, "lipstim:time": Fraction(4004, 30000),
            "lipstim:fps": "30000/1001"}  # fmt: skip
    path = write_frame(tmp_path / f"f{f.suffix}", img, fmt, meta)
    back, attrs = read_frame(path)
    assert back.dtype == np.dtype(f.dtype) and np.array_equal(back, img)
    if f.suffix == ".exr":  # typed attributes
        assert attrs["lipstim:frame"] == 4
        assert Fraction(*attrs["lipstim:time"]) == 4 / Fraction(30000, 1001)
        assert attrs["lipstim:stimulus"] == "aba"
        assert np.allclose(
            attrs["chromaticities"], (0.64, 0.33, 0.3, 0.6, 0.15, 0.06, 0.3127, 0.329)
        )
    elif f.suffix == ".png":  # text chunks
        assert attrs["lipstim:frame"] == "4" and attrs["lipstim:fps"] == "30000/1001"
    else:  # TIFF: JSON in ImageDescription
        import json

        assert json.loads(attrs["ImageDescription"])["lipstim:frame"] == "4"
    again = write_frame(tmp_path / f"g{f.suffix}", img, fmt, meta)
    digest = lambda p: hashlib.sha256(p.read_bytes()).hexdigest()  # noqa: E731
    assert digest(path) == digest(again)  # no time stamp or other varying bytes
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([path.name, again.name])


def test_png_helper_and_format_errors(tmp_path):
    img = np.zeros((10, 12, 3), np.uint8)
    img[2, 3] = (255, 128, 7)
    path = write_png(tmp_path / "f.png", img, {"lipstim:frame": "4"})
    back, attrs = read_frame(path)
    assert np.array_equal(back, img) and attrs["lipstim:frame"] == "4"
    with pytest.raises(LipstimError, match="unknown frame format 'jpg'; valid: png8"):
        write_frame(tmp_path / "x.jpg", img, "jpg", {})
