"""The walking skeleton end to end, through the real command, renderer, encoder and probes."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from conftest import decode_luma, probe, run_lipstim

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def aba(tmp_path_factory):
    out = tmp_path_factory.mktemp("say") / "aba.mp4"
    proc = run_lipstim("say", "a/b/a", "-o", out, "--size", "320x240", "--view", "mouth")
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
    assert (b["start"], b["end"]) == (0.52, 0.62)
    for name, digest in sidecar["sha256"].items():
        assert hashlib.sha256((video.parent / name).read_bytes()).hexdigest() == digest
    assert set(sidecar["sha256"]) == {"aba.mp4", "aba.tracks.csv", "aba.TextGrid"}
    assert sidecar["model"]["blending"] == "waters-parke"
    assert sidecar["render"]["backend"] in ("egl", "osmesa") and sidecar["render"]["gl_renderer"]
    assert sidecar["software"]["pyrender"] == "0.1.45"
    assert sidecar["encoding"]["transfer"] == "bt709"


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
    assert events["closure_onset:B"] == 0.52 and events["release:B"] == 0.62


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


def test_closure_is_found_at_the_expected_frame(aba):
    # /b/ closes at 0.52 s: frames 16..18 (t = n/30 in [0.52, 0.62]) show a shut mouth, and the
    # frame one vowel-half before (t = 0.41 s, frame 12) is open.
    video, sidecar = aba
    luma = decode_luma(video)
    dark = [(y[40:200, 60:260] < 40).sum() for y in luma]
    assert all(dark[n] < 200 for n in (16, 17, 18))
    assert dark[12] > 2000


def test_same_input_gives_byte_identical_files(aba, tmp_path):
    video, _ = aba
    again = tmp_path / "aba.mp4"
    proc = run_lipstim("say", "a/b/a", "-o", again, "--size", "320x240", "--view", "mouth")
    assert proc.returncode == 0, proc.stderr
    for suffix in (".mp4", ".tracks.csv", ".TextGrid", ".json"):
        assert video.with_suffix(suffix).read_bytes() == again.with_suffix(suffix).read_bytes(), (
            suffix
        )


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
        (("say",), 2, "required"),
        (("bogus",), 2, "invalid choice"),
    ],
)
def test_user_errors_are_one_line_without_traceback(tmp_path, args, code, message):
    args = tuple(str(tmp_path / a) if a.endswith((".mp4", ".avi")) else a for a in args)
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
    assert "libx264   ok" in proc.stdout
    assert "PyOpenGL        3.1.10" in proc.stdout
