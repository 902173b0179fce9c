"""espeak-ng: the mnemonic table, aligning phoneme events (hand-made event lists), and real
synthesis through libespeak-ng: segments against the audio, and against its acoustics."""

from __future__ import annotations

import ctypes.util
import shutil

import numpy as np
import pytest

from visemes.errors import LipstimError
from visemes.espeak_phonemes import (
    Unit,
    align,
    espeak_input,
    events_to_units,
    load_espeak_table,
    mnemonic_to_arpabet,
)
from visemes.inventory import load_inventory
from visemes.segments import Phone

needs_espeak = pytest.mark.skipif(
    ctypes.util.find_library("espeak-ng") is None, reason="libespeak-ng is not installed"
)


def _timed(requested, events, n):
    return [(p.symbol, s, e) for p, s, e in align(requested, events_to_units(events, n))]


def P(*symbols):
    return [Phone(s) for s in symbols]


def test_table_covers_every_phoneme_both_ways():
    table = load_espeak_table()
    for symbol in load_inventory():
        if symbol != "sil":
            name = table.from_arpabet[symbol]
            assert [s for s, _ in mnemonic_to_arpabet(name)] == [symbol], symbol


def test_mnemonics_with_stress_and_several_phonemes():
    assert mnemonic_to_arpabet("'i:") == [("IY", 1)]
    assert mnemonic_to_arpabet(",aI") == [("AY", 2)]
    assert mnemonic_to_arpabet("i:") == [("IY", 0)]
    assert mnemonic_to_arpabet("'aI3") == [("AY", 1), ("ER", 0)]
    assert mnemonic_to_arpabet("'A@") == [("AA", 1), ("R", None)]
    assert mnemonic_to_arpabet("_:") == [("sil", None)]
    assert mnemonic_to_arpabet(";") == []
    with pytest.raises(LipstimError, match=r"espeak-ng phoneme 'Q~' has no ARPAbet reading"):
        mnemonic_to_arpabet("Q~")


def test_espeak_input_keeps_every_phoneme_apart():
    nutshell = [Phone("N", None, "nutshell", None, 0), Phone("AH", 1, "nutshell", None, 0),
                Phone("T", None, "nutshell", None, 0), Phone("SH", None, "nutshell", None, 0),
                Phone("EH", 2, "nutshell", None, 0), Phone("L", None, "nutshell", None, 0)]  # fmt: skip
    assert espeak_input(nutshell) == "[[n|'V|t|S|,E|l]]"  # t|S, not tS (CH)
    hello_world = [Phone("HH", None, "hello", None, 0), Phone("AH", 0, "hello", None, 0),
                   Phone("sil", pause="short"), Phone("W", None, "world", None, 1),
                   Phone("ER", 1, "world", None, 1)]  # fmt: skip
    assert espeak_input(hello_world) == "[[h|@]], [[w|'3:]]"
    assert espeak_input(P("AA", "B", "AA")) == "[[A:|b|A:]]"


def test_align_one_event_per_phoneme():
    events = [("A:", 0), ("b", 100), ("A:", 200), ("_:", 400)]
    assert _timed(P("AA", "B", "AA"), events, 500) == [
        ("AA", 0, 100), ("B", 100, 200), ("AA", 200, 400), ("sil", 400, 500)
    ]  # fmt: skip


def test_align_leading_silence_and_appended_glide():
    # Speech starts at sample 20; the glide ';' after i: belongs to it.
    events = [("i:", 20), (";", 80), ("A:", 100)]
    assert _timed(P("IY", "AA"), events, 200) == [("sil", 0, 20), ("IY", 20, 100), ("AA", 100, 200)]


def test_align_event_with_two_phonemes_is_split_equally():
    assert _timed(P("AY", "ER"), [("aI3", 0)], 300) == [("AY", 0, 150), ("ER", 150, 300)]


def test_align_phoneme_without_time_shares_the_one_before():
    # espeak-ng folds a final l into the vowel: its event has no duration.
    assert _timed(P("AA", "L"), [("A:", 0), ("l", 200), ("_:", 200)], 300) == [
        ("AA", 0, 100), ("L", 100, 200), ("sil", 200, 300)
    ]  # fmt: skip
    # A phoneme espeak-ng did not produce at all.
    assert _timed(P("AA", "B", "AA"), [("A:", 0), ("A:", 200)], 400) == [
        ("AA", 0, 100), ("B", 100, 200), ("AA", 200, 400)
    ]  # fmt: skip


def test_align_keeps_requested_symbols_and_gives_added_time_to_the_phoneme_before():
    # Unstressed EH said as schwa: requested symbols win, times are espeak-ng's.
    assert _timed(P("EH", "N"), [("@", 0), ("n", 50)], 100) == [("EH", 0, 50), ("N", 50, 100)]
    # A linking r espeak-ng added after ER joins ER.
    assert _timed(P("ER", "AA"), [("3:", 0), ("r-", 100), ("A:", 150)], 300) == [
        ("ER", 0, 150), ("AA", 150, 300)
    ]  # fmt: skip


def test_units_are_contiguous():
    units = events_to_units([("b", 10), ("A:", 30), ("_", 90)], 100)
    assert [(u.symbol, u.start, u.end) for u in units] == [
        ("sil", 0, 10), ("B", 10, 30), ("AA", 30, 90), ("sil", 90, 100)
    ]  # fmt: skip
    assert units[0] == Unit("sil", 0, 10)


@needs_espeak
def test_letter_to_sound():
    from visemes.espeak import g2p_word, text_to_mnemonics

    assert text_to_mnemonics("speech") == "s p 'i: tS"
    assert g2p_word("speech") == [("S", None), ("P", None), ("IY", 1), ("CH", None)]


@needs_espeak
def test_synthesis_audio_length_equals_the_segments():
    from visemes.parse import timed_segments

    timed = timed_segments("Hello, world.", timing="espeak")
    audio, sr = timed.audio, timed.sample_rate
    assert audio.dtype == np.int16 and audio.ndim == 1 and sr == 22050
    segs = timed.segments
    total = sum(s.duration for s in segs)
    assert abs(total - len(audio) / sr) <= 0.001
    assert segs[0].start == 0.0 and segs[-1].end == pytest.approx(len(audio) / sr, abs=1e-12)
    assert all(a.end == b.start for a, b in zip(segs, segs[1:], strict=False))
    assert [s.label for s in segs if s.symbol != "sil"] == [
        "HH", "AH0", "L", "OW1", "W", "ER1", "L", "D"
    ]  # fmt: skip
    assert [s.word for s in segs if s.symbol != "sil"] == ["Hello"] * 4 + ["world"] * 4
    # The comma is a pause between the words; lead-in and lead-out are 0.3 s of zeros.
    assert [s.symbol for s in segs].count("sil") == 3
    assert segs[0].end >= 0.3 and not audio[: int(0.3 * sr)].any()
    assert not audio[-int(0.3 * sr) :].any()


@needs_espeak
def test_synthesis_times_match_the_acoustics():
    from visemes.parse import timed_segments

    timed = timed_segments("AA1 S AA1 M AA1", timing="espeak")
    audio, sr = timed.audio.astype(float), timed.sample_rate

    def part(seg):
        return audio[int(round(seg.start * sr)) : int(round(seg.end * sr))]

    def zcr(x):
        return np.mean(np.abs(np.diff(np.sign(x))) > 0)

    def rms(x):
        return np.sqrt(np.mean(x**2))

    sil0, a1, s, a2, m, a3, sil1 = timed.segments
    assert [x.symbol for x in timed.segments] == ["sil", "AA", "S", "AA", "M", "AA", "sil"]
    # /s/ is noise: its zero-crossing rate is far above the vowels'.
    assert zcr(part(s)) > 3 * max(zcr(part(a1)), zcr(part(a2)))
    # /m/ is quieter than the vowels around it; the silences are silent.
    assert rms(part(m)) < 0.8 * min(rms(part(a2)), rms(part(a3)))
    assert rms(part(sil0)) == 0.0 and rms(part(sil1)) < 0.01 * rms(part(a3))


@needs_espeak
def test_synthesis_is_deterministic_and_rate_changes_speed():
    from visemes.espeak import synthesize

    phones = P("AA", "B", "AA")
    one, two = synthesize(phones), synthesize(phones)
    assert np.array_equal(one.audio, two.audio) and one.segments == two.segments
    segments, audio, sample_rate = synthesize(phones)  # also unpacks as a tuple
    assert np.array_equal(audio, one.audio) and sample_rate == one.sample_rate
    fast = synthesize(phones, rate=2.0)
    assert fast.duration < 0.75 * one.duration
    with pytest.raises(LipstimError, match=r"outside espeak-ng's 80..450"):
        synthesize(phones, rate=3.0)


@needs_espeak
def test_missing_mbrola_voice_says_what_to_install():
    from visemes.espeak import mbrola_voice_paths, synthesize

    program, paths = mbrola_voice_paths("mb-us1")
    if program and paths[0].is_file():
        pytest.skip("MBROLA us1 is installed here")
    with pytest.raises(LipstimError) as err:
        synthesize(P("AA", "B", "AA"), voice="mb-us1")
    msg = str(err.value)
    assert "MBROLA voice 'mb-us1' needs" in msg and "apt-get install mbrola mbrola-us1" in msg
    assert "contrib and non-free" in msg and "docs/inputs.md" in msg
    assert ("the mbrola program" in msg) == (shutil.which("mbrola") is None)
    with pytest.raises(LipstimError, match="espeak-ng has no voice 'xx-nonesuch'"):
        synthesize(P("AA"), voice="xx-nonesuch")
