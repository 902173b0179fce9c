"""Reading forced-aligner TextGrids: both formats, both encodings, MFA's labels and tiers, and
one-line errors that name the file and the line.  Every fixture is written here by hand."""

from __future__ import annotations

import codecs

import pytest

from visemes.errors import LipstimError
from visemes.segments import Segment
from visemes.textgrid import read_textgrid, write_textgrid

# MFA-style long format: a words tier and a phones tier, ARPAbet with stress, an empty
# interval at each end and "sp" inside.  Line numbers matter for the error tests.
LONG = """\
File type = "ooTextFile"
Object class = "TextGrid"

xmin = 0
xmax = 1.5
tiers? <exists>
size = 2
item []:
    item [1]:
        class = "IntervalTier"
        name = "words"
        xmin = 0
        xmax = 1.5
        intervals: size = 4
        intervals [1]:
            xmin = 0
            xmax = 0.25
            text = ""
        intervals [2]:
            xmin = 0.25
            xmax = 0.9
            text = "speech"
        intervals [3]:
            xmin = 0.9
            xmax = 1.2
            text = "is"
        intervals [4]:
            xmin = 1.2
            xmax = 1.5
            text = ""
    item [2]:
        class = "IntervalTier"
        name = "phones"
        xmin = 0
        xmax = 1.5
        intervals: size = 8
        intervals [1]:
            xmin = 0
            xmax = 0.25
            text = ""
        intervals [2]:
            xmin = 0.25
            xmax = 0.37
            text = "S"
        intervals [3]:
            xmin = 0.37
            xmax = 0.45
            text = "P"
        intervals [4]:
            xmin = 0.45
            xmax = 0.71
            text = "IY1"
        intervals [5]:
            xmin = 0.71
            xmax = 0.9
            text = "CH"
        intervals [6]:
            xmin = 0.9
            xmax = 1.0
            text = "IH0"
        intervals [7]:
            xmin = 1.0
            xmax = 1.2
            text = "Z"
        intervals [8]:
            xmin = 1.2
            xmax = 1.5
            text = "sp"
"""

EXPECTED_LONG = [
    Segment("sil", 0.0, 0.25),
    Segment("S", 0.25, 0.37, None, "speech"),
    Segment("P", 0.37, 0.45, None, "speech"),
    Segment("IY", 0.45, 0.71, 1, "speech"),
    Segment("CH", 0.71, 0.9, None, "speech"),
    Segment("IH", 0.9, 1.0, 0, "is"),
    Segment("Z", 1.0, 1.2, None, "is"),
    Segment("sil", 1.2, 1.5),
]

# Short format with MFA's IPA labels (english_mfa: tʃ, iː, no stress), tiers in the other
# order, and a "sil" inside.
SHORT = """\
File type = "ooTextFile"
Object class = "TextGrid"

0
1.2
<exists>
2
"IntervalTier"
"phones"
0
1.2
6
0
0.25
""
0.25
0.37
"s"
0.37
0.45
"p"
0.45
0.71
"iː"
0.71
0.9
"tʃ"
0.9
1.2
"sil"
"IntervalTier"
"words"
0
1.2
3
0
0.25
""
0.25
0.9
"speech"
0.9
1.2
""
"""

EXPECTED_SHORT = [
    Segment("sil", 0.0, 0.25),
    Segment("S", 0.25, 0.37, None, "speech"),
    Segment("P", 0.37, 0.45, None, "speech"),
    Segment("IY", 0.45, 0.71, None, "speech"),
    Segment("CH", 0.71, 0.9, None, "speech"),
    Segment("sil", 0.9, 1.2),
]


def _write(tmp_path, text, encoding="utf-8", name="a.TextGrid"):
    path = tmp_path / name
    if encoding == "utf-8-bom":
        path.write_bytes(codecs.BOM_UTF8 + text.encode("utf-8"))
    elif encoding == "utf-16-le-bom":
        path.write_bytes(codecs.BOM_UTF16_LE + text.encode("utf-16-le"))
    elif encoding == "utf-16-be-bom":
        path.write_bytes(codecs.BOM_UTF16_BE + text.encode("utf-16-be"))
    else:
        path.write_bytes(text.encode(encoding))
    return path


ENCODINGS = ["utf-8", "utf-8-bom", "utf-16-le-bom", "utf-16-be-bom", "utf-16-le", "utf-16-be"]


@pytest.mark.parametrize("encoding", ENCODINGS)
def test_long_format_every_encoding(tmp_path, encoding):
    assert read_textgrid(_write(tmp_path, LONG, encoding)) == EXPECTED_LONG


@pytest.mark.parametrize("encoding", ENCODINGS)
def test_short_format_with_ipa_labels_every_encoding(tmp_path, encoding):
    assert read_textgrid(_write(tmp_path, SHORT, encoding)) == EXPECTED_SHORT


def test_windows_line_ends(tmp_path):
    assert read_textgrid(_write(tmp_path, LONG.replace("\n", "\r\n"))) == EXPECTED_LONG


def test_mfa_multi_speaker_tier_names_and_explicit_tiers(tmp_path):
    text = LONG.replace('"words"', '"anna - words"').replace('"phones"', '"anna - phones"')
    assert read_textgrid(_write(tmp_path, text)) == EXPECTED_LONG
    renamed = LONG.replace('"words"', '"ortho"').replace('"phones"', '"segs"')
    path = _write(tmp_path, renamed)
    with pytest.raises(
        LipstimError, match=r"no 'phones' tier; its tiers are: ortho, segs; .*--tier"
    ):
        read_textgrid(path)
    segs = read_textgrid(path, tier="segs", word_tier="ortho")
    assert segs == EXPECTED_LONG
    without_words = read_textgrid(path, tier="segs")
    assert [s.word for s in without_words] == [None] * 8
    with pytest.raises(LipstimError, match="no tier named 'nope'; its tiers are: ortho, segs"):
        read_textgrid(path, tier="nope")


def test_gaps_and_lowercase_arpabet(tmp_path):
    # A hand-made tier: no interval from 0 to 0.1, a gap 0.3-0.4, nothing after 0.5 to xmax.
    text = """File type = "ooTextFile"
Object class = "TextGrid"

0
0.8
<exists>
1
"IntervalTier"
"phones"
0
0.8
3
0.1
0.2
"b"
0.2
0.3
"aa1"
0.4
0.5
"d"
"""
    assert read_textgrid(_write(tmp_path, text)) == [
        Segment("sil", 0.0, 0.1),
        Segment("B", 0.1, 0.2),
        Segment("AA", 0.2, 0.3, 1),
        Segment("sil", 0.3, 0.4),
        Segment("D", 0.4, 0.5),
        Segment("sil", 0.5, 0.8),
    ]


def test_syllabic_label_is_split_in_two(tmp_path):
    text = SHORT.replace('"tʃ"', '"n̩"')
    segs = read_textgrid(_write(tmp_path, text))
    # n̩ from 0.71 to 0.9 -> AH0 0.71-0.805, N 0.805-0.9
    assert segs[4:6] == [
        Segment("AH", 0.71, 0.805, 0, "speech"),
        Segment("N", 0.805, 0.9, None, "speech"),
    ]


def test_spoken_noise(tmp_path):
    text = LONG.replace('text = "IH0"', 'text = "spn"').replace('text = "is"', 'text = "<unk>"')
    path = _write(tmp_path, text)
    with pytest.raises(LipstimError) as err:
        read_textgrid(path)
    msg = str(err.value)
    assert f"{path}, line 60: interval 6 of tier 'phones' is 'spn'" in msg
    assert "the word '<unk>'" in msg
    assert "--spn silence" in msg and "\n" not in msg
    segs = read_textgrid(path, spn="silence")
    assert segs[5] == Segment("sil", 0.9, 1.0)


def test_round_trip_with_the_writer(tmp_path):
    segs = [Segment("sil", 0.0, 0.3), Segment("AA", 0.3, 0.52, 1), Segment("B", 0.52, 0.62),
            Segment("AA", 0.62, 0.84, 1), Segment("sil", 0.84, 1.14)]  # fmt: skip
    path = write_textgrid(tmp_path / "w.TextGrid", segs)
    assert read_textgrid(path) == segs


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            "xmax = 0.37\n",
            "xmax = 0.37x\n",
            r"line 43: '0.37x' is not a number \(interval 2 of "
            r"tier 'phones': end time",
        ),
        ('text = "sp"', 'text = "sp', r"line 68: a text opened with \" is never closed"),
        (
            'text = "P"',
            'text = "QQ1"',
            r"line 48, tier 'phones': label 'QQ1': 'QQ1' is not an "
            r"ARPAbet phoneme",
        ),
        ('text = "P"', 'text = "ʘ"', r"line 48, tier 'phones': label 'ʘ': 'ʘ' is not an ARPAbet"),
        (
            "xmin = 0.45\n",
            "xmin = 0.40\n",
            r"line 50: interval 4 of tier 'phones' starts at "
            r"0.4 s, before the previous one ends \(0.45 s\)",
        ),
        (
            "xmax = 0.71\n",
            "xmax = 0.45\n",
            r"line 51: interval 4 of tier 'phones' ends \(0.45 s\) "
            r"at or before it starts",
        ),
        (
            "intervals: size = 8",
            "intervals: size = 9",
            r"line 68: the file ends where interval 9 "
            r"of tier 'phones': start time",
        ),
        ("size = 2\n", "size = 1\n", r"line 32: unexpected data after the last tier"),
        (
            'class = "IntervalTier"\n        name = "phones"',
            'class = "Tier"\n        name = "phones"',
            r"line 32: tier 2 has class \"Tier\"",
        ),
        ('Object class = "TextGrid"', 'Object class = "Pitch"', r"line 2: the object class is"),
    ],
)
def test_malformed_files_name_the_line(tmp_path, old, new, message):
    assert old in LONG
    path = _write(tmp_path, LONG.replace(old, new, 1))
    with pytest.raises(LipstimError, match=message) as err:
        read_textgrid(path)
    assert str(err.value).startswith(str(path))
    assert "\n" not in str(err.value)


def test_point_tier_is_not_a_phone_tier(tmp_path):
    text = """File type = "ooTextFile"
Object class = "TextGrid"

0
1
<exists>
1
"TextTier"
"phones"
0
1
1
0.5
"B"
"""
    with pytest.raises(LipstimError, match=r"line 8: tier 'phones' is a point tier"):
        read_textgrid(_write(tmp_path, text))


def test_unknown_ipa_label(tmp_path):
    path = _write(tmp_path, SHORT.replace('"tʃ"', '"ʘ"'))
    with pytest.raises(
        LipstimError,
        match=r"line 27, tier 'phones': label 'ʘ': 'ʘ' \(character 1 "
        r"of 'ʘ'\) is not an IPA symbol",
    ):
        read_textgrid(path)


def test_layout_praatio_cannot_read_is_a_clear_error(tmp_path):
    # Praat's format allows a short file without the blank third line; praatio 6.2 does not.
    path = _write(tmp_path, SHORT.replace('TextGrid"\n\n', 'TextGrid"\n', 1))
    with pytest.raises(LipstimError, match="praatio cannot read its layout .*blank third line"):
        read_textgrid(path)


def test_unreadable_files(tmp_path):
    path = tmp_path / "bin.TextGrid"
    path.write_bytes(b"ooBinaryFile\x08TextGrid")
    with pytest.raises(LipstimError, match="binary TextGrid"):
        read_textgrid(path)
    path = tmp_path / "latin1.TextGrid"
    path.write_bytes(LONG.replace('"speech"', '"caf\xe9"').encode("latin-1"))
    with pytest.raises(LipstimError, match=r"line 22: not UTF-8 or UTF-16"):
        read_textgrid(path)
    with pytest.raises(LipstimError, match="cannot read"):
        read_textgrid(tmp_path / "missing.TextGrid")


def test_a_tier_without_phones_is_an_error_not_silence(tmp_path):
    """An empty phone tier, or one of only silences, names the file, line and tier (it was
    read as one long silence)."""
    from conftest import write_praat_textgrid

    only_sil = write_praat_textgrid(
        tmp_path / "sil.TextGrid", [Segment("sil", 0.0, 0.4), Segment("sil", 0.4, 1.0)], 1.0
    )
    with pytest.raises(LipstimError, match=r"sil.TextGrid, line \d+: tier 'phones' has only "
                                           r"silence .*no phone to say"):  # fmt: skip
        read_textgrid(only_sil)
    from praatio import textgrid

    tg = textgrid.Textgrid()
    tg.addTier(textgrid.IntervalTier("phones", [], 0.0, 1.0))
    tg.save(str(tmp_path / "empty.TextGrid"), format="long_textgrid", includeBlankSpaces=False)
    with pytest.raises(LipstimError, match=r"empty.TextGrid, line \d+: tier 'phones' has no "):
        read_textgrid(tmp_path / "empty.TextGrid")
