"""``lipstim mcgurk`` end to end: the real renderer, ffmpeg and espeak-ng.  The offsets are
found in the decoded audio (the burst located by this file's own detector) against the
video's release, and against the lip opening measured in the decoded frames; matrix file
counts and names; trial lists that parse and name existing files; degraded copies keep the
audio."""

from __future__ import annotations

import csv
import ctypes.util
import json
import math

import numpy as np
import pytest

from conftest import closure_and_burst_ms, decode_audio, lipstim, streams

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        ctypes.util.find_library("espeak-ng") is None, reason="libespeak-ng is not installed"
    ),
]
FPS = 30
OFFSETS = (-100, 0, 100)
# The test's detector works in 1 ms frames, so it reads the burst as the start of the 1 ms
# frame that holds it (up to 1 ms early); lipstim's detector, which placed the audio, reads
# it to within 0.5 ms (tests/stimuli/designs/test_designs_speech_audio.py).  Together: 1.5 ms.
TOLERANCE_MS = 1.5


def sidecar(folder, name):
    return json.loads((folder / f"{name}.json").read_text())


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def offsets(tmp_path_factory):
    out = tmp_path_factory.mktemp("mcgurk") / "set"
    proc = lipstim(
        "mcgurk", "--visual", "g", "--audio", "b", "--context", "a_a",
        "--offsets-ms", ",".join(map(str, OFFSETS)), "--size", "64x48",
        "--audio-codec", "flac", "-o", out,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "0 congruent, 3 incongruent" in proc.stdout
    return out


@pytest.fixture(scope="module")
def matrix(tmp_path_factory):
    out = tmp_path_factory.mktemp("matrix") / "set"
    proc = lipstim(
        "mcgurk", "--visual", "b,g", "--audio", "b,g", "--matrix", "--size", "160x120",
        "--lists", "4", "-o", out,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return out


def test_a_rerun_keeps_finished_pairs_and_renders_only_what_is_missing(offsets, tmp_path):
    import shutil

    folder = tmp_path / "set"
    shutil.copytree(offsets, folder)  # keeps mtimes
    names = [f"V-aga_A-aba_{o:+d}ms" for o in OFFSETS]
    files = [n + x for n in names for x in (".mp4", ".json", ".TextGrid", ".tracks.csv")]

    def stamp():
        return {f: ((folder / f).stat().st_mtime_ns, (folder / f).read_bytes()) for f in files}

    before = stamp()
    args = ("mcgurk", "--visual", "g", "--audio", "b", "--context", "a_a",
            "--offsets-ms", ",".join(map(str, OFFSETS)), "--size", "64x48",
            "--audio-codec", "flac", "-o", folder)  # fmt: skip
    proc = lipstim(*args)
    assert proc.returncode == 0, proc.stderr
    assert "rendered 0, kept 3 already rendered" in proc.stdout
    assert stamp() == before
    (folder / f"{names[2]}.mp4").unlink()  # an interrupted run
    proc = lipstim(*args)
    assert "rendered 1, kept 2" in proc.stdout
    after = stamp()
    assert {f: v[1] for f, v in after.items()} == {f: v[1] for f, v in before.items()}
    assert {f: v for f, v in after.items() if names[2] not in f} == {
        f: v for f, v in before.items() if names[2] not in f
    }
    # Another offset set keeps the pairs it shares; --force renders all again.
    proc = lipstim(*args[:7], "--offsets-ms", "0,100", *args[9:])
    assert "rendered 0, kept 2" in proc.stdout
    proc = lipstim(*args, "--force")
    assert proc.returncode == 0 and "kept" not in proc.stdout
    assert stamp() == after  # rendered again to the same bytes, which are left alone


def test_offsets_names_and_sidecars(offsets):
    names = sorted(p.name for p in offsets.glob("*.mp4"))
    assert names == ["V-aga_A-aba_+0ms.mp4", "V-aga_A-aba_+100ms.mp4", "V-aga_A-aba_-100ms.mp4"]
    for off in OFFSETS:
        sc = sidecar(offsets, f"V-aga_A-aba_{off:+d}ms")
        d = sc["design"]
        assert sc["audio_offset_ms"] == d["offset_ms"] == off
        assert (d["set"], d["visual"], d["audio"], d["congruent"]) == (
            "mcgurk",
            "aga",
            "aba",
            False,
        )
        assert (d["align"], d["visual_timing"]) == ("release", "source")
        # The video's release is the end of its /g/ (the tracks' C -> V boundary).
        g = next(p for p in sc["phonemes"] if p["symbol"] == "G")
        assert d["anchor"]["video_s"] == pytest.approx(g["end"], abs=1e-6)
        assert d["anchor"]["audio_minus_video_ms"] == pytest.approx(off, abs=0.011)  # 1/2 sample
        assert d["anchor"]["audio_method"].startswith("acoustic")
        assert sc["audio"]["source"] == "espeak" and sc["audio"]["speech"]["voice"] == "en-us"
        assert sc["audio"]["speech"]["espeak_version"] and sc["timing"]["source"] == "espeak"


@pytest.mark.parametrize("off", OFFSETS)
def test_the_offset_is_real_in_the_file(offsets, off):
    name = f"V-aga_A-aba_{off:+d}ms"
    sc = sidecar(offsets, name)
    y, rate, codec = decode_audio(offsets / f"{name}.mp4")
    assert (rate, codec) == (48000, "flac")
    _, burst_ms = closure_and_burst_ms(y, rate)
    g = next(p for p in sc["phonemes"] if p["symbol"] == "G")
    release_ms = 1000 * g["end"]
    assert abs(burst_ms - release_ms - off) <= TOLERANCE_MS, (burst_ms, release_ms)


def test_offsets_shift_the_same_audio_by_exactly_48_samples_per_ms(offsets):
    y0, _, _ = decode_audio(offsets / "V-aga_A-aba_+0ms.mp4")
    late, _, _ = decode_audio(offsets / "V-aga_A-aba_+100ms.mp4")
    early, _, _ = decode_audio(offsets / "V-aga_A-aba_-100ms.mp4")
    assert len(y0) == len(late) == len(early) == 33 * 48000 // FPS  # the video's length
    assert np.array_equal(late[4800:], y0[:-4800]) and not late[:4800].any()
    assert np.array_equal(early[:-4800], y0[4800:])


def test_the_file_holds_the_speech_where_the_sidecar_says(offsets):
    from stimuli.designs.speech.speech_audio import speech_audio
    from stimuli.encode.audio import resample

    speech = speech_audio("a/b/a")
    src = resample(speech.audio.samples, speech.audio.rate, 48000)
    for off in OFFSETS:
        sc = sidecar(offsets, f"V-aga_A-aba_{off:+d}ms")
        y, _, _ = decode_audio(offsets / f"V-aga_A-aba_{off:+d}ms.mp4")
        start = sc["design"]["alignment"]["shift_samples"] + 48 * off  # no lead-in
        expected = np.zeros(len(y), np.int16)
        lo, hi = max(start, 0), min(start + len(src), len(y))
        expected[lo:hi] = src[lo - start : hi - start]
        assert np.array_equal(y.astype(np.int16), expected)  # FLAC is lossless
        # The audio's burst (lipstim's detector, source samples) sits at the recorded time.
        burst = start + speech.landmarks.release_sample * 48000 / speech.audio.rate
        assert burst / 48000 == pytest.approx(sc["design"]["anchor"]["audio_s"], abs=1e-8)


def test_matrix_files_names_and_congruence(matrix):
    names = sorted(p.stem for p in matrix.glob("*.mp4"))
    assert names == ["V-aba_A-aba_+0ms", "V-aba_A-aga_+0ms", "V-aga_A-aba_+0ms", "V-aga_A-aga_+0ms"]
    for name in names:
        for suffix in (".json", ".tracks.csv", ".TextGrid"):
            assert (matrix / f"{name}{suffix}").is_file()
        d = sidecar(matrix, name)["design"]
        assert d["congruent"] == (d["visual"] == d["audio"])
        if d["congruent"]:
            # The visual token is timed by its own speech: its burst is already at its release.
            assert abs(d["alignment"]["shift_samples"]) == 0
    assert all(c.isalnum() or c in "+-_." for n in names for c in n)


def test_trial_lists_parse_and_name_existing_files(matrix):
    from stimuli.encode.files import sha256

    rows = read_csv(matrix / "conditions.csv")
    assert len(rows) == 4
    assert list(rows[0])[-5:] == ["visual", "audio", "offset_ms", "congruent", "correct_response"]
    for r in rows:
        assert (matrix / r["stimulus"]).is_file()
        assert r["stimulus"] == f"V-{r['visual']}_A-{r['audio']}_+0ms.mp4"
        assert r["congruent"] == str(r["visual"] == r["audio"]) and float(r["offset_ms"]) == 0
        assert r["consonant"] == r["correct_response"] == r["audio"][1]
    timeline = json.loads((matrix / "timeline.json").read_text())
    assert sorted(timeline["preload"]["video"]) == sorted(r["stimulus"] for r in rows)
    for trial in timeline["timeline"]:
        assert (matrix / trial["stimulus"][0]).is_file()
        data = trial["data"]
        assert data["congruent"] is (data["visual"] == data["audio"])
        assert {"visual", "audio", "offset_ms", "audio_offset_ms"} <= set(data)
    for r in read_csv(matrix / "stimuli.csv"):
        assert r["video_sha256"] == sha256(matrix / r["stimulus"]) and r["visual"]
    for k in range(1, 5):
        listed = read_csv(matrix / "lists" / f"list_{k:02d}.csv")
        assert sorted(r["stimulus"] for r in listed) == sorted(r["stimulus"] for r in rows)
        assert "congruent" in listed[0]


def test_aac_audio_burst_against_the_lips_seen_in_the_frames(matrix):
    """V-aba_A-aga: the burst of the audio /g/ (AAC, found in the decoded file) must fall
    where the decoded video shows the lips shut for /b/ and before they are seen apart."""
    from stimuli.designs.video.decode import iter_frames
    from stimuli.designs.video.framing import framing_from_sidecar

    name = "V-aba_A-aga_+0ms"
    sc = sidecar(matrix, name)
    y, rate, codec = decode_audio(matrix / f"{name}.mp4")
    assert codec == "aac"
    _, burst_ms = closure_and_burst_ms(y, rate)
    release = next(e["time"] for e in sc["events"] if e["label"] == "release:B")
    assert abs(burst_ms - 1000 * release) <= TOLERANCE_MS
    # The mouth seen in the frames: open when its box holds dark pixels (the mouth's
    # inside, luma < 20; the shut lips' darkest pixel is about 35 here).
    fr = framing_from_sidecar(sc)
    half_w, half_h = 0.6 * fr.mouth_width_px, 0.4 * fr.mouth_width_px
    box = (slice(math.floor(fr.mouth_cy - half_h), math.ceil(fr.mouth_cy + half_h)),
           slice(math.floor(fr.mouth_cx - half_w), math.ceil(fr.mouth_cx + half_w)))  # fmt: skip
    weights = np.array([0.2126, 0.7152, 0.0722])
    is_open = [bool(((f[box] @ weights) < 20).any()) for f in iter_frames(matrix / f"{name}.mp4")]
    burst_frame = math.floor(burst_ms * FPS / 1000)
    assert not is_open[burst_frame]  # shut when the burst sounds
    first_shut = burst_frame
    while not is_open[first_shut - 1]:
        first_shut -= 1
    first_open = next(n for n in range(burst_frame, len(is_open)) if is_open[n])
    assert first_shut / FPS <= burst_ms / 1000 < first_open / FPS
    assert first_open - burst_frame <= 3  # the lips part within 100 ms of the burst


def test_onset_alignment_with_a_lead_in(tmp_path):
    out = tmp_path / "onset"
    proc = lipstim(
        "mcgurk", "--visual", "d", "--audio", "b", "--align", "onset", "--offsets-ms", "-40",
        "--lead-in-ms", "100", "--size", "64x48", "--audio-codec", "flac", "-q", "-o", out,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    name = "V-ada_A-aba_-40ms_onset"
    sc = sidecar(out, name)
    assert sc["lead_in_frames"] == 3 and sc["design"]["align"] == "onset"
    closure_ms, _ = closure_and_burst_ms(decode_audio(out / f"{name}.mp4")[0])
    d = next(p for p in sc["phonemes"] if p["symbol"] == "D")
    assert abs(closure_ms - (1000 * d["start"] - 40)) <= TOLERANCE_MS


def test_speech_is_never_cut_the_error_says_the_lead_in_that_fits(tmp_path):
    from stimuli.batch.runner import run_specs
    from stimuli.batch.sets import mcgurk_specs
    from stimuli.designs.pipeline.stimulus import Settings
    from stimuli.designs.sets.mcgurk import plan_mcgurk
    from stimuli.designs.speech.speech_audio import audio_source, speech_audio

    # /aba/'s speech starts 0.3 s into its audio; its burst must land 450 ms before /aga/'s
    # release, so it starts at 0.3 + (release_g - burst_b) - 0.45 s: before frame 0.
    gap = -(0.3 + speech_audio("a/g/a").release_s - speech_audio("a/b/a").release_s - 0.45)
    frames = math.ceil(gap * FPS)
    need = math.ceil(frames * 1000 / FPS)
    pairs = plan_mcgurk("g", "b", tmp_path, offsets_ms=[-450])
    settings = Settings(size=(64, 48), audio_codec="flac")
    with pytest.raises(
        Exception, match=rf"start {1000 * gap:.1f} ms before the first frame.*--lead-in-ms {need} "
    ):
        mcgurk_specs(pairs, settings, audio_source("espeak"))  # checked before any render
    assert list(tmp_path.iterdir()) == []  # nothing rendered
    fits = Settings(size=(64, 48), audio_codec="flac", lead_in_ms=need)
    run_specs(mcgurk_specs(pairs, fits, audio_source("espeak")), tmp_path).raise_failed()
    path = pairs[0].out.with_suffix(".json")
    sc = json.loads(path.read_text())
    assert sc["design"]["alignment"]["trimmed_silence_samples"] > 0
    y, _, _ = decode_audio(path.with_suffix(".mp4"))
    first = np.flatnonzero(y)[0]
    assert first > 0  # the speech begins inside the video, after what was trimmed


def test_degrade_keeps_the_audio(offsets, matrix, tmp_path):
    for folder, name, codec in ((offsets, "V-aga_A-aba_+100ms", "flac"),
                                (matrix, "V-aba_A-aga_+0ms", "aac")):  # fmt: skip
        out = tmp_path / codec
        proc = lipstim("degrade", folder / f"{name}.mp4", "--apply", "blur:sigma=1", "-q",
                           "-o", out)  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        s_in, s_out = streams(folder / f"{name}.mp4"), streams(out / f"{name}.mp4")
        assert s_out["audio"]["codec"] == codec
        assert s_out["audio"]["duration_s"] == s_in["audio"]["duration_s"]
        a, _, _ = decode_audio(folder / f"{name}.mp4")
        b, _, _ = decode_audio(out / f"{name}.mp4")
        assert np.array_equal(a, b)  # the same packets: not re-encoded
        sc = sidecar(out, name)
        assert sc["audio"]["carried"]["how"].startswith("stream copy")
        assert sc["audio_offset_ms"] == sidecar(folder, name)["audio_offset_ms"]
        assert sc["design"]["visual"] == sidecar(folder, name)["design"]["visual"]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--visual", "g,d", "--audio", "b"], "--visual has 2 consonants and --audio 1"),
        (["--visual", "g", "--audio", "b", "--context", "a-a"], "--context 'a-a': write"),
        (["--visual", "x", "--audio", "b"], "'x' (position 2 of 'a/x/a') is not a shorthand"),
        (["--visual", "g", "--audio", "b", "--offsets-ms", "0,0"], "--offsets-ms lists one twice"),
        (["--visual", "g", "--audio", "b", "--offsets-ms", "-2000"], "within +-1000 ms"),
        (["--visual", "g", "--audio", "b", "--voice", "mb-us1"], "is an MBROLA voice"),
    ],
)
def test_mcgurk_errors_are_one_line(tmp_path, args, message):
    proc = lipstim("mcgurk", *args, "-o", tmp_path / "x")
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.startswith("lipstim: error: ") and message in proc.stderr
    assert proc.stderr.count("\n") == 1
    assert not (tmp_path / "x").exists()


def test_mcgurk_help_teaches_by_example():
    proc = lipstim("mcgurk", "--help")
    assert proc.returncode == 0
    assert (
        "lipstim mcgurk --visual g --audio b --context a_a --offsets-ms -100,0,100" in proc.stdout
    )
    assert "positive offsets: the audio comes later" in proc.stdout.lower()
