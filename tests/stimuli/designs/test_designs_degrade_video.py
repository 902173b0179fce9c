"""Degradation specs (parsing, errors) and degrading real H.264 files, checked by probing."""

from __future__ import annotations

import json
from fractions import Fraction

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from conftest import probe
from stimuli.designs.video.decode import iter_frames
from stimuli.designs.video.degrade import light_stats
from stimuli.designs.video.degrade_specs import Chain, load_registry, load_specs, parse_spec
from stimuli.designs.video.degrade_video import degrade_video, equalise_set
from stimuli.designs.video.light import luminance, to_linear
from stimuli.encode.ffmpeg import VideoWriter
from visemes.errors import LipstimError

FPS = Fraction(30000, 1001)


def write_video(path, frames, crf=12):
    h, w, _ = frames[0].shape
    with VideoWriter(path, (w, h), FPS, crf=crf) as v:
        for f in frames:
            v.write(f)
    return path


def textured(n=6, size=(96, 64), gain=1.0, offset=0.0, seed=0):
    rng = np.random.default_rng(seed)
    w, h = size
    out = []
    for _ in range(n):
        x = gaussian_filter(rng.random((h, w, 3)), (1.5, 1.5, 0))
        x = (x - x.mean()) / x.std()
        out.append(np.clip(128 + offset + gain * 35 * x, 0, 255).astype(np.uint8))
    return out


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    return write_video(tmp_path_factory.mktemp("clip") / "clip.mp4", textured())


# -- specs -------------------------------------------------------------------------------


def test_specs_parse_with_types_and_defaults():
    s = parse_spec("bandpass:low=2,high=8,face_px=300")
    assert s.name == "bandpass" and s.given == {"low": 2.0, "high": 8.0, "face_px": 300.0}
    assert parse_spec("noise:sigma=0.1,seed=4,static=yes").given["static"] is True
    assert parse_spec("invert").given == {}
    assert str(parse_spec("blur:sigma=2")) == "blur:sigma=2"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("blurr:sigma=2", "valid: bandpass, blur, crop, equalise, invert, mosaic, noise, oval"),
        ("blur:sigm=2", "valid: sigma, cpf, face_px"),
        ("blur", "exactly one of sigma= or cpf="),
        ("bandpass:low=8,high=2", "must be below"),
        ("bandpass:high=8", "needs low="),
        ("noise:sigma=x", "must be a number"),
        ("noise:sigma=2", "outside 0..1"),
        ("invert:mode=sideways", "valid: rotate, flip"),
        ("mosaic:block=2.5", "whole number"),
        ("blur:sigma", "is not KEY=VALUE"),
    ],
)
def test_bad_specs_say_what_is_valid(text, message):
    with pytest.raises(LipstimError, match=message) as err:
        parse_spec(text)
    assert "\n" not in str(err.value) and text in str(err.value)


def test_specs_from_toml_cite_file_and_entry(tmp_path):
    good = tmp_path / "good.toml"
    good.write_text(
        '[[degradation]]\nname = "blur"\nsigma = 2\n\n[[degradation]]\nname = "invert"\n'
    )
    assert [str(s) for s in load_specs(good)] == ["blur:sigma=2", "invert"]
    bad = tmp_path / "bad.toml"
    bad.write_text(
        '[[degradation]]\nname = "blur"\nsigma = 2\n\n[[degradation]]\nname = "mosiac"\n'
    )
    with pytest.raises(LipstimError, match=r"bad\.toml: key 'degradation\[1\]'.*'mosiac'"):
        load_specs(bad)


def test_a_degradation_table_without_code_is_an_error_citing_file_and_key(tmp_path):
    from importlib import resources

    mine = tmp_path / "mine.toml"
    body = resources.files("stimuli.designs").joinpath("data/degradations.toml").read_text()
    mine.write_text(body + '\n[ops.sharpen]\nsummary = "x"\n')
    with pytest.raises(LipstimError, match=r"mine\.toml: key 'ops\.sharpen'.*no code"):
        load_registry(str(mine))


def test_equalise_must_come_last():
    with pytest.raises(LipstimError, match="equalise must come last"):
        Chain([parse_spec("equalise:mean=0.2,rms=0.3"), parse_spec("invert")], (64, 48))


def test_auto_parameters_without_a_sidecar_are_an_error(clip, tmp_path):
    with pytest.raises(LipstimError, match="face_px"):
        degrade_video(clip, tmp_path / "x.mp4", [parse_spec("bandpass:low=2,high=8")])
    assert not list(tmp_path.iterdir())


# -- videos ------------------------------------------------------------------------------


def test_degraded_video_keeps_fps_frames_and_size(clip, tmp_path):
    out = tmp_path / "blurred" / "clip.mp4"
    calls = []
    sc = degrade_video(
        clip,
        out,
        [parse_spec("blur:sigma=2"), parse_spec("invert")],
        progress=lambda done, total: calls.append((done, total)),
    )
    assert calls == [(n, 6) for n in range(1, 7)]  # the progress bar's callback, every frame
    info = probe(out)
    assert info["r_frame_rate"] == info["avg_frame_rate"] == FPS
    assert info["decoded_frames"] == info["nb_frames"] == 6 == sc["frame_count"]
    assert (info["width"], info["height"]) == (96, 64)
    assert (info["color_primaries"], info["color_trc"], info["colorspace"]) == (1, 1, 1)
    written = json.loads(out.with_suffix(".json").read_text())
    assert written == sc
    assert [d["name"] for d in sc["degradations"]] == ["blur", "invert"]
    assert sc["degradations"][0]["linear_light"] is True
    assert sc["fps"] == "30000/1001" and sc["condition"] == "blur+invert"
    # the output is what it claims: rotated (compare with the blurred input, rotated)
    src = [to_linear(f, "bt709") for f in iter_frames(clip)]
    got = [to_linear(f, "bt709") for f in iter_frames(out)]
    assert (
        np.abs(luminance(got[0]) - luminance(src[0][::-1, ::-1])).mean()
        < np.abs(luminance(got[0]) - luminance(src[0])).mean()
    )


def test_crop_changes_the_video_size(clip, tmp_path):
    out = tmp_path / "clip.mp4"
    sc = degrade_video(clip, out, [parse_spec("crop:cx=48,cy=32,w=41,h=30")])
    info = probe(out)
    assert (info["width"], info["height"]) == (40, 30) == tuple(sc["frame_size"].values())
    assert info["decoded_frames"] == 6


def test_bandpassed_video_has_less_energy_outside_the_band(tmp_path):
    rng = np.random.default_rng(11)
    frames = [
        rng.integers(40, 216, (96, 96, 1)).repeat(3, axis=2).astype(np.uint8) for _ in range(3)
    ]
    clip = write_video(tmp_path / "noise.mp4", frames, crf=0)
    out = tmp_path / "bp" / "noise.mp4"
    degrade_video(clip, out, [parse_spec("bandpass:low=3,high=9,face_px=96,rolloff=0.5")], crf=0)
    y_in = luminance(to_linear(next(iter_frames(clip)), "bt709"))
    y_out = luminance(to_linear(next(iter_frames(out)), "bt709"))
    f = np.hypot(np.fft.fftfreq(96)[:, None], np.fft.fftfreq(96)[None, :]) * 96
    p_in = np.abs(np.fft.fft2(y_in - y_in.mean())) ** 2
    p_out = np.abs(np.fft.fft2(y_out - y_out.mean())) ** 2
    outside = (f < 3 / 2**0.5) | (f > 9 * 2**0.5)
    inside = (f >= 3) & (f <= 9)
    assert p_out[outside].sum() < 0.05 * p_in[outside].sum()
    assert p_out[inside].sum() > 0.5 * p_in[inside].sum()


def test_noise_in_a_video_is_recorded_and_reproducible(clip, tmp_path):
    a = degrade_video(clip, tmp_path / "a" / "clip.mp4", [parse_spec("noise:sigma=0.03,seed=5")])
    degrade_video(clip, tmp_path / "b" / "clip.mp4", [parse_spec("noise:sigma=0.03,seed=5")])
    assert (tmp_path / "a/clip.mp4").read_bytes() == (tmp_path / "b/clip.mp4").read_bytes()
    rec = a["degradations"][0]
    assert rec["seed"] == 5 and rec["sigma"] == 0.03 and "SeedSequence" in rec["generator"]


def test_auto_mouth_oval_from_the_sidecar_framing(tmp_path):
    # A synthetic "stimulus" with a sidecar naming face, view and size: the oval lands on the
    # mouth the framing projects, and the sidecar's tracks and TextGrid come along.
    from stimuli.designs.video.framing import framing_from_sidecar

    frames = textured(n=3, size=(160, 120), seed=9)
    (tmp_path / "in").mkdir()
    src = write_video(tmp_path / "in" / "aba.mp4", frames)
    (tmp_path / "in/aba.tracks.csv").write_text("time,jaw_deg\n0,0\n")
    (tmp_path / "in/aba.TextGrid").write_text('File type = "ooTextFile"\n')
    sidecar = {
        "format": "lipstim-stimulus/1",
        "input": "a/b/a",
        "fps": "30000/1001",
        "frame_count": 3,
        "model": {"face": "default"},
        "render": {"view": "front", "width": 160, "height": 120},
        "measures": {"lip_aperture_mm": [0.0, 1.0, 2.0], "mean_luminance": [0, 0, 0]},
        "files": {"video": "aba.mp4", "tracks": "aba.tracks.csv", "textgrid": "aba.TextGrid"},
    }
    (tmp_path / "in/aba.json").write_text(json.dumps(sidecar))
    out = tmp_path / "out" / "aba.mp4"
    sc = degrade_video(src, out, [parse_spec("oval:feather=0,fill=0.5")])
    fr = framing_from_sidecar(sidecar)
    rec = sc["degradations"][0]
    cx, cy, w, h = fr.mouth_box(2.0, 1.5, 0.15)
    assert (rec["cx"], rec["cy"], rec["w"], rec["h"]) == pytest.approx((cx, cy, w, h), abs=1e-3)
    y = luminance(to_linear(next(iter_frames(out)), "bt709"))
    assert abs(y[5, 5] - 0.5) < 0.02 and abs(y[-5, -5] - 0.5) < 0.02  # corners: the fill
    inside = y[int(cy) - 3 : int(cy) + 3, int(cx) - 3 : int(cx) + 3]
    assert inside.std() > 0.01  # texture kept inside the oval
    assert set(sc["files"].values()) == {"aba.mp4", "aba.tracks.csv", "aba.TextGrid"}
    assert (tmp_path / "out/aba.tracks.csv").read_text() == "time,jaw_deg\n0,0\n"
    assert sc["measures"]["lip_aperture_mm"] == [0.0, 1.0, 2.0]
    assert abs(sc["measures"]["mean_luminance"][0] - float(y.mean())) < 0.01
    assert sc["derived_from"]["video"].endswith("aba.mp4")


def test_equalised_set_reaches_the_targets_as_decoded(tmp_path):
    videos = [
        write_video(tmp_path / f"{name}.mp4", textured(n=4, gain=g, offset=o, seed=i))
        for i, (name, g, o) in enumerate([("dim", 0.5, -40), ("mid", 1.0, 0), ("bright", 1.3, 30)])
    ]
    before = [light_stats(to_linear(f, "bt709") for f in iter_frames(v)) for v in videos]
    rec = equalise_set(videos, tmp_path / "eq")
    assert json.loads((tmp_path / "eq/equalisation.json").read_text()) == rec
    for v, row in zip(videos, rec["stimuli"], strict=True):
        mean, rms = light_stats(
            to_linear(f, "bt709") for f in iter_frames(tmp_path / "eq" / v.name)
        )
        assert mean == pytest.approx(rec["target_mean"], rel=0.02)
        assert rms == pytest.approx(rec["target_rms"], rel=0.03)
        assert row["output_mean"] == pytest.approx(mean, abs=1e-6)
    spread_before = np.ptp([m for m, _ in before])
    spread_after = np.ptp([r["output_mean"] for r in rec["stimuli"]])
    assert spread_after < 0.05 * spread_before
    assert rec["target_mean"] == pytest.approx(np.mean([m for m, _ in before]), rel=0.02)


@pytest.mark.render
def test_degrade_of_a_video_without_its_sidecar_is_reviewed_on_its_frames(tmp_path):
    """An MP4 with no sidecar beside it (no phonemes) is degraded and reviewed: its contact
    sheet holds the first, middle and last frames (this once raised StopIteration)."""
    from conftest import lipstim
    from stimuli.encode.frames import read_frame

    made = tmp_path / "made" / "aba.mp4"
    assert lipstim("say", "a/b/a", "--size", "64x48", "-o", made, "-q").returncode == 0
    alone = tmp_path / "alone"
    alone.mkdir()
    (alone / "aba.mp4").write_bytes(made.read_bytes())
    proc = lipstim("degrade", alone / "aba.mp4", "--apply", "blur:sigma=3", "-o", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    _, meta = read_frame(tmp_path / "out" / "review" / "aba.contact.png")
    frames = int(json.loads((made.with_suffix(".json")).read_text())["frame_count"])
    assert meta["lipstim:key_frames"] == f"0,{(frames - 1) // 2},{frames - 1}"
