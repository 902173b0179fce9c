"""Explicit segment lists (CSV and JSON): exact times kept, errors with file and line."""

from __future__ import annotations

import json

import pytest

from visemes.errors import LipstimError
from visemes.segment_files import read_segments
from visemes.segments import Segment

ABA = [
    Segment("sil", 0.0, 0.3),
    Segment("AA", 0.3, 0.52, 1, "aba"),
    Segment("B", 0.52, 0.62, None, "aba"),
    Segment("AA", 0.62, 0.84, 0, "aba"),
    Segment("sil", 0.84, 1.14),
]


def test_csv_with_and_without_header(tmp_path):
    with_header = tmp_path / "a.csv"
    with_header.write_text(
        "symbol,start,end,word\n# a comment\nsil,0,0.3\nAA1,0.3,0.52,aba\n\n"
        "B,0.52,0.62,aba\nAA0,0.62,0.84,aba\nsil,0.84,1.14,\n"
    )
    assert read_segments(with_header) == ABA
    bare = tmp_path / "b.csv"
    bare.write_text(
        "sil,0,0.3\nAA1,0.3,0.52,aba\nB,0.52,0.62,aba\nAA0,0.62,0.84,aba\nsil,0.84,1.14\n"
    )
    assert read_segments(bare) == ABA
    reordered = tmp_path / "c.csv"
    reordered.write_text("start,end,symbol\n0,0.3,sil\n0.3,0.5,b\n")
    assert read_segments(reordered) == [Segment("sil", 0.0, 0.3), Segment("B", 0.3, 0.5)]
    unknown = tmp_path / "d.csv"
    unknown.write_text("symbol,start,stop\nsil,0,0.3\n")
    with pytest.raises(LipstimError, match=r"d.csv, line 1: the header must name"):
        read_segments(unknown)


def test_json_list_and_lipstim_output(tmp_path):
    rows = [s.as_dict() for s in ABA]  # what `lipstim phonemes --json` prints
    path = tmp_path / "a.json"
    path.write_text(json.dumps(rows, indent=1))
    assert read_segments(path) == ABA
    sidecar = tmp_path / "s.json"
    sidecar.write_text(json.dumps({"phonemes": rows, "fps": "30/1"}))
    assert read_segments(sidecar) == ABA


def test_ipa_symbols(tmp_path):
    path = tmp_path / "ipa.csv"
    path.write_text("sil,0,0.3\nɑ,0.3,0.52\nb,0.52,0.62\nˈɑ,0.62,0.84\n")
    assert [(s.symbol, s.stress) for s in read_segments(path)] == [
        ("sil", None), ("AA", None), ("B", None), ("AA", 1)
    ]  # fmt: skip


@pytest.mark.parametrize(
    ("body", "message"),
    [
        (
            "sil,0,0.3\nB,0.3,0.4\nAA1,0.45,0.6\n",
            r"line 3: gap from 0.4 s to 0.45 s before "
            r"segment 3; add a 'sil' segment 0.4,0.45",
        ),
        (
            "sil,0,0.3\nB,0.25,0.4\n",
            r"line 2: segment 2 starts at 0.25 s, before the previous "
            r"one ends \(0.3 s\)",
        ),
        ("sil,0,0.3\nB,0.3,0.3\n", r"line 2: segment 2 ends \(0.3 s\) at or before it starts"),
        ("sil,0,0.3\nQQ1,0.3,0.4\n", r"line 2: label 'QQ1': 'QQ1' is not an ARPAbet phoneme"),
        ("B,0.1,0.2\n", r"line 1: gap from 0 s to 0.1 s"),
        ("sil,0,zero\n", r"line 1: end 'zero' is not a number"),
        ("sil,0\n", r"line 1: expected 3 or 4 values"),
        ("sil,0,0.3\nspn,0.3,0.4\n", r"line 2: 'spn' \(spoken noise\) is not a phoneme"),
        ("sil,0,0.3\nAA1 B,0.3,0.4\n", r"line 2: 'AA1 B' is 2 phonemes"),
    ],
)
def test_csv_errors_name_file_and_line(tmp_path, body, message):
    path = tmp_path / "bad.csv"
    path.write_text(body)
    with pytest.raises(LipstimError, match=message) as err:
        read_segments(path)
    assert str(err.value).startswith(str(path))


def test_json_errors_name_the_line(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(
        '[\n {"symbol": "sil", "start": 0, "end": 0.3},\n'
        ' {"symbol": "B", "start": 0.3, "end": 0.4},\n'
        ' {"symbol": "AA1", "start": 0.4, "end": 0.35}\n]\n'
    )
    with pytest.raises(LipstimError, match=r"bad.json, line 4: segment 3 ends \(0.35 s\)"):
        read_segments(path)
    path.write_text('[\n {"symbol": "sil", "start": 0, "end": 0.3},\n {"symbol": "B"\n]')
    with pytest.raises(LipstimError, match=r"bad.json, line 4: invalid JSON"):
        read_segments(path)
    path.write_text('[\n {"symbol": "sil", "start": 0, "end": 0.3},\n {"symbol": "B", "end": 1}\n]')
    with pytest.raises(LipstimError, match=r"line 3: segment 2 has no 'start'"):
        read_segments(path)
    path.write_text('[{"symbol": "sil", "start": "0", "end": 0.3}]')
    with pytest.raises(LipstimError, match=r"line 1: 'start' must be a number"):
        read_segments(path)
    other = tmp_path / "x.txt.gz"
    other.write_text("")
    with pytest.raises(LipstimError, match="must be a .csv or .json"):
        read_segments(other)
