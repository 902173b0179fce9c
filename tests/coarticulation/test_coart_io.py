"""Tracks files (JSON reader and writer, TextGrid), events, plots, both methods' params, and
the ``lipstim tracks`` command."""

from __future__ import annotations

import csv
import json
import re
from fractions import Fraction

import numpy as np
import pytest

from coarticulation.blending import make_tracks, methods
from coarticulation.events import events_of, write_textgrid
from coarticulation.plot import plot_tracks
from coarticulation.tracks import Tracks
from stimuli.cli.main import main
from stimuli.face import measures as m
from visemes.errors import LipstimError
from visemes.parse import segments_from_input

METHODS = tuple(methods())


@pytest.fixture(scope="module", params=METHODS)
def aba(request):
    return make_tracks(segments_from_input("a/b/a"), fps="30000/1001", method=request.param)


def test_json_round_trip_is_exact(tmp_path, aba):
    p = tmp_path / "aba.json"
    p.write_text(aba.to_json())
    back = Tracks.from_json(p)
    assert back.fps == Fraction(30000, 1001) and back.channels == aba.channels
    assert np.array_equal(back.values, aba.values)
    assert back.segments == aba.segments
    assert back.method == aba.method and back.params == aba.params


def test_json_errors_name_file_and_key(tmp_path, aba):
    data = json.loads(aba.to_json())
    p = tmp_path / "bad.json"
    for key, value, message in [
        ("format", "other", "key 'format' must be 'lipstim-tracks/1'"),
        ("fps", "fast", "key 'fps': frame rate 'fast' is not a number"),
        ("values", [[0.0]], f"key 'values' must be one list of {len(aba.channels)} numbers"),
        ("times", [0.0], "key 'times' is not n / fps"),
        (
            "segments",
            [{"symbol": "AA1", "start": 1, "end": 0}],
            "key 'segments[0]': needs 0 <= start",
        ),
    ]:
        p.write_text(json.dumps({**data, key: value}))
        with pytest.raises(LipstimError, match=re.escape(f"bad.json: {message}")):
            Tracks.from_json(p)
    p.write_text("{")
    with pytest.raises(LipstimError, match="bad.json: not valid JSON"):
        Tracks.from_json(p)


def test_every_parameter_used_is_recorded(aba):
    p = aba.params
    assert p["targets"].endswith("targets.toml") and p["rules"].endswith("rules.toml")
    assert p["table"].endswith(f"{aba.method}.toml")
    assert [t["symbol"] for t in p["segment_targets"]] == [s.label for s in aba.segments]
    if aba.method == "cohen-massaro-1993":
        assert p["c"] == 2.0
        assert {"default", "jaw", "lips"} <= set(p["groups"])
        assert set(p["groups"]["jaw"]["vowel"]) == {"anticipatory", "carryover"}
    else:
        assert {"weak_threshold", "hold_threshold", "full_reach_s"} <= set(p)
    json.dumps(p)  # JSON-ready for the sidecar


def test_method_parameters_are_checked():
    segs = segments_from_input("a/b/a")
    with pytest.raises(LipstimError, match="unknown blending method 'magic'; valid: waters-parke"):
        make_tracks(segs, method="magic")
    with pytest.raises(LipstimError, match="has no parameter theta; valid: c, silence_alpha"):
        make_tracks(segs, method="cohen-massaro-1993", theta=3)
    with pytest.raises(LipstimError, match=r"key 'c': 0\.5 is outside the allowed range"):
        make_tracks(segs, method="cohen-massaro-1993", c=0.5)
    with pytest.raises(LipstimError, match="key 'full_reach_s': 5 is outside"):
        make_tracks(segs, full_reach_s=5)
    tr = make_tracks(segs, method="cohen-massaro-1993", c=3.0)
    assert tr.params["c"] == 3.0


def test_events_mark_closure_release_and_peak_opening(aba):
    events = dict((label, t) for t, label in events_of(aba))
    b = next(s for s in aba.segments if s.symbol == "B")
    assert events["closure_onset:B"] == b.start and events["release:B"] == b.end
    a1, a2 = [s for s in aba.segments if s.symbol == "AA"]
    peaks = [t for t, label in events_of(aba) if label == "peak_opening:AA"]
    assert len(peaks) == 2
    assert a1.start <= peaks[0] < a1.end and a2.start <= peaks[1] < a2.end
    jaw, times = aba.channel("jaw_deg"), aba.times
    inside = (times >= a1.start) & (times < a1.end)
    assert jaw[times == peaks[0]][0] == jaw[inside].max()


def test_textgrid_has_phones_and_events_tiers(tmp_path, aba):
    from praatio import textgrid

    p = write_textgrid(tmp_path / "aba.TextGrid", aba)
    tg = textgrid.openTextgrid(str(p), includeEmptyIntervals=True)
    phones = tg.getTier("phones").entries
    assert [e.label for e in phones] == [s.label for s in aba.segments]
    assert phones[-1].end == pytest.approx(float(aba.n_frames / aba.fps), abs=1e-6)
    points = [(pytest.approx(t, abs=1e-6), label) for t, label in events_of(aba)]
    assert [(e.time, e.label) for e in tg.getTier("events").entries] == points


def test_plot_is_a_deterministic_png(tmp_path, aba):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    plot_tracks(aba, a)
    plot_tracks(aba, b)
    raw = a.read_bytes()
    assert raw[:8] == b"\x89PNG\r\n\x1a\n" and len(raw) > 10_000
    assert raw == b.read_bytes()
    with pytest.raises(LipstimError, match="no channel 'tongue' to plot"):
        plot_tracks(aba, a, channels=["tongue"])


def test_cli_tracks_writes_tracks_measures_plot_and_textgrid(tmp_path, face):
    out = tmp_path / "out"
    code = main(
        [
            "-q",
            "tracks",
            "a/k/u",
            "-o",
            str(out / "aku.csv"),
            "--measures",
            str(out / "aku.measures.csv"),
            "--plot",
            str(out / "aku.png"),
            "--textgrid",
            str(out / "aku.TextGrid"),
            "--method",
            "cohen-massaro-1993",
            "--fps",
            "30000/1001",
            "--rate",
            "1.5",
        ]
    )
    assert code == 0
    tracks = Tracks.from_csv(out / "aku.csv")
    assert tracks.fps == Fraction(30000, 1001)
    rows = list(csv.DictReader((out / "aku.measures.csv").open()))
    assert list(rows[0]) == [
        "time",
        "phoneme",
        "lip_aperture_mm",
        "lip_width_mm",
        "lip_protrusion_mm",
        "jaw_deg",
        "incisor_gap_mm",
    ]
    assert len(rows) == tracks.n_frames
    assert [float(r["time"]) for r in rows] == tracks.times.tolist()
    expected = make_tracks(
        segments_from_input("a/k/u", rate=1.5), fps="30000/1001", method="cohen-massaro-1993"
    )
    labels = []
    for t in expected.times:
        seg = next(s for s in expected.segments if s.start <= t < s.end)
        labels.append(seg.label)
    assert [r["phoneme"] for r in rows] == labels
    assert {"sil", "AA1", "K", "UW1"} == set(labels)
    # The measured jaw is what the face applied at that frame.
    n = labels.index("AA1") + 2
    posed = face.pose(expected.frame(n))
    assert float(rows[n]["jaw_deg"]) == m.jaw_deg(face, posed)
    assert float(rows[n]["lip_aperture_mm"]) == m.lip_aperture_mm(face, posed)
    assert (out / "aku.png").read_bytes()[:4] == b"\x89PNG"
    assert "phones" in (out / "aku.TextGrid").read_text()


def test_cli_tracks_json_output_and_errors(tmp_path, capsys):
    p = tmp_path / "aba.json"
    assert main(["tracks", "a/b/a", "-o", str(p)]) == 0
    assert "wrote" in capsys.readouterr().out
    assert Tracks.from_json(p).method == "waters-parke"
    assert main(["tracks", "a/b/a", "-o", str(tmp_path / "x.txt")]) == 1
    assert "must end in .csv or .json" in capsys.readouterr().err
    assert main(["tracks", "a/b/a", "-o", str(p), "--method", "magic"]) == 1
    err = capsys.readouterr().err
    assert "valid: waters-parke, cohen-massaro-1993" in err and len(err.splitlines()) == 1
    assert main(["tracks", "a/b/a", "-o", str(p), "--plot", str(tmp_path / "x.jpg")]) == 1
    assert "must end in .png" in capsys.readouterr().err


def test_cli_help_lists_every_method(capsys):
    with pytest.raises(SystemExit):
        main(["tracks", "--help"])
    out = capsys.readouterr().out
    for name in METHODS:
        assert name in out
    for option in ("--measures", "--plot", "--method", "--fps", "--rate", "--textgrid"):
        assert option in out


def test_importing_the_modules_loads_no_matplotlib_or_praatio():
    from conftest import run_python

    proc = run_python(
        "import sys, coarticulation.plot, coarticulation.events, coarticulation.blending\n"
        "import stimuli.face.measures\n"
        "print([m for m in ('matplotlib', 'praatio') if m in sys.modules])"
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


def test_tracks_writes_all_its_files_or_none(tmp_path, capsys):
    """A plot that cannot be written (its path is a folder) takes the tracks CSV away too: no
    file is left looking like the command's output."""
    from stimuli.cli.main import main

    (tmp_path / "x.png").mkdir()
    assert main(["tracks", "a/b/a", "-o", str(tmp_path / "x.csv"), "--plot",
                 str(tmp_path / "x.png")]) == 1  # fmt: skip
    assert "error:" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.png"]
