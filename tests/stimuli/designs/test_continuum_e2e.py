"""``lipstim continuum`` and ``lipstim render`` end to end: the real command, renderer, ffmpeg
and PyAV probes, at 64x48 so the renders stay fast."""

from __future__ import annotations

import csv
import hashlib
import json
from fractions import Fraction

import numpy as np
import pytest

from conftest import decode_luma, lipstim, probe

pytestmark = pytest.mark.slow

SMALL = ("--size", "64x48")
SET_FILES = {
    "conditions.csv",
    "timeline.json",
    "stimuli.csv",
    "index.html",
    "validation.json",
    "validation.txt",
    "continuum.json",
}
STEP_SUFFIXES = (".mp4", ".json", ".tracks.csv", ".TextGrid")


def sha(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def one_d(tmp_path_factory):
    folder = tmp_path_factory.mktemp("continuum") / "aba-ada"
    # --blinks none: the endpoints' tracks files are compared byte for byte with lipstim
    # tracks (which has no eyelid channels); tests/stimuli/designs/test_blinks_render.py blinks a continuum
    proc = lipstim("continuum", "b", "d", "--context", "a_a", "--steps", "4", *SMALL,
                       "--lists", "3", "--blinks", "none", "-o", folder)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return folder, proc


NAMES = ["aba-ada_s1", "aba-ada_s2", "aba-ada_s3", "aba-ada_s4"]
ALPHAS = [0.0, 1 / 3, 2 / 3, 1.0]


def test_continuum_writes_every_step_and_the_set_files(one_d):
    folder, proc = one_d
    names = NAMES
    expected = {n + suffix for n in names for suffix in STEP_SUFFIXES} | SET_FILES
    top = {p.name for p in folder.iterdir() if p.is_file()}
    assert top == expected
    assert sorted(p.name for p in (folder / "lists").iterdir()) == [
        "list_01.csv", "list_01.json", "list_02.csv", "list_02.json", "list_03.csv",
        "list_03.json", "lists.json",
    ]  # fmt: skip
    for n in names:
        sidecar = json.loads((folder / f"{n}.json").read_text())
        p = probe(folder / f"{n}.mp4")
        assert p["decoded_frames"] == sidecar["frame_count"] == 35  # 1.14 s at 30 fps
        assert p["r_frame_rate"] == Fraction(30) and (p["width"], p["height"]) == (64, 48)
        tracks_rows = (folder / f"{n}.tracks.csv").read_text().splitlines()
        assert len(tracks_rows) == 36  # header + one row per frame
        for name, digest in sidecar["sha256"].items():
            assert sha(folder / name) == digest
    assert "4 stimuli" in proc.stdout and "0 fail" in proc.stdout


def test_the_same_arguments_give_the_same_bytes(one_d, tmp_path):
    folder, _ = one_d
    again = tmp_path / "again"
    proc = lipstim("continuum", "b", "d", "--context", "a_a", "--steps", "4", *SMALL,
                       "--lists", "3", "--blinks", "none", "-q", "-o", again)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    files = sorted(p.relative_to(folder) for p in folder.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(again) for p in again.rglob("*") if p.is_file())
    assert len(files) > 30
    for rel in files:
        assert (folder / rel).read_bytes() == (again / rel).read_bytes(), rel


def _stamp(folder, names):
    return {n + x: ((folder / (n + x)).stat().st_mtime_ns, (folder / (n + x)).read_bytes())
            for n in names for x in STEP_SUFFIXES}  # fmt: skip


def test_a_rerun_keeps_finished_steps_and_renders_only_what_is_missing(one_d, tmp_path):
    import shutil

    folder = tmp_path / "set"
    shutil.copytree(one_d[0], folder)  # keeps mtimes
    args = ("continuum", "b", "d", "--context", "a_a", "--steps", "4", *SMALL, "--lists", "3",
            "--blinks", "none", "-o", folder)  # fmt: skip
    before = _stamp(folder, NAMES)
    proc = lipstim(*args)
    assert proc.returncode == 0, proc.stderr
    assert "rendered 0, kept 4 already rendered" in proc.stdout
    assert _stamp(folder, NAMES) == before  # untouched: same mtime_ns and bytes
    marker = json.loads((folder / ".lipstim-batch" / "done" / "aba-ada_s2.json").read_text())
    assert len(marker["hash"]) == 64 and "aba-ada_s2.mp4" in marker["files"]
    # An interrupted run: step 3's video never made it.  Only step 3 renders, to the same bytes.
    (folder / "aba-ada_s3.mp4").unlink()
    proc = lipstim(*args)
    assert "rendered 1, kept 3" in proc.stdout
    after = _stamp(folder, NAMES)
    assert {k: v[1] for k, v in after.items()} == {k: v[1] for k, v in before.items()}
    assert after["aba-ada_s3.mp4"][0] != before["aba-ada_s3.mp4"][0]
    assert {k: v for k, v in after.items() if "_s3" not in k} == {
        k: v for k, v in before.items() if "_s3" not in k
    }
    # Another setting renders every step; --force too.
    proc = lipstim(*args[:-2], "--crf", "20", "-q", "-o", folder)
    assert proc.returncode == 0 and proc.stdout == ""
    changed = _stamp(folder, NAMES)
    assert all(changed[n + ".mp4"][0] != after[n + ".mp4"][0] for n in NAMES)
    proc = lipstim(*args[:-2], "--crf", "20", "--force", "-o", folder)
    assert proc.returncode == 0 and "kept" not in proc.stdout
    # rendered again, to the same bytes: files holding them already are left alone
    assert _stamp(folder, NAMES) == changed


def test_endpoints_are_byte_for_byte_lipstim_tracks(one_d, tmp_path):
    folder, _ = one_d
    for token, step in (("a/b/a", "aba-ada_s1"), ("a/d/a", "aba-ada_s4")):
        out = tmp_path / f"{step}.csv"
        proc = lipstim("tracks", token, "-o", out)
        assert proc.returncode == 0, proc.stderr
        assert (folder / f"{step}.tracks.csv").read_bytes() == out.read_bytes()
    # and step 2 is something else: a third of the way (equal durations: no warp needed)
    mid = np.loadtxt(folder / "aba-ada_s2.tracks.csv", delimiter=",", skiprows=1)
    ends = [np.loadtxt(folder / f"aba-ada_s{k}.tracks.csv", delimiter=",", skiprows=1) for k in (1, 4)]  # fmt: skip
    assert np.allclose(mid, 2 / 3 * ends[0] + 1 / 3 * ends[1], atol=1e-12)
    assert not np.allclose(mid, ends[0])


def test_sidecars_record_the_continuum(one_d):
    folder, _ = one_d
    records = [json.loads((folder / f"{n}.json").read_text()) for n in NAMES]
    assert [r["continuum"]["alpha"] for r in records] == ALPHAS
    assert [r["continuum"]["pure_token"] for r in records] == [True, False, False, True]
    assert [r["continuum"]["index"] for r in records] == [{"s": k} for k in (1, 2, 3, 4)]
    assert records[1]["continuum"]["first"] == {"consonant": "B", "input": "a/b/a"}
    # the labels: /b/ below alpha 0.5, /d/ from 0.5 on (TextGrid and sidecar)
    assert [r["phonemes"][2]["symbol"] for r in records] == ["B", "B", "D", "D"]
    assert '"D"' in (folder / "aba-ada_s3.TextGrid").read_text()
    assert '"D"' not in (folder / "aba-ada_s2.TextGrid").read_text()
    aperture = [r["continuum"]["at_release"]["lip_aperture_mm"] for r in records]
    assert aperture[0] < 0.5 < aperture[1] < aperture[2] < aperture[3]  # closed /b/, open /d/
    summary = json.loads((folder / "continuum.json").read_text())
    assert [s["video"] for s in summary["steps"]] == [f"{n}.mp4" for n in NAMES]
    assert summary["axes"][0]["values"] == ALPHAS


def test_trial_lists_parse_and_reference_existing_files(one_d):
    folder, _ = one_d
    with open(folder / "conditions.csv", newline="") as f:
        conditions = list(csv.DictReader(f))
    assert [r["stimulus"] for r in conditions] == [f"{n}.mp4" for n in NAMES]
    assert [r["step"] for r in conditions] == ["1", "2", "3", "4"]
    assert [float(r["alpha"]) for r in conditions] == ALPHAS
    assert {r["continuum"] for r in conditions} == {"aba-ada"}
    assert [r["consonant"] for r in conditions] == ["b", "b", "d", "d"]
    for r in conditions:
        assert (folder / r["stimulus"]).is_file()
        assert int(r["frame_count"]) == probe(folder / r["stimulus"])["decoded_frames"]
    timeline = json.loads((folder / "timeline.json").read_text())
    trials = timeline["timeline"]
    assert [t["data"]["alpha"] for t in trials] == ALPHAS
    assert timeline["timeline"][0]["choices"] == ["b", "d"]
    assert all((folder / t["stimulus"][0]).is_file() for t in trials)
    assert sorted(timeline["preload"]["video"]) == [r["stimulus"] for r in conditions]
    with open(folder / "stimuli.csv", newline="") as f:
        meta = list(csv.DictReader(f))
    assert all((folder / r["sidecar"]).is_file() for r in meta)
    assert [r["video_sha256"] for r in meta] == [sha(folder / r["stimulus"]) for r in meta]
    with open(folder / "lists" / "list_02.csv", newline="") as f:
        listed = list(csv.DictReader(f))
    assert sorted(r["stimulus"] for r in listed) == [r["stimulus"] for r in conditions]
    assert all((folder / r["stimulus"]).is_file() and r["step"] for r in listed)
    # Step 2 (alpha 1/3, labelled /b/) does not close the lips: a warning, not a failure,
    # because an interior step is ambiguous by design; the endpoints are checked as usual.
    report = json.loads((folder / "validation.json").read_text())
    assert report["summary"] == {"stimuli": 4, "pass": 3, "warning": 1, "fail": 0}
    modes = [s["articulatory_rules"] for s in report["stimuli"]]
    assert modes == ["required", "informational", "informational", "required"]
    (closure,) = [c for c in report["stimuli"][1]["checks"] if c["rule"] == "bilabial_closure"]
    assert closure["passed"] is False and closure["severity"] == "warning"
    assert closure["value"] > 0.5
    (endpoint,) = [c for c in report["stimuli"][0]["checks"] if c["rule"] == "bilabial_closure"]
    assert endpoint["passed"] is True and endpoint["severity"] == "fail"


def test_two_dimensional_grid_end_to_end(tmp_path):
    folder = tmp_path / "grid"
    proc = lipstim("continuum", "b", "d", "--sweep", "lip_rounding=0:1", "--steps", "2x2",
                       *SMALL, "-q", "-o", folder)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == ""  # --quiet
    names = ["aba-ada_s1_w1", "aba-ada_s1_w2", "aba-ada_s2_w1", "aba-ada_s2_w2"]
    files = {p.name for p in folder.iterdir() if p.is_file()}
    assert files == {n + s for n in names for s in STEP_SUFFIXES} | SET_FILES
    with open(folder / "conditions.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["step"], r["sweep_step"], r["sweep_value"]) for r in rows] == [
        ("1", "1", "0.0"), ("1", "2", "1.0"), ("2", "1", "0.0"), ("2", "2", "1.0"),
    ]  # fmt: skip
    assert {r["sweep"] for r in rows} == {"lip_rounding"}
    for n in names:
        assert probe(folder / f"{n}.mp4")["decoded_frames"] == 35
    # rounding shows in the pictures: the rounded /b/ differs from the plain one
    plain, rounded = (decode_luma(folder / f"aba-ada_s1_w{k}.mp4") for k in (1, 2))
    assert any(not np.array_equal(a, b) for a, b in zip(plain, rounded, strict=True))


def test_bad_continuum_arguments_exit_1_with_one_line(tmp_path):
    for args, message in (
        (("b", "q"), "second consonant 'q' is not a consonant"),
        (("b", "d", "--spacing", "equal"), "unknown --spacing 'equal'; valid: linear, aperture"),
        (("b", "--sweep", "roundness=0:1"), "no channel or dimension 'roundness'; valid:"),
    ):
        proc = lipstim("continuum", *args, "-o", tmp_path / "x")
        assert proc.returncode == 1
        assert proc.stderr.startswith("lipstim: error: ") and message in proc.stderr
        assert proc.stderr.count("\n") == 1
        assert not (tmp_path / "x").exists()


@pytest.fixture(scope="module")
def round_trip(tmp_path_factory):
    folder = tmp_path_factory.mktemp("render")
    assert lipstim("tracks", "a/b/a", "-o", folder / "x.csv").returncode == 0
    assert lipstim("tracks", "a/b/a", "-o", folder / "x.json").returncode == 0
    # --blinks none: the rendered tracks files are compared byte for byte with lipstim tracks's
    # (tests/stimuli/designs/test_blinks_render.py checks that say and render blink alike)
    runs = {
        "say": ("say", "a/b/a", "-o", folder / "say.mp4", *SMALL),
        "csv": ("render", folder / "x.csv", "-o", folder / "csv.mp4", *SMALL),
        "json": ("render", folder / "x.json", "-o", folder / "json.mp4", *SMALL),
        "phon": (
            "render",
            folder / "x.csv",
            "--phonemes",
            "a/b/a",
            "-o",
            folder / "phon.mp4",
            *SMALL,
        ),  # fmt: skip
    }
    for args in runs.values():
        proc = lipstim(*args, "--blinks", "none")
        assert proc.returncode == 0, proc.stderr
    return folder


def test_render_of_lipstim_tracks_gives_the_frames_of_lipstim_say(round_trip):
    folder = round_trip
    say = decode_luma(folder / "say.mp4")
    assert len(say) == 35
    for name in ("csv", "json", "phon"):
        frames = decode_luma(folder / f"{name}.mp4")
        assert len(frames) == len(say)
        assert all(np.array_equal(a, b) for a, b in zip(frames, say, strict=True)), name
        assert sha(folder / f"{name}.mp4") == sha(folder / "say.mp4")  # same bytes, too
        assert sha(folder / f"{name}.tracks.csv") == sha(folder / "x.csv")
    # with phonemes (the JSON's own, or --phonemes) the TextGrid is say's; a bare CSV's
    # phones tier is one unlabelled interval
    for name in ("json", "phon"):
        assert (folder / f"{name}.TextGrid").read_text() == (folder / "say.TextGrid").read_text()
    bare = (folder / "csv.TextGrid").read_text()
    assert 'text = ""' in bare and "AA1" not in bare
    sidecar = json.loads((folder / "csv.json").read_text())
    assert sidecar["tracks_source"]["sha256"] == sha(folder / "x.csv")
    assert sidecar["tracks_source"]["phonemes"] is None and sidecar["phonemes"] == []
    phon = json.loads((folder / "phon.json").read_text())
    assert [p["symbol"] for p in phon["phonemes"]] == ["sil", "AA1", "B", "AA1", "sil"]
    assert {e["label"] for e in phon["events"]} >= {"closure_onset:B", "release:B"}


def _edit(src, dst, row: int, column: str, value: str):
    lines = src.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[row].split(",")
    cells[header.index(column)] = value
    lines[row] = ",".join(cells)
    dst.write_text("\n".join(lines) + "\n")


def test_render_refuses_bad_tracks_files_with_file_line_column(round_trip, tmp_path):
    src = round_trip / "x.csv"
    cases = []
    for value, message in (
        ("x", "line 4, column 'jaw_deg': 'x' is not a number"),
        ("nan", "line 4, column 'jaw_deg': value is nan; tracks must be finite"),
        ("45", "line 4, column 'jaw_deg': 45.0 is outside jaw_deg's range -2 to 30 deg"),
    ):
        bad = tmp_path / f"bad_{value}.csv"
        _edit(src, bad, 3, "jaw_deg", value)
        cases.append(((bad,), f"{bad}, {message}"))
    renamed = tmp_path / "renamed.csv"
    renamed.write_text(src.read_text().replace("risorius_l", "buccinator", 1))
    cases.append(((renamed,), "column 'buccinator': not a channel lipstim knows; valid: jaw_deg"))
    short = tmp_path / "short.csv"
    short.write_text("\n".join(src.read_text().splitlines()[:11]) + "\n")  # 10 frames
    cases.append(((short, "--phonemes", "a/b/a"), "phonemes run to 1.14 s but the tracks end"))
    cases.append(((src, "--fps", "25"), "is not frame"))
    cases.append(((tmp_path / "none.csv",), "no tracks file"))
    for args, message in cases:
        out = tmp_path / "out.mp4"
        proc = lipstim("render", *args, "-o", out, *SMALL)
        assert proc.returncode == 1, (args, proc.stderr)
        assert proc.stderr.startswith("lipstim: error: ") and message in proc.stderr, proc.stderr
        assert proc.stderr.count("\n") == 1
        assert list(tmp_path.glob("out*")) == [] and list(tmp_path.glob(".out*")) == []


def test_help_of_both_commands_has_examples():
    for cmd in ("continuum", "render"):
        proc = lipstim(cmd, "--help")
        assert proc.returncode == 0 and "examples:" in proc.stdout
    assert "lipstim continuum b d --steps 7" in lipstim("--help").stdout


@pytest.mark.render
def test_render_of_a_partial_tracks_file_says_which_channels_stay_at_rest(tmp_path):
    """A tracks file with 2 of the 14 speech channels renders (the others at rest, as
    documented), and says so: a note on stderr and ``channels_at_rest`` in the sidecar."""
    csv_path = tmp_path / "jaw.csv"
    csv_path.write_text("time,jaw_deg,lip_closure\n0,0,0\n0.1,8,0\n0.2,4,0.5\n")
    out = tmp_path / "jaw.mp4"
    proc = lipstim("render", csv_path, "--fps", "10", "--size", "64x48", "-o", out)
    assert proc.returncode == 0, proc.stderr
    assert "note: 12 of the 14 speech channels are not in" in proc.stderr
    source = json.loads(out.with_suffix(".json").read_text())["tracks_source"]
    assert (
        len(source["channels_at_rest"]) == 12 and "orbicularis_oris" in source["channels_at_rest"]
    )
    quiet = lipstim(
        "render", csv_path, "--fps", "10", "--size", "64x48", "-o", out, "-q", "--force"
    )
    assert quiet.returncode == 0 and quiet.stderr == ""
