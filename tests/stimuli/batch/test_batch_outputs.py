"""Batch designs with every output: degradations, WebM, 16-bit frames, audio, trial lists.

Real renders at 64x48, real ffmpeg, decoded with PyAV.  The expectations are measured on the
files (sharpness, the position of a chirp placed in the WAV at a known time) or computed by
hand from the design (names, counts, sample positions), never copied from an earlier run.
"""

from __future__ import annotations

import csv
import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from conftest import decode_audio, decode_luma, lipstim, locate, probe, streams

pytestmark = [pytest.mark.slow, pytest.mark.render]

RATE = 48000
CHIRP_AT = 24000  # the chirp starts 0.5 s into the WAV
OFFSETS = (-100, 150)  # ms
DESIGN = """
[experiment]
name = "degraded"
[factors]
consonant = ["b"]
degradation = ["none", "blur3"]
audio_offset_ms = [-100, 150]
[degradations]
blur3 = ["blur:sigma=3"]
[settings]
size = [64, 48]
audio = "chirp.wav"
[naming]
folder = "{degradation}"
[outputs]
webm = true
frames = "png16"
trial_lists = { lists = 2 }
"""
IDS = ["aba_none_av-100ms", "aba_none_av150ms", "aba_blur3_av-100ms", "aba_blur3_av150ms"]
SET_LEVEL = ("batch-report.json", "batch-design.toml", "conditions.csv", "timeline.json",
             "stimuli.csv")  # fmt: skip


def chirp(n=480):
    t = np.arange(n) / RATE
    return (12000 * np.hanning(n) * np.sin(2 * np.pi * (500 * t + 375000 * t * t))).astype(np.int16)


def write_chirp(folder: Path, at: int = CHIRP_AT) -> Path:
    from stimuli.encode.audio import write_wav

    samples = np.zeros(RATE, np.int16)
    samples[at : at + 480] = chirp()
    return write_wav(folder / "chirp.wav", samples, RATE)


def setup(folder: Path, text: str = DESIGN) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    write_chirp(folder)
    path = folder / "design.toml"
    path.write_text(text)
    return path


def stimulus_files(out: Path) -> dict[str, bytes]:
    return {
        p.relative_to(out).as_posix(): p.read_bytes()
        for p in sorted(out.rglob("*"))
        if p.is_file()
        and ".lipstim-batch" not in p.parts
        and p.relative_to(out).parts[0] != "lists"
        and p.name not in SET_LEVEL
    }


def report(out: Path) -> dict:
    return json.loads((out / "batch-report.json").read_text())


def statuses(out: Path) -> dict[str, str]:
    return {o["id"]: o["status"] for o in report(out)["stimuli"]}


def sidecar(out: Path, sid: str) -> dict:
    folder = "none" if "_none_" in sid else "blur3"
    return json.loads((out / folder / f"{sid}.json").read_text())


@pytest.fixture(scope="module")
def deg(tmp_path_factory):
    base = tmp_path_factory.mktemp("deg")
    design = setup(base)
    out = base / "out"
    proc = lipstim("batch", design, "-o", out, "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    return design, out, proc


def test_each_stimulus_is_rendered_once_and_its_degraded_version_made_from_it(deg):
    _, out, proc = deg
    r = report(out)
    assert (
        r["ok"] and r["counts"]["rendered"] == 4 and statuses(out) == dict.fromkeys(IDS, "rendered")
    )
    assert r["renders"] == 2  # one per audio offset; the blurred versions cost no render
    assert "2 degraded version(s), made from 2 render(s)" in proc.stdout
    files = stimulus_files(out)
    for sid in IDS:
        sc = sidecar(out, sid)
        n = sc["frame_count"]
        folder = sid.split("_")[1]
        names = {f"{folder}/{sid}{x}" for x in (".mp4", ".webm", ".json", ".tracks.csv",
                                                ".TextGrid")}  # fmt: skip
        frames = {f"{folder}/{sid}_frames/{sid}_{k:05d}.png" for k in range(n)}
        mine = {k for k in files if k.startswith(f"{folder}/{sid}.") or f"/{sid}_frames/" in k}
        # frames for the rendered stimulus; a degraded version is its videos and text files
        assert mine == (names | frames if folder == "none" else names), sid
        for name, digest in sc["sha256"].items():
            assert hashlib.sha256(files[f"{folder}/{name}"]).hexdigest() == digest
    blurred = sidecar(out, "aba_blur3_av150ms")
    assert blurred["condition"] == "blur3" and "frames" not in blurred
    assert [(d["name"], d["sigma"]) for d in blurred["degradations"]] == [("blur", 3.0)]
    source = out / "none" / "aba_none_av150ms.mp4"
    assert blurred["derived_from"] == {
        "video": "../none/aba_none_av150ms.mp4",  # relative to the blurred video, and there
        "sha256": hashlib.sha256(source.read_bytes()).hexdigest(),
    }
    outcome = next(o for o in r["stimuli"] if o["id"] == "aba_blur3_av150ms")
    assert outcome["degraded_from"] == {"stem": "none/aba_none_av150ms", "video": "rendered"}
    wav = Path(r["stimuli"][0]["inputs"]["audio"]["path"])
    assert (
        r["stimuli"][0]["inputs"]["audio"]["sha256"] == hashlib.sha256(wav.read_bytes()).hexdigest()
    )


def _gradient_energy(frames) -> float:
    f = np.asarray(frames, float)
    return float(np.mean(np.diff(f, axis=1) ** 2) + np.mean(np.diff(f, axis=2) ** 2))


def test_the_blurred_video_is_measurably_blurrier_and_frame_exact(deg):
    _, out, _ = deg
    clean = out / "none" / "aba_none_av-100ms.mp4"
    blurred = out / "blur3" / "aba_blur3_av-100ms.mp4"
    a, b = decode_luma(clean), decode_luma(blurred)
    assert len(a) == len(b) == sidecar(out, "aba_none_av-100ms")["frame_count"]
    ratio = _gradient_energy(b) / _gradient_energy(a)
    assert ratio < 0.1, ratio  # sigma 3 px at 64x48 leaves ~3 % (measured 0.029)
    # and it is the same picture: the mean light of each frame barely moves
    assert np.abs(np.mean(a, axis=(1, 2)) - np.mean(b, axis=(1, 2))).max() < 3.0
    for path in (clean, blurred):
        info = probe(path)
        assert (info["codec"], info["pix_fmt"], info["width"], info["height"]) == (
            "h264", "yuv420p", 64, 48)  # fmt: skip
        assert info["r_frame_rate"] == 30 and info["decoded_frames"] == len(a)


def test_webm_and_16_bit_frames_are_there_and_probe_right(deg):
    from stimuli.encode.frames import read_frame

    _, out, _ = deg
    for sid in IDS:
        folder = sid.split("_")[1]
        webm = out / folder / f"{sid}.webm"
        info = probe(webm)
        n = sidecar(out, sid)["frame_count"]
        assert (info["codec"], info["width"], info["height"], info["decoded_frames"]) == (
            "vp9", 64, 48, n)  # fmt: skip
        assert streams(webm)["audio"]["codec"] == "opus"
        assert streams(out / folder / f"{sid}.mp4")["audio"]["codec"] == "aac"
    frames = sorted((out / "none" / "aba_none_av150ms_frames").iterdir())
    assert len(frames) == sidecar(out, "aba_none_av150ms")["frame_count"]
    pixels, attrs = read_frame(frames[10])
    assert pixels.dtype == np.uint16 and pixels.shape == (48, 64, 3)
    assert attrs["lipstim:frame"] == "10" and attrs["lipstim:stimulus"] == "aba_none_av150ms"
    assert len(np.unique(pixels)) > 256  # 16 bits really used, not 8 bits scaled
    assert sidecar(out, "aba_none_av150ms")["encoding"]["frames"]["format"] == "png16"


@pytest.mark.parametrize("offset", OFFSETS)
def test_the_audio_offset_is_real_in_every_file(deg, offset):
    _, out, _ = deg
    expected = CHIRP_AT + offset * RATE // 1000  # no lead-in: 1 ms is 48 samples
    for folder in ("none", "blur3"):
        sid = f"aba_{folder}_av{offset}ms"
        assert sidecar(out, sid)["audio"]["audio_start_sample"] == offset * 48
        assert sidecar(out, sid)["audio_offset_ms"] == offset
        for suffix, codec in ((".mp4", "aac"), (".webm", "opus")):
            y, rate, name = decode_audio(out / folder / f"{sid}{suffix}")
            assert (rate, name) == (RATE, codec)
            assert locate(y, chirp()) == expected, (sid, suffix)


def test_trial_lists_have_the_factor_levels_and_reference_files_that_exist(deg):
    _, out, _ = deg
    rows = list(csv.DictReader((out / "conditions.csv").open(encoding="utf-8")))
    assert [r["id"] for r in rows] == IDS
    assert [(r["degradation"], r["audio_offset_ms"], r["condition"]) for r in rows] == [
        ("none", "-100", "intact"), ("none", "150", "intact"),
        ("blur3", "-100", "blur3"), ("blur3", "150", "blur3"),
    ]  # fmt: skip
    assert [r["stimulus"] for r in rows] == [f"{i.split('_')[1]}/{i}.mp4" for i in IDS]
    assert all((out / r["stimulus"]).is_file() for r in rows)
    assert {r["consonant"] for r in rows} == {"b"} and {r["token"] for r in rows} == {"aba"}
    meta = list(csv.DictReader((out / "stimuli.csv").open(encoding="utf-8")))
    assert all((out / m["sidecar"]).is_file() for m in meta)
    assert [m["degradations"] for m in meta] == ["", "", "blur:sigma=3", "blur:sigma=3"]
    timeline = json.loads((out / "timeline.json").read_text())
    trials = timeline["timeline"]
    assert [t["data"]["degradation"] for t in trials] == ["none", "none", "blur3", "blur3"]
    assert all((out / t["stimulus"][0]).is_file() for t in trials)
    for k in (1, 2):
        listed = list(csv.DictReader((out / "lists" / f"list_{k:02d}.csv").open()))
        assert sorted(r["id"] for r in listed) == sorted(IDS)
        assert all((out / r["stimulus"]).is_file() for r in listed)


def test_a_degraded_version_is_made_again_from_the_finished_render(deg, tmp_path):
    design, out_ref, _ = deg
    out = tmp_path / "resume"
    shutil.copytree(out_ref, out)
    (out / "blur3" / "aba_blur3_av150ms.mp4").unlink()  # lost: made again, from the file
    more = design.read_text().replace('"blur3"]', '"blur3", "mosaic:block=4"]')
    added = design.parent / "more.toml"  # beside the first: the same audio file
    added.write_text(more)
    keep = [k for k in stimulus_files(out) if "aba_blur3_av150ms" not in k]
    before = {k: ((out / k).stat().st_ino, (out / k).stat().st_mtime_ns) for k in keep}
    proc = lipstim("batch", added, "-o", out, "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    st = statuses(out)
    new = {"aba_blur3_av150ms", "aba_mosaic-block-4_av-100ms", "aba_mosaic-block-4_av150ms"}
    assert {k for k, v in st.items() if v == "rendered"} == new
    assert report(out)["renders"] == 0  # every source was finished: nothing rendered
    for o in report(out)["stimuli"]:
        if o["id"] in new:
            assert o["degraded_from"]["video"] == "finished"
    assert {k: ((out / k).stat().st_ino, (out / k).stat().st_mtime_ns) for k in keep} == before
    # made from the finished file, it is the same as made from a fresh render
    files = stimulus_files(out)
    assert {k: v for k, v in files.items() if "aba_blur3_av150ms" in k} == {
        k: v for k, v in stimulus_files(out_ref).items() if "aba_blur3_av150ms" in k
    }
    mosaic = json.loads(files["mosaic-block-4/aba_mosaic-block-4_av150ms.json"])
    assert mosaic["degradations"][0]["block"] == 4 and mosaic["condition"] == "mosaic:block=4"


def test_a_changed_wav_makes_every_stimulus_again(tmp_path):
    design = setup(tmp_path, DESIGN.replace("[-100, 150]", "[150]"))
    out = tmp_path / "out"
    proc = lipstim("batch", design, "-o", out, "--workers", "1")
    assert proc.returncode == 0, proc.stderr
    assert report(out)["renders"] == 1 and report(out)["counts"]["rendered"] == 2
    write_chirp(tmp_path, at=CHIRP_AT + 960)  # the same path, other samples
    proc = lipstim("batch", design, "-o", out, "--workers", "1")
    assert proc.returncode == 0, proc.stderr
    assert set(statuses(out).values()) == {"rendered"}
    for sid in ("aba_none", "aba_blur3"):
        folder = sid.split("_")[1]
        y, _, _ = decode_audio(out / folder / f"{sid}.mp4")
        assert locate(y, chirp()) == CHIRP_AT + 960 + 150 * 48


def test_without_a_none_level_the_render_is_not_kept(tmp_path):
    text = (
        '[factors]\nconsonant = ["m"]\n[settings]\nsize = [64, 48]\n'
        'degradation = "invert:mode=flip"\n'
    )
    out = tmp_path / "out"
    path = tmp_path / "only.toml"
    path.write_text(text)
    proc = lipstim("batch", path, "-o", out)
    assert proc.returncode == 0, proc.stderr
    assert sorted(stimulus_files(out)) == ["ama.TextGrid", "ama.json", "ama.mp4", "ama.tracks.csv"]
    sc = json.loads((out / "ama.json").read_text())
    assert sc["derived_from"]["video"].startswith("not kept")
    assert sc["degradations"][0]["mode"] == "flip" and report(out)["renders"] == 1
    # the same design undegraded: its frames, upside down, are the degraded video's
    path.write_text(text.replace("invert:mode=flip", "none"))
    proc = lipstim("batch", path, "-o", tmp_path / "clean")
    assert proc.returncode == 0, proc.stderr
    flipped = np.asarray(decode_luma(out / "ama.mp4"), float)
    clean = np.asarray(decode_luma(tmp_path / "clean" / "ama.mp4"), float)
    assert flipped.shape == clean.shape and flipped.shape[1:] == (48, 64)
    assert np.abs(flipped - clean[:, ::-1, :]).mean() < 2.0
    assert np.abs(flipped - clean).mean() > 4 * np.abs(flipped - clean[:, ::-1, :]).mean()


def test_dask_writes_the_same_bytes_for_a_design_with_degradations(deg, tmp_path):
    design, out_ref, _ = deg
    out = tmp_path / "dask"
    proc = lipstim("batch", design, "-o", out, "--dask", "local:2")
    assert proc.returncode == 0, proc.stderr
    assert report(out)["backend"] == {"kind": "dask", "address": "local:2"}
    assert stimulus_files(out) == stimulus_files(out_ref)
    for name in ("conditions.csv", "timeline.json", "stimuli.csv"):
        assert (out / name).read_bytes() == (out_ref / name).read_bytes()


def test_rendering_presets_reach_the_frames(tmp_path):
    # A background factor and fixed 4x MSAA: the sidecars say what was drawn, and the
    # decoded corner pixel (bare background) is the preset's colour through the BT.709 OETF
    # in limited range: black gives Y' 16; grey18 (linear 0.18) gives
    # 16 + 219 * (1.099 * 0.18 ** 0.45 - 0.099) = 16 + 219 * 0.4090 = 105.6.
    folder = tmp_path / "presets"
    folder.mkdir()
    (folder / "design.toml").write_text(
        '[factors]\nconsonant = ["b"]\nbackground = ["grey18", "black"]\n'
        '[settings]\nsize = [64, 48]\nantialias = "msaa4"\nlighting = "flat"\n'
    )
    out = folder / "out"
    proc = lipstim("batch", folder / "design.toml", "-o", out)
    assert proc.returncode == 0, proc.stderr
    for sid, y_expected in (("aba_bg-grey18", 105.6), ("aba_bg-black", 16)):
        renderer = json.loads((out / f"{sid}.json").read_text())["render"]
        assert renderer["antialias"] == "msaa4" and renderer["msaa_samples"] == 4
        assert renderer["lighting"]["preset"] == "flat"
        assert renderer["background"]["preset"] == sid.split("bg-")[1]
        y = decode_luma(out / f"{sid}.mp4")[0].astype(float)
        assert abs(y[:4, :4].mean() - y_expected) <= 1.0, (sid, y[:4, :4].mean())
