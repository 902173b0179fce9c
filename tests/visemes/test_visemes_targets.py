"""Viseme targets (every phoneme, user tables that extend the shipped one) and the exported
viseme inventories (MPEG-4, Preston Blair, Rhubarb)."""

from __future__ import annotations

import pytest

from visemes.errors import LipstimError
from visemes.inventory import load_inventory
from visemes.parse import segments_from_input
from visemes.targets import load_targets
from visemes.viseme_sets import SET_NAMES, load_viseme_set, to_visemes


def test_every_phoneme_has_a_target_in_range():
    table = load_targets()
    assert set(table.targets) == set(load_inventory())
    for target in table.targets.values():
        for ch in table.channels:
            assert ch.lo <= target.values[ch.name] <= ch.hi
            assert 0.0 <= target.dominance[ch.name] <= 1.0


def test_user_table_overrides_one_phoneme_and_inherits_the_rest(tmp_path):
    mine = tmp_path / "mine.toml"
    mine.write_text('extends = "targets"\n[AA]\njaw_deg = 18.0\n[UW]\ndominance = { jaw = 0.3 }\n')
    shipped, table = load_targets(), load_targets(mine)
    assert table.name == "mine" and table.origin == str(mine)
    assert table["AA"].values["jaw_deg"] == 18.0
    # AA keeps its shipped risorius 0.1 and dominance; UW keeps its lips dominance 1.0.
    assert table["AA"].values["risorius_l"] == 0.1
    assert table["AA"].dominance["jaw_deg"] == 0.9
    assert table["UW"].dominance["jaw_deg"] == 0.3
    assert table["UW"].dominance["orbicularis_oris"] == 1.0
    for sym in shipped.targets:
        if sym not in ("AA", "UW"):
            assert table[sym] == shipped[sym]


def test_extends_by_relative_path_and_chains(tmp_path):
    (tmp_path / "base.toml").write_text('extends = "targets"\n[B]\njaw_deg = 1.0\n')
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "top.toml").write_text('extends = "../base.toml"\n[AA]\njaw_deg = 20.0\n')
    table = load_targets(sub / "top.toml")
    assert table["B"].values["jaw_deg"] == 1.0 and table["AA"].values["jaw_deg"] == 20.0


def test_extends_errors_cite_the_right_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('extends = "targets"\n[AA]\njaw_deg = 99.0\n')
    with pytest.raises(LipstimError, match=r"bad.toml: key 'AA.jaw_deg': 99 is outside"):
        load_targets(bad)
    unknown = tmp_path / "unknown.toml"
    unknown.write_text('extends = "targets"\n[QQ]\njaw_deg = 1.0\n')
    with pytest.raises(LipstimError, match=r"unknown.toml: key 'QQ': not an ARPAbet phoneme"):
        load_targets(unknown)
    loop = tmp_path / "loop.toml"
    loop.write_text('extends = "loop.toml"\n')
    with pytest.raises(LipstimError, match="extends itself"):
        load_targets(loop)
    missing = tmp_path / "m.toml"
    missing.write_text('extends = "nope.toml"\n')
    with pytest.raises(LipstimError, match="nope.toml: cannot read"):
        load_targets(missing)


@pytest.mark.parametrize("name", SET_NAMES)
def test_every_phoneme_has_a_viseme_in_every_set(name):
    vset = load_viseme_set(name)
    for symbol in load_inventory():
        assert vset.viseme(symbol) in vset.visemes


def test_viseme_assignments_hand_checked():
    mpeg4 = load_viseme_set("mpeg4")  # ISO/IEC 14496-2's example phonemes per viseme
    assert [mpeg4.viseme(s) for s in ("P", "F", "TH", "T", "K", "SH", "S", "N", "R")] == [
        "1", "2", "3", "4", "5", "6", "7", "8", "9"
    ]  # fmt: skip
    assert [mpeg4.viseme(s) for s in ("AA", "EH", "IH", "AO", "UH", "sil")] == [
        "10", "11", "12", "13", "14", "0"
    ]  # fmt: skip
    blair = load_viseme_set("preston-blair")
    assert [blair.viseme(s) for s in ("M", "F", "L", "W", "AA", "EH", "UW", "S", "sil")] == [
        "MBP", "FV", "L", "WQ", "AI", "E", "U", "etc", "rest"
    ]  # fmt: skip
    rhubarb = load_viseme_set("rhubarb")
    assert [rhubarb.viseme(s) for s in ("B", "AA", "F", "L", "UW", "AO", "EH", "sil")] == [
        "A", "D", "G", "H", "F", "E", "C", "X"
    ]  # fmt: skip
    assert rhubarb.viseme("AH", 0) == "B" and rhubarb.viseme("AH", 1) == "D"
    with pytest.raises(LipstimError, match="unknown viseme set 'disney'"):
        load_viseme_set("disney")


def test_timed_visemes():
    # a/b/a: sil 0-0.3, AA1 0.3-0.52, B 0.52-0.62, AA1 0.62-0.84, sil 0.84-1.14
    got = [(v.viseme, v.start, v.end) for v in to_visemes(segments_from_input("a/b/a"), "mpeg4")]
    assert got == [("0", 0.0, 0.3), ("10", 0.3, 0.52), ("1", 0.52, 0.62), ("10", 0.62, 0.84),
                   ("0", 0.84, 1.14)]  # fmt: skip
    # "boy": B 0.3-0.4, OY1 0.4-0.66; Rhubarb's OY is E then B, cut at 0.4 + 0.6 * 0.26.
    got = to_visemes(segments_from_input("boy"), "rhubarb")
    assert [v.viseme for v in got] == ["X", "A", "E", "B", "X"]
    assert [v.end for v in got] == pytest.approx([0.3, 0.4, 0.556, 0.66, 0.96])
    # Neighbours with the same viseme merge: P and M are both viseme 1.
    merged = to_visemes(segments_from_input("P M", notation="arpabet"), "mpeg4")
    assert [(v.viseme, v.symbols) for v in merged] == [("0", ("sil",)), ("1", ("P", "M")),
                                                       ("0", ("sil",))]  # fmt: skip
