"""`lipstim phonemes` through the real command (python -m stimuli, in a subprocess)."""

from __future__ import annotations

import json
import wave

import pytest

from conftest import lipstim

TEXTGRID = """\
File type = "ooTextFile"
Object class = "TextGrid"

0
0.62
<exists>
1
"IntervalTier"
"phones"
0
0.62
3
0
0.3
""
0.3
0.4
"B"
0.4
0.62
"AA1"
"""


def _one_line_error(proc):
    assert proc.returncode == 1, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("lipstim: error: "), proc.stderr
    assert "Traceback" not in proc.stderr
    return lines[0]


def test_text_as_json_with_words():
    proc = lipstim("phonemes", "speech", "--json")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)
    # lead-in 0.3; S fricative 0.12; P stop 0.10; IY1 vowel 0.22; CH affricate 0.14; lead-out
    assert [(r["symbol"], r["start"], r["end"]) for r in rows] == [
        ("sil", 0.0, 0.3), ("S", 0.3, 0.42), ("P", 0.42, 0.52), ("IY1", 0.52, 0.74),
        ("CH", 0.74, 0.88), ("sil", 0.88, 1.18),
    ]  # fmt: skip
    assert [r.get("word") for r in rows] == [None, "speech", "speech", "speech", "speech", None]


def test_ipa_output_and_textgrid_input(tmp_path):
    path = tmp_path / "aligned.TextGrid"
    path.write_text(TEXTGRID, encoding="utf-16")
    proc = lipstim("phonemes", "--textgrid", path, "--ipa", "--json")
    assert proc.returncode == 0, proc.stderr
    assert [(r["symbol"], r["start"], r["end"]) for r in json.loads(proc.stdout)] == [
        ("sil", 0.0, 0.3), ("b", 0.3, 0.4), ("ˈɑ", 0.4, 0.62)
    ]  # fmt: skip


def test_unknown_word_is_one_line_with_the_inline_syntax():
    line = _one_line_error(lipstim("phonemes", "the lipreadingz"))
    assert "the word 'lipreadingz' is not in CMUdict" in line and "lipreadingz{" in line


def test_malformed_textgrid_is_one_line_naming_file_and_line(tmp_path):
    path = tmp_path / "bad.TextGrid"
    path.write_text(TEXTGRID.replace('"B"', '"B'))
    line = _one_line_error(lipstim("phonemes", "--textgrid", path))
    assert f"{path}, line 21: a text opened with" in line
    assert "the text starting on line 18 runs over several lines" in line
    line = _one_line_error(lipstim("phonemes", "--textgrid", path, "--tier", "x", "a/b/a"))
    assert "give exactly one of INPUT, --textgrid FILE or --segments FILE" in line


@pytest.mark.parametrize("args", [("a/b/a", "--tier", "phones"), ("a/b/a", "--audio", "x.wav")])
def test_option_misuse(args):
    line = _one_line_error(lipstim("phonemes", *args))
    assert "--textgrid" in line or "--timing espeak" in line


def test_espeak_timing_writes_audio_as_long_as_the_segments(tmp_path):
    wav = tmp_path / "aba.wav"
    proc = lipstim("phonemes", "a/b/a", "--timing", "espeak", "--audio", wav, "--json")
    if proc.returncode != 0 and "libespeak-ng is not installed" in proc.stderr:
        pytest.skip("libespeak-ng is not installed")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)
    assert [r["symbol"] for r in rows] == ["sil", "AA1", "B", "AA1", "sil"]
    with wave.open(str(wav)) as w:
        assert (w.getnchannels(), w.getsampwidth(), w.getframerate()) == (1, 2, 22050)
        seconds = w.getnframes() / w.getframerate()
    assert abs(rows[-1]["end"] - seconds) <= 0.001
    assert rows[0]["start"] == 0.0


def test_visemes_export():
    proc = lipstim("phonemes", "a/b/a", "--visemes", "rhubarb", "--json")
    assert proc.returncode == 0, proc.stderr
    assert [(r["viseme"], r["start"], r["end"]) for r in json.loads(proc.stdout)] == [
        ("X", 0.0, 0.3), ("D", 0.3, 0.52), ("A", 0.52, 0.62), ("D", 0.62, 0.84), ("X", 0.84, 1.14)
    ]  # fmt: skip
