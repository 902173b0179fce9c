"""Batch designs of continuum steps, espeak-ng speech and McGurk pairs, rendered for real.

The real ``lipstim batch`` command, the real renderer at 64x48, ffmpeg and espeak-ng; files
decoded with PyAV.  Expectations are measured on the files (their bytes against a plain VCV
batch's, the burst found in the decoded audio by the tests' own detector against the
release in the sidecar) or worked out by hand from the design (names, alphas, columns).
"""

from __future__ import annotations

import csv
import ctypes.util
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from conftest import closure_and_burst_ms, decode_audio, lipstim, probe, streams

pytestmark = [pytest.mark.slow, pytest.mark.render]
needs_espeak = pytest.mark.skipif(
    ctypes.util.find_library("espeak-ng") is None, reason="libespeak-ng is not installed"
)
SET_LEVEL = ("batch-report.json", "batch-design.toml", "conditions.csv", "timeline.json",
             "stimuli.csv")  # fmt: skip
# The tests' detector reads the burst to the 1 ms frame that holds it, lipstim's to 0.5 ms
# (tests/stimuli/designs/test_designs_mcgurk.py, which also finds AAC's burst within this).
TOLERANCE_MS = 1.5
FPS = 30

CONTINUUM = """
[experiment]
name = "b-d"
[continuum]
from = "b"
to = "d"
steps = 3
[factors]
step = "all"
[settings]
size = [64, 48]
"""
VCV = """
[factors]
consonant = ["b", "d"]
[settings]
size = [64, 48]
"""
SPOKEN = """
[factors]
consonant = ["b"]
degradation = ["none", "invert"]
audio_offset_ms = [-100, 100]
[settings]
audio = "espeak"
size = [64, 48]
"""
MCGURK = """
[factors]
visual_consonant = ["b", "g"]
audio_consonant = ["b"]
audio_offset_ms = [-100, 100]
[settings]
audio = "espeak"
size = [64, 48]
"""


def batch(folder: Path, text: str, *args) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    design = folder / "design.toml"
    design.write_text(text)
    out = folder / "out"
    proc = lipstim("batch", design, "-o", out, *args)
    assert proc.returncode == 0, proc.stderr
    return out


def stimulus_files(out: Path) -> dict[str, bytes]:
    return {
        p.relative_to(out).as_posix(): p.read_bytes()
        for p in sorted(out.rglob("*"))
        if p.is_file() and ".lipstim-batch" not in p.parts and p.name not in SET_LEVEL
    }


def report(out: Path) -> dict:
    return json.loads((out / "batch-report.json").read_text())


def sidecar(out: Path, sid: str) -> dict:
    return json.loads((out / f"{sid}.json").read_text())


def rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def continuum(tmp_path_factory):
    base = tmp_path_factory.mktemp("continuum")
    return batch(base / "continuum", CONTINUUM, "--workers", "2"), batch(base / "vcv", VCV)


@pytest.fixture(scope="module")
def spoken(tmp_path_factory):
    return batch(tmp_path_factory.mktemp("spoken"), SPOKEN, "--workers", "2")


@pytest.fixture(scope="module")
def mcgurk(tmp_path_factory):
    return batch(tmp_path_factory.mktemp("mcgurk"), MCGURK, "--workers", "2")


def test_continuum_files_names_and_endpoints_identical_to_the_pure_tokens(continuum):
    out, vcv = continuum
    names = {f"aba-ada_s{k}{x}" for k in (1, 2, 3) for x in (".mp4", ".json", ".tracks.csv", ".TextGrid")}  # fmt: skip
    files = stimulus_files(out)
    assert set(files) == names
    assert report(out)["counts"]["rendered"] == 3
    pure = stimulus_files(vcv)
    for step, token in ((1, "aba"), (3, "ada")):
        assert files[f"aba-ada_s{step}.mp4"] == pure[f"{token}.mp4"]  # byte for byte
        assert files[f"aba-ada_s{step}.tracks.csv"] == pure[f"{token}.tracks.csv"]
    assert files["aba-ada_s2.mp4"] not in (pure["aba.mp4"], pure["ada.mp4"])
    mid = sidecar(out, "aba-ada_s2")
    c = mid["continuum"]
    assert (c["alpha"], c["index"], c["axes"][0]["positions"]) == (0.5, {"s": 2}, [0.0, 0.5, 1.0])
    assert c["first"]["input"] == "a/b/a" and c["second"]["input"] == "a/d/a"
    assert mid["input"] == "continuum a/b/a -> a/d/a alpha 0.5"
    # its frame count is the endpoints' interpolated, half rounding up
    n_b, n_d = (sidecar(vcv, t)["frame_count"] for t in ("aba", "ada"))
    assert mid["frame_count"] == int(np.floor(0.5 * n_b + 0.5 * n_d + 0.5))
    assert probe(out / "aba-ada_s2.mp4")["decoded_frames"] == mid["frame_count"]
    listed = rows(out / "conditions.csv")
    assert [r["stimulus"] for r in listed] == [f"aba-ada_s{k}.mp4" for k in (1, 2, 3)]
    assert [(r["step"], r["alpha"], r["continuum"]) for r in listed] == [
        ("1", "0.0", "aba-ada"), ("2", "0.5", "aba-ada"), ("3", "1.0", "aba-ada"),
    ]  # fmt: skip
    assert [r["consonant"] for r in listed] == ["b", "d", "d"]  # the nearer endpoint's label
    made = report(out)["stimuli"][1]["inputs"]["made_as"]
    assert (made["kind"], made["step"], made["alpha"]) == ("continuum", "aba-ada_s2", 0.5)


def snapshot(out: Path) -> dict:
    """Every stimulus file and finished marker: (inode, mtime in ns, sha256)."""
    paths = [p for p in sorted(out.rglob("*")) if p.is_file() and p.name not in SET_LEVEL]
    paths = [p for p in paths if "staging" not in p.parts and p.name != "lock"]
    return {
        p.relative_to(out).as_posix(): (
            p.stat().st_ino,
            p.stat().st_mtime_ns,
            hashlib.sha256(p.read_bytes()).hexdigest(),
        )
        for p in paths
    }


@pytest.mark.parametrize("kind", ["continuum", pytest.param("mcgurk", marks=needs_espeak)])
def test_a_rerun_skips_every_stimulus_and_rewrites_no_file(kind, request):
    out = request.getfixturevalue(kind)
    out = out[0] if isinstance(out, tuple) else out
    before = snapshot(out)
    assert any(".lipstim-batch/done/" in k for k in before)
    proc = lipstim("batch", out.parent / "design.toml", "-o", out)
    assert proc.returncode == 0, proc.stderr
    r = report(out)
    assert r["counts"]["skipped"] == len(r["stimuli"]) and r["counts"]["rendered"] == 0
    assert snapshot(out) == before


def test_dask_local_cluster_writes_the_same_continuum_bytes(continuum, tmp_path):
    out, _ = continuum
    again = batch(tmp_path, CONTINUUM, "--dask", "local:2")
    assert report(again)["backend"] == {"kind": "dask", "address": "local:2"}
    assert stimulus_files(again) == stimulus_files(out)


@needs_espeak
@pytest.mark.parametrize("offset", [-100, 100])
def test_espeak_speech_is_in_the_file_at_its_offset(spoken, offset):
    from visemes.espeak import espeak_version

    sid = f"aba_none_av{offset}ms"
    sc = sidecar(spoken, sid)
    assert streams(spoken / f"{sid}.mp4")["audio"]["codec"] == "aac"
    assert sc["audio_offset_ms"] == offset and sc["audio"]["source"] == "espeak"
    assert sc["timing"]["source"] == "espeak" and sc["timing"]["espeak_version"] == espeak_version()
    assert sc["audio"]["speech"]["anchors"]["method"].startswith("acoustic")
    y, rate, _ = decode_audio(spoken / f"{sid}.mp4")
    n = sc["frame_count"] * rate // FPS  # the audio spans the video ...
    assert sc["audio"]["samples"] == n and 0 <= len(y) - n < 1024  # ... to AAC's last frame
    _, burst_ms = closure_and_burst_ms(y, rate)
    # the token is timed by its own speech: /b/ ends (the lips open) at its burst, so the
    # burst in the file is the release plus the offset
    b = next(p for p in sc["phonemes"] if p["symbol"] == "B")
    assert abs(burst_ms - 1000 * b["end"] - offset) <= TOLERANCE_MS, (burst_ms, b["end"])
    assert sc["timing"]["retimed_stops"][0]["landmarks"]["release_s"] == pytest.approx(b["end"], abs=1e-6)  # fmt: skip


@needs_espeak
def test_the_degraded_version_carries_the_same_speech(spoken):
    for offset in (-100, 100):
        a, _, _ = decode_audio(spoken / f"aba_none_av{offset}ms.mp4")
        b, _, _ = decode_audio(spoken / f"aba_invert_av{offset}ms.mp4")
        assert np.array_equal(a, b)  # the same samples, placed again and encoded alike
        sc = sidecar(spoken, f"aba_invert_av{offset}ms")
        assert sc["condition"] == "invert" and sc["audio_offset_ms"] == offset
    r = report(spoken)
    assert r["renders"] == 2 and r["counts"]["rendered"] == 4


@needs_espeak
def test_mcgurk_names_trial_lists_and_offsets(mcgurk):
    ids = ["V-aba_A-aba_av-100ms", "V-aba_A-aba_av100ms", "V-aga_A-aba_av-100ms", "V-aga_A-aba_av100ms"]  # fmt: skip
    assert {Path(k).stem for k in stimulus_files(mcgurk) if k.endswith(".mp4")} == set(ids)
    listed = rows(mcgurk / "conditions.csv")
    assert [r["id"] for r in listed] == ids
    for column in ("visual", "audio", "offset_ms", "congruent", "correct_response"):
        assert column in listed[0]
    for r, (visual, offset) in zip(listed, [("aba", -100), ("aba", 100), ("aga", -100), ("aga", 100)], strict=True):  # fmt: skip
        assert (r["visual"], r["audio"], float(r["offset_ms"]), r["congruent"]) == (
            visual, "aba", offset, str(visual == "aba"),
        )  # fmt: skip
        assert (r["visual_consonant"], r["audio_consonant"]) == (visual[1], "b")
        assert r["consonant"] == r["correct_response"] == "b"  # the audio's consonant
        assert float(r["audio_offset_ms"]) == offset
    timeline = json.loads((mcgurk / "timeline.json").read_text())
    assert [t["data"]["congruent"] for t in timeline["timeline"]] == [True, True, False, False]
    for offset in (-100, 100):
        sid = f"V-aga_A-aba_av{offset}ms"
        sc = sidecar(mcgurk, sid)
        assert sc["design"]["set"] == "mcgurk" and sc["design"]["token"] == sid
        y, rate, _ = decode_audio(mcgurk / f"{sid}.mp4")
        _, burst_ms = closure_and_burst_ms(y, rate)
        g = next(p for p in sc["phonemes"] if p["symbol"] == "G")  # the video's release
        assert abs(burst_ms - 1000 * g["end"] - offset) <= TOLERANCE_MS, (burst_ms, g["end"])
