"""Stimuli timed by their own speech, end to end: ``vcv --audio espeak`` and ``--audio
recording`` (a WAV with a praatio-written TextGrid), and ``say`` with ``--timing espeak`` or
``--textgrid`` + ``--audio``; audio streams probed and decoded, lips measured against the
acoustic closure found in the decoded audio."""

from __future__ import annotations

import csv
import ctypes.util
import json

import numpy as np
import pytest

from conftest import closure_and_burst_ms, decode_audio, lipstim, streams, write_praat_textgrid

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        ctypes.util.find_library("espeak-ng") is None, reason="libespeak-ng is not installed"
    ),
]
FPS = 30


def sidecar(path):
    return json.loads(path.with_suffix(".json").read_text())


def placed(samples, rate, n_total):
    """``samples`` resampled to 48 kHz from sample 0, padded or cut to ``n_total``."""
    from stimuli.encode.audio import resample

    src = resample(samples, rate, 48000)
    out = np.zeros(n_total, np.int16)
    out[: min(len(src), n_total)] = src[:n_total]
    return out


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    """espeak-ng's /aba/ saved as a 'recording': aba.wav and a praatio TextGrid of it."""
    from stimuli.encode.audio import write_wav
    from visemes.parse import timed_segments

    folder = tmp_path_factory.mktemp("rec")
    timed = timed_segments("a/b/a", timing="espeak")
    write_wav(folder / "aba.wav", timed.audio, timed.sample_rate)
    write_praat_textgrid(folder / "aba.TextGrid", timed.segments, len(timed.audio) / 22050)
    return folder


@pytest.fixture(scope="module")
def spoken(tmp_path_factory):
    out = tmp_path_factory.mktemp("spoken") / "set"
    proc = lipstim(
        "vcv", "--consonants", "b,d", "--vowels", "a", "--audio", "espeak", "--size", "64x48",
        "--audio-codec", "flac", "-o", out,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "2 pass, 0 with warnings, 0 fail" in proc.stdout
    return out


def test_vcv_with_espeak_audio_has_the_speech_for_the_video_length(spoken):
    from stimuli.designs.speech.speech_audio import speech_audio
    from visemes.espeak import espeak_version

    for token in ("aba", "ada"):
        mp4 = spoken / f"{token}.mp4"
        sc = sidecar(mp4)
        s = streams(mp4)
        assert s["audio"]["codec"] == "flac"
        assert s["audio"]["duration_s"] == s["video"]["duration_s"] == sc["frame_count"] / FPS
        y, rate, _ = decode_audio(mp4)
        speech = speech_audio(f"a/{token[1]}/a")
        assert np.array_equal(y.astype(np.int16), placed(speech.audio.samples, 22050, len(y)))
        assert sc["timing"] == {
            "source": "espeak", "voice": "en-us", "espeak_version": espeak_version(),
            "retimed_stops": sc["audio"]["speech"]["retimed_stops"],
        }  # fmt: skip
        assert sc["audio"]["source"] == "espeak" and sc["design"]["token"] == token
    rows = list(csv.DictReader(open(spoken / "conditions.csv", newline="")))
    assert [r["stimulus"] for r in rows] == ["aba.mp4", "ada.mp4"]
    assert "visual" not in rows[0]  # a plain VCV set: no audiovisual columns


def test_lips_are_shut_through_the_acoustic_closure_of_b(spoken):
    mp4 = spoken / "aba.mp4"
    sc = sidecar(mp4)
    closure_ms, burst_ms = closure_and_burst_ms(decode_audio(mp4)[0])
    assert 40 <= burst_ms - closure_ms <= 90
    aperture = sc["measures"]["lip_aperture_mm"]
    inside = [n for n in range(len(aperture)) if closure_ms <= 1000 * n / FPS < burst_ms]
    assert inside and all(aperture[n] <= 0.5 for n in inside), [aperture[n] for n in inside]
    # open on the vowels on both sides (the validation's open-vowel threshold, 8 mm)
    assert max(aperture[: inside[0]]) >= 8 and max(aperture[inside[-1] :]) >= 8
    # /d/'s closure is behind the lips: they stay apart through it
    ada = spoken / "ada.mp4"
    c, b = closure_and_burst_ms(decode_audio(ada)[0])
    lips = sidecar(ada)["measures"]["lip_aperture_mm"]
    assert min(lips[n] for n in range(len(lips)) if c <= 1000 * n / FPS < b) > 0.5


def test_say_timing_espeak_is_the_same_stimulus_as_the_set_token(spoken, tmp_path):
    out = tmp_path / "aba.mp4"
    proc = lipstim("say", "a/b/a", "--timing", "espeak", "--size", "64x48",
                       "--audio-codec", "flac", "-q", "-o", out)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    said, token = sidecar(out), sidecar(spoken / "aba.mp4")
    assert said["phonemes"] == token["phonemes"]  # stops re-timed the same way
    assert said["sha256"]["aba.mp4"] == token["sha256"]["aba.mp4"]  # byte-identical video
    assert said["timing"]["source"] == "espeak" and said["audio"]["source"] == "espeak"


def test_vcv_from_recordings(recordings, tmp_path):
    out = tmp_path / "rec"
    proc = lipstim("vcv", "--consonants", "b", "--vowels", "a", "--audio", "recording",
                       "--recordings", recordings, "--size", "64x48", "--audio-codec", "flac",
                       "-q", "-o", out)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    sc = sidecar(out / "aba.mp4")
    assert sc["timing"]["source"] == "recording" and sc["timing"]["wav"].endswith("aba.wav")
    assert len(sc["timing"]["textgrid_sha256"]) == 64 and sc["timing"]["retimed_stops"]
    y, _, _ = decode_audio(out / "aba.mp4")
    from stimuli.encode.audio import read_wav

    wav = read_wav(recordings / "aba.wav")
    assert np.array_equal(y.astype(np.int16), placed(wav.samples, wav.rate, len(y)))
    proc = lipstim("vcv", "--consonants", "b,d", "--vowels", "a", "--audio", "recording",
                       "--recordings", recordings, "-o", tmp_path / "missing")  # fmt: skip
    assert proc.returncode == 1 and "no recording of 'ada'" in proc.stderr
    assert not (tmp_path / "missing" / "aba.mp4").exists()  # checked before rendering


def test_say_with_a_textgrid_and_its_recording(recordings, tmp_path):
    out = tmp_path / "utt.mp4"
    proc = lipstim("say", "--textgrid", recordings / "aba.TextGrid", "--audio",
                       recordings / "aba.wav", "--size", "64x48", "--audio-codec", "flac",
                       "-q", "-o", out)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    sc = sidecar(out)
    assert sc["timing"]["source"] == "textgrid" and len(sc["timing"]["textgrid_sha256"]) == 64
    assert sc["audio"]["source"].endswith("aba.wav")
    closure_ms, burst_ms = closure_and_burst_ms(decode_audio(out)[0])
    b = next(p for p in sc["phonemes"] if p["symbol"] == "B")
    # the TextGrid's /b/ (espeak-ng's event times) was re-timed to the closure heard
    assert abs(1000 * b["start"] - closure_ms) <= 1.5 and abs(1000 * b["end"] - burst_ms) <= 1.5


@pytest.mark.parametrize(
    "args, message",
    [
        (
            ["a/b/a", "--timing", "espeak", "--audio", "x.wav"],
            "--timing espeak makes its own audio",
        ),
        (["a/b/a", "--tier", "phones"], "--tier applies to --textgrid FILE only"),
        (["--timing", "espeak"], "give INPUT (e.g. a/b/a), --textgrid FILE or --segments FILE"),
        (["a/b/a", "--voice", "en-gb"], "--voice needs --timing espeak or --g2p espeak"),
        (["a/b/a", "--timing", "espeak", "--voice", "xx-none"], "espeak-ng has no voice 'xx-none'"),
    ],
)
def test_say_timing_errors_are_one_line(tmp_path, args, message):
    proc = lipstim("say", *args, "-o", tmp_path / "x.mp4")
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.startswith("lipstim: error: ") and message in proc.stderr
    assert proc.stderr.count("\n") == 1 and not (tmp_path / "x.mp4").exists()


def test_a_changed_textgrid_renders_the_timed_say_again(recordings, tmp_path):
    """say --textgrid resumes: the same TextGrid keeps the finished stimulus, a TextGrid with
    /b/ 40 ms later renders it again, with the new times in its sidecar."""
    grid = tmp_path / "aba.TextGrid"
    grid.write_text((recordings / "aba.TextGrid").read_text())
    out = tmp_path / "utt.mp4"

    def say():
        proc = lipstim("say", "--textgrid", grid, "--size", "64x48", "-o", out)
        assert proc.returncode == 0, proc.stderr
        return proc.stdout

    assert "(kept" not in say()
    b0 = next(p for p in sidecar(out)["phonemes"] if p["symbol"] == "B")
    assert "(kept: already rendered" in say()
    text = grid.read_text()
    start, end = f"{b0['start']:.6f}".rstrip("0"), f"{b0['end']:.6f}".rstrip("0")
    assert f"xmin = {start}" in text and f"xmax = {end}" in text, text
    later = f"{b0['end'] + 0.04:.6f}".rstrip("0")
    grid.write_text(text.replace(f"xmax = {end}", f"xmax = {later}")
                    .replace(f"xmin = {end}", f"xmin = {later}"))  # fmt: skip
    assert "(kept" not in say()
    b1 = next(p for p in sidecar(out)["phonemes"] if p["symbol"] == "B")
    assert b1["start"] == pytest.approx(b0["start"])
    assert b1["end"] == pytest.approx(b0["end"] + 0.04)
