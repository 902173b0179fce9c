"""The whole pipeline end to end, through the real command, renderer, encoder and probes."""

from __future__ import annotations

import hashlib
import json
import math
from fractions import Fraction

import numpy as np
import pytest

from conftest import decode_audio, decode_luma, locate, probe, run_lipstim, streams

pytestmark = pytest.mark.slow

# The default timing of a/b/a (visemes/data/durations.toml): sil 0.30 s, AA 0.22 s, B 0.10 s.
B_START, B_END = 0.52, 0.62
RATE = 48000


def mouth_gap(luma) -> list[int]:
    """Per frame, pixels of the mouth area that are inner mouth (dark) or teeth (bright) with
    such pixels above and below them too: a shut mouth shows only lips and skin, and at most
    the closed lips' seam, a dark line one or two pixels high, so 0."""
    out = []
    for y in luma:
        h, w = y.shape
        area = y[int(0.42 * h) : int(0.83 * h), int(0.19 * w) : int(0.81 * w)]
        g = (area < 40) | (area > 170)
        out.append(int((g[1:-1] & g[:-2] & g[2:]).sum()))
    return out


@pytest.fixture(scope="module")
def aba(tmp_path_factory):
    out = tmp_path_factory.mktemp("say") / "aba.mp4"
    proc = run_lipstim("say", "a/b/a", "-o", out, "--size", "320x240", "--view", "mouth")
    assert proc.returncode == 0, proc.stderr
    return out, json.loads(out.with_suffix(".json").read_text())


def _burst(n=480):
    t = np.arange(n) / RATE
    return (12000 * np.hanning(n) * np.sin(2 * np.pi * (500 * t + 375000 * t * t))).astype(np.int16)


FULL = ("--size", "320x240", "--view", "mouth", "--fps", "30000/1001", "--lead-in-ms", "200",
        "--lead-out-ms", "100", "--audio-offset-ms", "-40", "--webm", "--frames", "png16")  # fmt: skip


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    """a/b/a at 30000/1001 fps with a lead-in, audio 40 ms early, WebM and 16-bit PNGs.  The
    audio is silent but for a burst at 0.62 s, the /b/ release, as a plosive would be."""
    from stimuli.encode.audio import write_wav

    folder = tmp_path_factory.mktemp("full")
    src = np.zeros(int(1.2 * RATE), np.int16)
    start = int(B_END * RATE)
    src[start : start + 480] = _burst()
    wav = write_wav(folder / "aba.wav", src, RATE)
    out = folder / "aba.mp4"
    proc = run_lipstim("say", "a/b/a", "-o", out, "--audio", wav, *FULL)
    assert proc.returncode == 0, proc.stderr
    return out, json.loads(out.with_suffix(".json").read_text())


def test_video_is_what_the_sidecar_says(aba):
    video, sidecar = aba
    info = probe(video)
    assert info["codec"] == "h264" and info["pix_fmt"] == "yuv420p"
    assert info["r_frame_rate"] == info["avg_frame_rate"] == 30
    assert sidecar["fps"] == "30/1"
    assert (
        info["decoded_frames"] == info["nb_frames"] == sidecar["frame_count"] == 35
    )  # ceil(1.14*30)
    assert (info["width"], info["height"]) == (320, 240)
    assert (info["color_primaries"], info["color_trc"], info["colorspace"]) == (1, 1, 1)


def test_sidecar_records_phonemes_checksums_and_provenance(aba):
    video, sidecar = aba
    assert [p["symbol"] for p in sidecar["phonemes"]] == ["sil", "AA1", "B", "AA1", "sil"]
    b = sidecar["phonemes"][2]
    assert (b["start"], b["end"]) == (B_START, B_END)
    for name, digest in sidecar["sha256"].items():
        assert hashlib.sha256((video.parent / name).read_bytes()).hexdigest() == digest
    assert set(sidecar["sha256"]) == {"aba.mp4", "aba.tracks.csv", "aba.TextGrid"}
    assert sidecar["model"]["blending"] == "waters-parke" and sidecar["model"]["rig"]
    render = sidecar["render"]
    assert render["backend"] in ("egl", "osmesa") and render["gl_renderer"]
    assert render["antialias"] == "ssaa2" and render["view"] == "mouth"
    assert set(render["camera"]) >= {"eye_mm", "target_mm", "yfov_deg"}
    assert render["lighting"]["preset"] == "studio" and render["materials"]["lips"]
    assert sidecar["software"]["pyrender"] == "0.1.45" and sidecar["software"]["ffmpeg"]
    assert sidecar["encoding"]["video"]["transfer"] == "bt709"
    assert sidecar["settings"]["crf"] == 18 and sidecar["settings"]["antialias"] == "ssaa2"
    assert len(sidecar["measures"]["mean_luminance"]) == 35
    assert "audio_offset_ms" not in sidecar  # no audio


def test_tracks_csv_and_textgrid_match(aba):
    from praatio import textgrid

    from coarticulation.tracks import Tracks

    video, sidecar = aba
    tracks = Tracks.from_csv(video.with_suffix(".tracks.csv"))
    assert tracks.n_frames == sidecar["frame_count"]
    tg = textgrid.openTextgrid(str(video.with_suffix(".TextGrid")), includeEmptyIntervals=True)
    phones = tg.getTier("phones").entries
    assert [(e.start, e.end, e.label) for e in phones] == [
        (p["start"], p["end"], p["symbol"]) for p in sidecar["phonemes"]
    ]
    events = {e.label: e.time for e in tg.getTier("events").entries}
    assert events["closure_onset:B"] == B_START and events["release:B"] == B_END


def test_jaw_track_opens_the_rendered_mouth(aba):
    # Measured in the decoded video: the inner mouth is dark.  Frames where the measured lip
    # aperture is >= 10 mm show many more dark pixels than frames where the lips are shut.
    video, sidecar = aba
    luma = decode_luma(video)
    aperture = np.array(sidecar["measures"]["lip_aperture_mm"])
    dark = np.array([(y[40:200, 60:260] < 40).sum() for y in luma])
    shut, wide = dark[aperture == 0.0], dark[aperture >= 10.0]
    assert len(shut) >= 5 and len(wide) >= 3
    assert wide.min() > 10 * max(shut.max(), 50)


def _closure_frames(fps: Fraction, lead_frames: int = 0) -> tuple[int, int]:
    """First frame shown at or after the /b/ closure onset, and after its release."""
    return (
        lead_frames + math.ceil(Fraction(B_START) * fps),
        lead_frames + math.ceil(Fraction(B_END) * fps),
    )


def _model_closure_frames(video, inside: int) -> tuple[int, int]:
    """The run of frames around frame ``inside`` whose pose, rebuilt from the tracks file
    alone (not from the renderer or the sidecar), has the inner lips shut (<= 0.5 mm):
    (first, one past the last)."""
    from coarticulation.tracks import Tracks
    from stimuli.face.loader import load_face

    tracks = Tracks.from_csv(video.with_suffix(".tracks.csv"))
    face = load_face()

    def shut(n):
        return face.lip_aperture(face.pose(tracks.frame(n))["skin"]) <= 0.5

    assert shut(inside)
    first, end = inside, inside + 1
    while shut(first - 1):
        first -= 1
    while shut(end):
        end += 1
    return first, end


def test_closure_is_found_at_the_expected_frame(aba):
    # /b/ closes at 0.52 s and releases at 0.62 s.  The coarticulated lip_closure channel
    # shuts the lips at most one frame before the acoustic closure onset (ceil(0.52 * 30) =
    # 16) and parts them at most one frame after the release (ceil(0.62 * 30) = 19).  The
    # video must show exactly the model's shut frames: frame n is the pose at n / fps.
    video, _ = aba
    onset, release = _closure_frames(Fraction(30))
    assert (onset, release) == (16, 19)
    model_onset, model_release = _model_closure_frames(video, onset + 1)
    assert onset - 1 <= model_onset <= onset and release <= model_release <= release + 1
    gap = mouth_gap(decode_luma(video))
    assert all(gap[n] == 0 for n in range(model_onset, model_release)), gap
    assert gap[model_onset - 1] > 20 and gap[model_release] > 20, gap


def test_closure_frame_is_exact_with_ntsc_rate_and_lead_in(full):
    # 30000/1001 fps with 200 ms of lead-in: round(0.2 * 29.97) = 6 neutral frames first.
    video, sidecar = full
    fps = Fraction(30000, 1001)
    onset, release = _closure_frames(fps, lead_frames=6)
    assert (onset, release) == (22, 25)
    model_onset, model_release = _model_closure_frames(video, onset + 1)
    assert onset - 1 <= model_onset <= onset and release <= model_release <= release + 1
    gap = mouth_gap(decode_luma(video))
    assert all(g == 0 for g in gap[:6]), gap  # the neutral lead-in: mouth at rest
    assert all(gap[n] == 0 for n in range(model_onset, model_release)), gap
    assert gap[model_onset - 1] > 20 and gap[model_release] > 20, gap
    # Frame n is stamped n / fps exactly.
    import av

    with av.open(str(video)) as c:
        tb = c.streams.video[0].time_base
        stamps = [Fraction(f.pts) * tb for f in c.decode(video=0)]
    assert stamps == [Fraction(n) / fps for n in range(len(stamps))]
    # The lead frames are recorded, and the phonemes moved with them.
    assert sidecar["lead_in_frames"] == 6 and sidecar["lead_out_frames"] == 3
    b = next(p for p in sidecar["phonemes"] if p["symbol"] == "B")
    assert b["start"] == round(B_START + float(6 / fps), 6)


def test_audio_is_placed_to_the_sample(full):
    # The burst is at 0.62 s of the utterance; the utterance starts after 6 lead frames, and
    # the audio is 40 ms early: 0.62 * 48000 + 6 * 48000 / fps - 40 * 48 samples, rounded.
    video, sidecar = full
    fps = Fraction(30000, 1001)
    start = math.floor(6 * Fraction(RATE) / fps - 40 * 48 + Fraction(1, 2))  # 7689.6 -> 7690
    expected = int(B_END * RATE) + start
    for path, codec in ((video, "aac"), (video.with_suffix(".webm"), "opus")):
        y, rate, name = decode_audio(path)
        assert (rate, name) == (RATE, codec)
        assert locate(y, _burst()) == expected, codec
    # Both streams span the frame count exactly.
    frames = sidecar["frame_count"]
    s = streams(video)
    assert s["video"]["duration_s"] == pytest.approx(float(frames / fps), abs=1e-4)
    assert s["audio"]["duration_s"] == pytest.approx(float(frames / fps), abs=1 / RATE)
    assert len(decode_audio(video.with_suffix(".webm"))[0]) == round(frames * RATE / fps)
    assert sidecar["audio_offset_ms"] == -40.0
    assert sidecar["audio"]["audio_start_sample"] == start == 7690


def test_frames_webm_and_checksums_of_everything(full):
    from stimuli.encode.frames import read_frame

    video, sidecar = full
    folder = video.parent / sidecar["frames"]["folder"]
    assert all(isinstance(v, str) for v in sidecar["files"].values())
    pngs = sorted(folder.iterdir())
    assert len(pngs) == sidecar["frame_count"] == probe(video)["decoded_frames"]
    pixels, attrs = read_frame(pngs[22])
    assert pixels.dtype == np.uint16 and pixels.shape == (240, 320, 3)
    assert attrs["lipstim:frame"] == "22" and attrs["lipstim:fps"] == "30000/1001"
    assert Fraction(attrs["lipstim:time"]) == Fraction(22) / Fraction(30000, 1001)
    assert probe(video.with_suffix(".webm"))["decoded_frames"] == sidecar["frame_count"]
    names = set(sidecar["sha256"])
    assert {"aba.mp4", "aba.webm", "aba.tracks.csv", "aba.TextGrid"} <= names
    assert len(names) == 4 + sidecar["frame_count"]
    for name, digest in sidecar["sha256"].items():
        assert hashlib.sha256((video.parent / name).read_bytes()).hexdigest() == digest
    assert sidecar["encoding"]["frames"]["transfer"] == "srgb"
    assert sidecar["render"]["working_buffer"] == "rgba16f linear"


def test_same_input_gives_byte_identical_files(aba, full, tmp_path):
    video, _ = aba
    again = tmp_path / "aba.mp4"
    proc = run_lipstim("say", "a/b/a", "-o", again, "--size", "320x240", "--view", "mouth")
    assert proc.returncode == 0, proc.stderr
    for suffix in (".mp4", ".tracks.csv", ".TextGrid", ".json"):
        assert video.with_suffix(suffix).read_bytes() == again.with_suffix(suffix).read_bytes(), (
            suffix
        )
    # With audio, WebM and 16-bit frames too.
    video, _ = full
    (tmp_path / "full").mkdir()
    again = tmp_path / "full" / "aba.mp4"
    proc = run_lipstim("say", "a/b/a", "-o", again, "--audio", video.with_suffix(".wav"), *FULL)
    assert proc.returncode == 0, proc.stderr
    first = sorted(p.relative_to(video.parent) for p in video.parent.rglob("*") if p.is_file())
    second = sorted(p.relative_to(again.parent) for p in again.parent.rglob("*") if p.is_file())
    assert [p for p in first if p.name != "aba.wav"] == second
    for rel in second:
        assert (video.parent / rel).read_bytes() == (again.parent / rel).read_bytes(), rel


def test_osmesa_backend_end_to_end(tmp_path):
    out = tmp_path / "ama.mp4"
    proc = run_lipstim(
        "say", "a/m/a", "-o", out, "--size", "160x120", "--gl", "osmesa", "--fps", "30000/1001"
    )
    assert proc.returncode == 0, proc.stderr
    sidecar = json.loads(out.with_suffix(".json").read_text())
    assert sidecar["render"]["backend"] == "osmesa"
    info = probe(out)
    assert info["r_frame_rate"] == info["avg_frame_rate"]
    assert str(info["avg_frame_rate"]) == sidecar["fps"] == "30000/1001"
    # /m/ is a nasal (0.09 s): 0.3 + 0.22 + 0.09 + 0.22 + 0.3 = 1.13 s; ceil(1.13 * 30000/1001) = 34
    assert info["decoded_frames"] == sidecar["frame_count"] == 34


def test_demo_renders_the_set(tmp_path):
    proc = run_lipstim("demo", "-o", tmp_path, "--size", "160x120")
    assert proc.returncode == 0, proc.stderr
    names = sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith("."))
    assert [n for n in names if n.endswith(".mp4")] == ["aba.mp4", "ada.mp4", "aga.mp4"]
    assert len(names) == 12  # mp4, json, tracks.csv, TextGrid for each
    assert "demo set written to" in proc.stdout
    # Every stimulus of a set is framed identically.
    cameras = {json.dumps(json.loads((tmp_path / f"{n}.json").read_text())["render"]["camera"])
               for n in ("aba", "ada", "aga")}  # fmt: skip
    assert len(cameras) == 1


def test_luminance_equalisation_reaches_the_target(tmp_path):
    # On black and on white backgrounds the same token differs hugely in mean luminance;
    # equalised to 0.12 both come out at 0.12, measured here from their linear EXR frames.
    from stimuli.encode.frames import read_frame

    weights = np.array([0.21263901, 0.71516868, 0.07219232])  # BT.709 Y of linear RGB
    exposures = []
    for bg in ("black", "white"):
        out = tmp_path / bg / "aba.mp4"
        proc = run_lipstim("say", "a/b/a", "-o", out, "--size", "80x60", "--background", bg,
                           "--luminance", "0.12", "--frames", "exr-float")  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        means = [float(np.mean(np.clip(read_frame(p)[0], 0, 1) @ weights))
                 for p in sorted((tmp_path / bg / "aba_frames").iterdir())]  # fmt: skip
        assert np.mean(means) == pytest.approx(0.12, rel=2e-3), bg
        sidecar = json.loads(out.with_suffix(".json").read_text())
        exposures.append(sidecar["measures"]["luminance_equalisation"]["exposure"])
    assert exposures[0] > 2 * exposures[1]


@pytest.mark.parametrize(
    ("args", "code", "message"),
    [
        (
            ("say", "a/x/a", "-o", "x.mp4"),
            1,
            "'x' (position 2 of 'a/x/a') is not a shorthand phoneme",
        ),
        (("say", "a/b/a", "-o", "x.avi"), 1, "must end in .mp4"),
        (("say", "a/b/a", "-o", "x.mp4", "--size", "321x240"), 1, "must be even"),
        (("say", "a/b/a", "-o", "x.mp4", "--fps", "fast"), 1, "not a number or fraction"),
        (("say", "a/b/a", "-o", "x.mp4", "--audio", "none.wav"), 1, "no such audio file"),
        (("say", "a/b/a", "-o", "x.mp4", "--view", "top"), 1, "unknown view 'top'"),
        (("say", "a/b/a", "-o", "x.mp4", "--luminance", "2"), 1, "must be between 0 and 1"),
        (("say", "a/b/a", "-o", "x.mp4", "--frames", "gif"), 2, "invalid choice"),
        (("say",), 2, "required"),
        (("bogus",), 2, "invalid choice"),
    ],
)
def test_user_errors_are_one_line_without_traceback(tmp_path, args, code, message):
    args = tuple(str(tmp_path / a) if a.endswith((".mp4", ".avi", ".wav")) else a for a in args)
    proc = run_lipstim(*args)
    assert proc.returncode == code
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr
    if code == 1:
        assert len(proc.stderr.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())  # nothing half-written left behind


def test_doctor_reports_backends_and_encoder():
    proc = run_lipstim("doctor")
    assert proc.returncode == 0, proc.stdout
    assert "egl     ok" in proc.stdout and "osmesa  ok" in proc.stdout
    assert "libx264   ok" in proc.stdout and "libvpx-vp9 ok" in proc.stdout
    assert "PyOpenGL        3.1.10" in proc.stdout
