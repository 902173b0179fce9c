"""visemes: shorthand, ARPAbet, default durations and targets, with hand-computed values."""

from __future__ import annotations

import pytest

from visemes.durations import time_phonemes
from visemes.errors import LipstimError
from visemes.inventory import load_inventory
from visemes.parse import parse_arpabet, segments_from_input
from visemes.shorthand import parse_shorthand
from visemes.targets import load_targets

SHORTHAND = {
    "a": "AA",
    "i": "IY",
    "u": "UW",
    "e": "EH",
    "o": "OW",
    "b": "B",
    "d": "D",
    "g": "G",
    "p": "P",
    "t": "T",
    "k": "K",
    "m": "M",
    "n": "N",
    "f": "F",
    "v": "V",
    "s": "S",
    "z": "Z",
    "l": "L",
    "r": "R",
    "w": "W",
    "y": "Y",
    "h": "HH",
    "th": "TH",
    "dh": "DH",
    "sh": "SH",
    "zh": "ZH",
    "ch": "CH",
    "j": "JH",
    "ng": "NG",
}


@pytest.mark.parametrize(("letter", "arpabet"), sorted(SHORTHAND.items()))
def test_every_shorthand_letter(letter, arpabet):
    assert [s for s, _ in parse_shorthand(f"a/{letter}/a")] == ["AA", arpabet, "AA"]


def test_shorthand_with_and_without_slashes():
    assert parse_shorthand("a/b/a") == [("AA", 1), ("B", None), ("AA", 1)]
    assert parse_shorthand("aba") == parse_shorthand("a/b/a")
    assert [s for s, _ in parse_shorthand("atha")] == ["AA", "TH", "AA"]
    assert [s for s, _ in parse_shorthand("a/b/a/d/a")] == ["AA", "B", "AA", "D", "AA"]


def test_unknown_shorthand_names_token_and_position():
    with pytest.raises(LipstimError, match=r"'x' \(position 2 of 'a/x/a'\)"):
        parse_shorthand("a/x/a")
    with pytest.raises(LipstimError, match="character 2"):
        parse_shorthand("axa")


def test_arpabet_parsing_and_errors():
    assert parse_arpabet("AA1 B AA0") == [("AA", 1), ("B", None), ("AA", 0)]
    with pytest.raises(LipstimError, match=r"'QQ' \(position 2"):
        parse_arpabet("AA1 QQ AA1")
    with pytest.raises(LipstimError, match="stress digit"):
        parse_arpabet("AA7")


def test_inventory_covers_general_american():
    inv = load_inventory()
    assert len([p for p in inv.values() if p.kind != "silence"]) == 39
    assert len({p.ipa for p in inv.values()}) == len(inv)  # IPA is one-to-one


def test_default_durations_hand_computed():
    # durations.toml: lead-in 0.30, stressed vowel 0.22, stop 0.10, lead-out 0.30.
    segs = segments_from_input("a/b/a")
    assert [s.symbol for s in segs] == ["sil", "AA", "B", "AA", "sil"]
    assert [(s.start, s.end) for s in segs] == [
        (0.0, 0.3),
        (0.3, 0.52),
        (0.52, 0.62),
        (0.62, 0.84),
        (0.84, 1.14),
    ]
    # Unstressed vowel: 0.22 * 0.6 = 0.132; rate 2 halves every phoneme, not the silences.
    fast = time_phonemes([("AA", 0), ("B", None)], rate=2.0)
    assert fast[1].duration == pytest.approx(0.066)
    assert fast[2].duration == pytest.approx(0.05)
    assert fast[0].duration == pytest.approx(0.3)
    with pytest.raises(LipstimError, match="outside 0.25..4"):
        time_phonemes([("AA", 1)], rate=10)


def test_every_phoneme_has_a_target_and_bilabials_are_strong():
    table = load_targets()
    assert set(table.targets) == set(load_inventory())
    for sym in ("B", "P", "M"):
        assert table[sym].dominance["orbicularis_oris"] == 1.0
        assert table[sym].values["jaw_deg"] == 0.0
    for sym in ("T", "D", "N", "S", "Z", "K", "G", "HH"):
        assert table[sym].dominance["risorius_l"] < 0.5  # weak lip shape
    # A bilateral name sets both sides.
    assert table["IY"].values["risorius_l"] == table["IY"].values["risorius_r"] == 0.7


def test_user_target_table_errors_cite_file_and_key(tmp_path):
    from importlib import resources

    text = resources.files("visemes").joinpath("data/targets.toml").read_text()
    bad = tmp_path / "mine.toml"
    bad.write_text(text.replace("[AA]\njaw_deg = 14.0", "[AA]\njaw_deg = 99.0"))
    with pytest.raises(LipstimError, match=r"mine.toml: key 'AA.jaw_deg': 99 is outside"):
        load_targets(bad)
    bad.write_text(text.replace("[AA]\njaw_deg = 14.0", "[AA]\njaw_deg = 14.0\nsmile = 1.0"))
    with pytest.raises(LipstimError, match=r"key 'AA.smile': unknown channel; valid: jaw_deg"):
        load_targets(bad)
    bad.write_text("[AA\n")
    with pytest.raises(LipstimError, match=r"mine.toml: invalid TOML: .*line 1"):
        load_targets(bad)


def test_user_table_overrides_one_phoneme(tmp_path):
    from importlib import resources

    text = resources.files("visemes").joinpath("data/targets.toml").read_text()
    mine = tmp_path / "mine.toml"
    mine.write_text(text.replace("[AA]\njaw_deg = 14.0", "[AA]\njaw_deg = 18.0"))
    assert load_targets(mine)["AA"].values["jaw_deg"] == 18.0
    assert load_targets()["AA"].values["jaw_deg"] == 14.0


def test_a_silence_label_alone_is_not_read_as_a_word():
    """'sil' (or 'sp', 'SIL') alone was read as the English word S IH1 L; it is an error that
    says how to get a face at rest, or the word."""
    from visemes.errors import LipstimError
    from visemes.parse import phones_from_input

    for text in ("sil", "sp", "SIL", " sil  sp "):
        with pytest.raises(LipstimError, match="is a silence label, not speech"):
            phones_from_input(text)
    assert [p.symbol for p in phones_from_input("sil{S IH1 L}")] == ["S", "IH", "L"]
