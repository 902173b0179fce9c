"""Speech audio for tokens: the stop-landmark detector on hand-made signals with known
landmarks, espeak-ng tokens re-timed to their acoustics, the source registry and its errors,
a recording + TextGrid as a source, and MBROLA (skipped, with the reason, when absent)."""

from __future__ import annotations

import ctypes.util

import numpy as np
import pytest

from conftest import write_praat_textgrid
from stimuli.designs.speech.landmarks import find_stop, load_params
from visemes.errors import LipstimError

needs_espeak = pytest.mark.skipif(
    ctypes.util.find_library("espeak-ng") is None, reason="libespeak-ng is not installed"
)
RATE = 22050


def vowel(n, f0=120.0, rate=RATE, amp=6000.0):
    """A steady vowel-like tone: harmonics of f0 up to 4 kHz at 1/k amplitude."""
    t = np.arange(n) / rate
    k = np.arange(1, int(4000 / f0) + 1)
    return amp * (np.sin(2 * np.pi * f0 * np.outer(t, k)) / k).sum(axis=1) / 2


def synthetic_stop(voiced: bool, seed=0):
    """vowel 200 ms | closure 60 ms (silent, or a 120 Hz voice bar) | 8 ms noise burst |
    vowel 200 ms; returns samples and the true onset / release samples."""
    rng = np.random.default_rng(seed)
    v = round(0.2 * RATE)
    closure = round(0.06 * RATE)
    burst = round(0.008 * RATE)
    t = np.arange(closure) / RATE
    bar = 1500.0 * np.sin(2 * np.pi * 120 * t) if voiced else np.zeros(closure)
    noise = rng.normal(0, 1500.0, burst) * np.linspace(1, 0.3, burst)
    x = np.concatenate([vowel(v), bar, noise, vowel(v)])
    return np.round(x).astype(np.int16), v, v + closure


@pytest.mark.parametrize("voiced", [False, True])
def test_landmarks_of_a_hand_made_stop_are_found_to_half_a_millisecond(voiced):
    x, onset, release = synthetic_stop(voiced)
    found = find_stop(x, RATE, (0.1, (release + 0.1 * RATE) / RATE))
    assert found is not None
    # The vowel's last sample and the burst's first are known exactly; the detector's
    # windows are 2 ms, and it reads each landmark from the window on its far side.
    assert abs(found.onset_sample - onset) <= 0.0005 * RATE
    assert abs(found.release_sample - release) <= 0.0005 * RATE
    assert found.threshold_db == pytest.approx(found.reference_db - 25.0)
    assert found.closure_db < found.threshold_db < found.burst_db


def test_no_closure_no_landmarks_and_the_table_is_validated(tmp_path):
    steady = vowel(round(0.5 * RATE)).astype(np.int16)
    assert find_stop(steady, RATE, (0.1, 0.4)) is None
    bad = tmp_path / "lm.toml"
    bad.write_text("[stop]\nwindow_ms = 2\nfloor_dB = 25\n")
    with pytest.raises(LipstimError, match=r"lm.toml: key 'stop.floor_dB': unknown key; valid"):
        load_params(bad)
    bad.write_text("[stop]\nwindow_ms = 0\nfloor_db = 25\nmin_closure_ms = 10\n")
    with pytest.raises(LipstimError, match=r"key 'stop.window_ms': 0 is outside"):
        load_params(bad)


@needs_espeak
@pytest.mark.parametrize("token", ["a/b/a", "a/p/a", "i/g/i"])
def test_espeak_stops_are_retimed_to_their_closure_and_burst(token):
    from stimuli.designs.speech.speech_audio import speech_audio

    sa = speech_audio(token)
    x, sr = sa.audio.samples.astype(float), sa.audio.rate
    v1, c, v2 = sa.segments[1:4]
    assert (v1.end, c.start, c.end, v2.start) == (
        sa.onset_s,
        sa.onset_s,
        sa.release_s,
        sa.release_s,
    )
    assert sa.record["retimed"] and sa.record["anchors"]["method"].startswith("acoustic")
    d2 = np.diff(x, n=2, prepend=[0, 0]) ** 2
    closure = d2[round(sa.onset_s * sr) : round(sa.release_s * sr)]
    burst = d2[round(sa.release_s * sr) : round((sa.release_s + 0.005) * sr)]
    vowel_before = d2[round(v1.start * sr) : round(v1.end * sr)]
    # The closure is quiet at high frequencies (< 1 % of the vowel's mean power, i.e. more
    # than 20 dB down) and the burst is loud (over 30x the closure's).
    assert closure.mean() < 0.01 * vowel_before.mean()
    assert burst.mean() > 30 * closure.mean()
    assert 0.03 < sa.release_s - sa.onset_s < 0.09  # 30-90 ms closures
    # What the re-timing corrects, measured: espeak-ng ends a voiced stop after its burst
    # and transition, and puts a voiceless stop's closure into the vowel before it.
    given = sa.given_segments[2]
    if token == "a/p/a":
        assert given.start - sa.onset_s > 0.03 and abs(given.start - sa.release_s) < 0.002
    else:
        assert given.end - sa.release_s > 0.02


@needs_espeak
def test_non_stops_keep_their_boundaries():
    from stimuli.designs.speech.speech_audio import speech_audio

    sa = speech_audio("a/m/a")
    assert not sa.record["retimed"] and sa.segments == sa.given_segments
    assert (sa.onset_s, sa.release_s) == (sa.segments[2].start, sa.segments[2].end)
    assert sa.record["anchors"]["method"].startswith("segment boundaries")


def test_source_registry_and_voice_errors(tmp_path):
    from stimuli.designs.speech.speech_audio import SOURCES, audio_source, check_source

    assert tuple(SOURCES) == ("espeak", "mbrola", "recording")
    with pytest.raises(
        LipstimError, match=r"unknown audio source 'festival'; valid: espeak, mbrola, recording"
    ):
        check_source("festival")
    with pytest.raises(LipstimError, match=r"'mb-us1' is an MBROLA voice; .* --audio mbrola"):
        check_source("espeak", "mb-us1")
    with pytest.raises(LipstimError, match=r"'en-us' is not an MBROLA voice"):
        check_source("mbrola", "en-us")
    with pytest.raises(LipstimError, match=r"needs --recordings DIR"):
        audio_source("recording")
    with pytest.raises(LipstimError, match=r"--recordings .*nowhere: no such folder"):
        audio_source("recording", recordings=tmp_path / "nowhere")
    with pytest.raises(LipstimError, match=r"--recordings is for --audio recording, not espeak"):
        audio_source("espeak", recordings=tmp_path)
    with pytest.raises(
        LipstimError, match=r"no recording of 'aba' in .*: aba.wav and aba.TextGrid missing"
    ):
        audio_source("recording", recordings=tmp_path).speech("a/b/a")
    assert check_source("espeak") == "en-us" and check_source("recording") is None


def mbrola_installed(voice="mb-us1") -> bool:
    from visemes.espeak import mbrola_voice_paths

    program, paths = mbrola_voice_paths(voice)
    return program is not None and paths[0].is_file()


def test_missing_mbrola_voice_is_the_install_message_never_a_fallback():
    from stimuli.designs.speech.speech_audio import audio_source

    if mbrola_installed():
        pytest.skip("MBROLA us1 is installed here: the missing-voice error cannot occur")
    with pytest.raises(LipstimError) as err:
        audio_source("mbrola")  # default voice mb-us1, checked before anything renders
    msg = str(err.value)
    assert "MBROLA voice 'mb-us1' needs" in msg and "apt-get install mbrola mbrola-us1" in msg
    assert "\n" not in msg


@needs_espeak
@pytest.mark.skipif(not mbrola_installed(), reason="MBROLA and its us1 voice are not installed")
def test_mbrola_voice_gives_a_retimed_stop():
    from stimuli.designs.speech.speech_audio import audio_source

    sa = audio_source("mbrola").speech("a/b/a")
    assert sa.voice == "mb-us1" and sa.audio.rate == 16000 and sa.record["retimed"]


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    """A 'recording' of a/b/a: espeak-ng's speech as a WAV, with a TextGrid of its phones."""
    from stimuli.encode.audio import write_wav
    from visemes.parse import timed_segments

    if ctypes.util.find_library("espeak-ng") is None:
        pytest.skip("libespeak-ng is not installed")
    folder = tmp_path_factory.mktemp("recordings")
    timed = timed_segments("a/b/a", timing="espeak")
    write_wav(folder / "aba.wav", timed.audio, timed.sample_rate)
    end = len(timed.audio) / timed.sample_rate
    write_praat_textgrid(folder / "aba.TextGrid", timed.segments, end)
    return folder


def test_a_recording_with_its_textgrid_is_a_source(recordings, tmp_path):
    from stimuli.designs.speech.speech_audio import audio_source, speech_audio

    rec = audio_source("recording", recordings=recordings).speech("a/b/a")
    synth = speech_audio("a/b/a")
    assert rec.audio.rate == 22050 and np.array_equal(rec.audio.samples, synth.audio.samples)
    # The same samples give the same landmarks, whichever way they arrived.
    assert (rec.onset_s, rec.release_s) == (synth.onset_s, synth.release_s)
    assert [s.symbol for s in rec.segments] == ["sil", "AA", "B", "AA", "sil"]
    assert rec.record["wav"].endswith("aba.wav") and len(rec.record["wav_sha256"]) == 64
    with pytest.raises(LipstimError, match=r"--rate 1.2 with a recording"):
        audio_source("recording", recordings=recordings).speech("a/b/a", rate=1.2)
    # A TextGrid of another token, or of another length, is refused with the file named.
    (tmp_path / "ada.wav").write_bytes((recordings / "aba.wav").read_bytes())
    (tmp_path / "ada.TextGrid").write_bytes((recordings / "aba.TextGrid").read_bytes())
    with pytest.raises(
        LipstimError, match=r"ada.TextGrid: its phones AA B AA are not the token a/d/a"
    ):
        audio_source("recording", recordings=tmp_path).speech("a/d/a")
    (tmp_path / "aba.wav").write_bytes((recordings / "aba.wav").read_bytes())
    write_praat_textgrid(
        tmp_path / "aba.TextGrid", synth.given_segments[:-1], synth.given_segments[-2].end
    )
    with pytest.raises(
        LipstimError, match=r"aba.TextGrid: it ends at 0.804 s but aba.wav lasts 1.111 s"
    ):
        audio_source("recording", recordings=tmp_path).speech("a/b/a")
