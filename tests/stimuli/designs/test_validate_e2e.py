"""The per-set validation report on real renders (``lipstim vcv``, ``render``, ``review``):
measures of the posed face at every frame, the articulatory rules (labiodental contact, the
tongue tip on /θ/, rounding, the jaw following the tracks), their flags on broken stimuli,
and resuming a set."""

from __future__ import annotations

import csv
import json
import shutil
from dataclasses import replace

import numpy as np
import pytest

from conftest import lipstim

pytestmark = pytest.mark.slow
SIZE = "64x48"
TOKEN_SUFFIXES = (".mp4", ".json", ".tracks.csv", ".TextGrid")


@pytest.fixture(scope="module")
def vcv(tmp_path_factory):
    out = tmp_path_factory.mktemp("valid") / "set"
    proc = lipstim("vcv", "--consonants", "f,th,w", "--vowels", "a", "--size", SIZE, "-o", out)
    assert proc.returncode == 0, proc.stderr
    assert "3 pass, 0 with warnings, 0 fail" in proc.stdout
    return out


@pytest.fixture(scope="module")
def broken(vcv, tmp_path_factory):
    """/afa/ with its labiodental channel zeroed and /awa/ with no lip muscles at all,
    rendered from edited tracks, then reviewed."""
    out = tmp_path_factory.mktemp("broken")
    edits = {"afa": ("labiodental",), "awa": ("orbicularis_oris",)}
    for name, zeroed in edits.items():
        rows = list(csv.reader(open(vcv / f"{name}.tracks.csv", newline="")))
        cols = [rows[0].index(c) for c in zeroed]
        for r in rows[1:]:
            for j in cols:
                r[j] = "0.0"
        edited = out / f"{name}-edited.csv"
        with open(edited, "w", newline="") as f:
            csv.writer(f, lineterminator="\n").writerows(rows)
        proc = lipstim(
            "render", edited, "-o", out / "set" / f"{name}.mp4", "--phonemes",
            vcv / f"{name}.json", "--size", SIZE, "-q",
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
    proc = lipstim("review", out / "set")
    return out / "set", proc


def records(folder):
    report = json.loads((folder / "validation.json").read_text())
    return report, {s["stimulus"]: s for s in report["stimuli"]}


def check(record, rule, measure=None):
    found = [
        c
        for c in record["checks"]
        if c["rule"] == rule and (measure is None or c.get("measure") == measure)
    ]
    assert len(found) == 1, (rule, measure, found)
    return found[0]


def midpoint_frame(seg, fps=30):
    """The frame inside the segment nearest its midpoint (the earlier on a tie)."""
    inside = [n for n in range(1000) if seg["start"] <= n / fps + 1e-9 < seg["end"]]
    mid = (seg["start"] + seg["end"]) / 2
    return min(inside, key=lambda n: (abs(n / fps - mid), n))


def read_measures(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_the_set_passes_the_articulatory_rules(vcv):
    report, by = records(vcv)
    assert report["summary"] == {"stimuli": 3, "pass": 3, "warning": 0, "fail": 0}
    lab = check(by["afa.mp4"], "labiodental_contact")
    assert lab["phoneme"] == "F" and lab["passed"] and lab["value"] <= 1.0
    tongue = check(by["atha.mp4"], "dental_tongue")
    assert tongue["phoneme"] == "TH" and tongue["passed"] and tongue["value"] >= 0.0
    protrusion = check(by["awa.mp4"], "rounding", "lip_protrusion_mm")
    width = check(by["awa.mp4"], "rounding", "lip_width_mm")
    assert protrusion["passed"] and width["passed"] and protrusion["phoneme"] == "W"
    # The width's reference: the narrower of the two AA1s around the W, each at the frame
    # nearest its midpoint; the W must be 2 mm narrower still.
    rows = read_measures(vcv / "review/awa.measures.csv")
    phonemes = json.loads((vcv / "awa.json").read_text())["phonemes"]
    assert [p["symbol"] for p in phonemes] == ["sil", "AA1", "W", "AA1", "sil"]
    mids = [midpoint_frame(p) for p in (phonemes[1], phonemes[3])]
    ref = min(mids, key=lambda n: float(rows[n]["lip_width_mm"]))
    assert width["reference"]["what"] == f"AA1 at frame {ref} (its midpoint)"
    assert width["threshold"] == pytest.approx(float(rows[ref]["lip_width_mm"]) - 2.0, abs=1e-4)
    w_frames = range(width["frames"][0], width["frames"][1] + 1)
    # (the report gives values to 4 decimals)
    narrowest = min(float(rows[n]["lip_width_mm"]) for n in w_frames)
    assert width["value"] == pytest.approx(narrowest, abs=5e-5)
    for record in by.values():
        jaw = check(record, "jaw_follows_tracks")
        assert jaw["passed"] and jaw["value"] <= 1e-6
        assert check(record, "measures_match_sidecar")["passed"]
    assert 'href="review/afa.measures.csv"' in (vcv / "index.html").read_text()
    text = (vcv / "validation.txt").read_text()
    assert "flags:" not in text
    for rule in ("labiodental_contact", "dental_tongue", "rounding", "jaw_follows_tracks"):
        assert f"ok    {rule}" in text


def test_measures_equal_the_face_measured_independently(vcv):
    from coarticulation.tracks import Tracks
    from stimuli.face import measures as m
    from stimuli.face.loader import load_face

    face = load_face()
    sidecar = json.loads((vcv / "afa.json").read_text())
    tracks = Tracks.from_csv(vcv / "afa.tracks.csv")
    rows = read_measures(vcv / "review/afa.measures.csv")
    assert len(rows) == sidecar["frame_count"] == tracks.n_frames
    f_seg = next(p for p in sidecar["phonemes"] if p["symbol"] == "F")
    contact = round(f_seg["start"] * 30) + 1  # a frame inside /f/
    for n in (0, 12, contact):
        posed = face.pose(tracks.frame(n))
        row = rows[n]
        assert int(row["frame"]) == n and float(row["time_s"]) == pytest.approx(n / 30, abs=1e-6)
        for name in ("lip_aperture_mm", "lip_width_mm", "lip_protrusion_mm", "jaw_deg",
                     "incisor_gap_mm", "lip_to_incisor_mm", "tongue_tip_mm"):  # fmt: skip
            assert float(row[name]) == pytest.approx(getattr(m, name)(face, posed), abs=1e-6)
        # ... and the aperture the renderer recorded while drawing that frame.
        assert float(row["lip_aperture_mm"]) == pytest.approx(
            sidecar["measures"]["lip_aperture_mm"][n], abs=1e-4
        )
        assert float(row["jaw_deg"]) == pytest.approx(tracks.frame(n)["jaw_deg"], abs=1e-6)
    assert rows[contact]["phoneme"] == "F"
    # The rule's value is the smallest lip-to-incisor distance over the /f/ frames.
    inside = [r for r in rows if f_seg["start"] <= float(r["time_s"]) + 1e-9 < f_seg["end"]]
    lab = check(records(vcv)[1]["afa.mp4"], "labiodental_contact")
    assert lab["value"] == pytest.approx(min(float(r["lip_to_incisor_mm"]) for r in inside), 1e-4)
    assert lab["frames"] == [int(inside[0]["frame"]), int(inside[-1]["frame"])]


def test_each_phoneme_has_its_targets_measured_against_the_tracks(vcv):
    from coarticulation.tracks import Tracks

    record = records(vcv)[1]["afa.mp4"]
    tracks = Tracks.from_csv(vcv / "afa.tracks.csv")
    phonemes = json.loads((vcv / "afa.json").read_text())["phonemes"]
    assert [t["phoneme"] for t in record["targets"]] == [
        p["symbol"] for p in phonemes if p["symbol"] != "sil"
    ]
    for t in record["targets"]:
        # the frame nearest the midpoint (e.g. F 0.52-0.64 s: 0.58 s -> frame 17)
        assert t["frame"] == midpoint_frame(t)
        frame = tracks.frame(t["frame"])
        assert t["jaw_deg"]["tracks"] == pytest.approx(frame["jaw_deg"], abs=1e-4)
        assert t["jaw_deg"]["measured"] == pytest.approx(frame["jaw_deg"], abs=1e-4)
        assert t["tracks"]["labiodental"] == pytest.approx(frame["labiodental"], abs=1e-4)
    f_target = next(t for t in record["targets"] if t["phoneme"] == "F")
    assert (f_target["start"], f_target["end"], f_target["frame"]) == (0.52, 0.64, 17)
    assert f_target["tracks"]["labiodental"] == 1.0  # the target after coarticulation
    assert f_target["measured"]["lip_to_incisor_mm"] <= 1.0


def test_zeroed_labiodental_and_rounding_are_flagged(broken):
    folder, proc = broken
    assert proc.returncode == 1
    assert proc.stderr.strip() == (
        f"lipstim: error: 1 stimuli fail validation; see {folder / 'validation.txt'}"
    )
    report, by = records(folder)
    assert report["summary"] == {"stimuli": 2, "pass": 0, "warning": 1, "fail": 1}
    afa, awa = by["afa.mp4"], by["awa.mp4"]
    lab = check(afa, "labiodental_contact")
    assert lab["passed"] is False and lab["value"] > 1.0 and afa["status"] == "fail"
    failed = {c["rule"] for r in (afa, awa) for c in r["checks"] if c["passed"] is False}
    assert failed == {"labiodental_contact", "rounding"}  # nothing else
    protrusion = check(awa, "rounding", "lip_protrusion_mm")
    assert protrusion["passed"] is False and protrusion["value"] < 0.1
    width = check(awa, "rounding", "lip_width_mm")
    assert width["passed"] is False and width["value"] > width["threshold"]
    assert awa["status"] == "warning"  # rounding is a warning
    text = (folder / "validation.txt").read_text()
    flags = text.split("flags:\n")[1].split("\n\n")[0].splitlines()
    assert flags[0] == (
        "  FAIL    afa.mp4 /F/ at 0.520 s: labiodental_contact: the lower lip does not reach "
        "the upper incisors: this /f v/ will not look labiodental"
    )
    assert flags[1].startswith("  WARNING awa.mp4 /W/ at 0.520 s: rounding: the lips are not")


def _half_jaw(face):
    """The face with lower teeth that turn by half the jaw angle (a rig that cannot open)."""
    from stimuli.muscles import Jaw

    jaw = face.jaws["teeth_lower"]
    return replace(
        face, jaws={**face.jaws, "teeth_lower": Jaw(jaw.pivot, jaw.axis, jaw.weights * 0.5)}
    )


def test_a_rig_that_cannot_follow_the_jaw_fails_jaw_follows_tracks(vcv):
    from coarticulation.tracks import Tracks
    from stimuli.designs.quality.validate import validate_stimulus
    from stimuli.face.loader import load_face

    record = validate_stimulus(vcv / "afa.json", face=_half_jaw(load_face()))
    jaw = check(record, "jaw_follows_tracks")
    track = Tracks.from_csv(vcv / "afa.tracks.csv").channel("jaw_deg")
    # the teeth turn by half: the error is half the track's largest opening, at that frame
    assert jaw["value"] == pytest.approx(track.max() / 2, abs=1e-4)
    assert jaw["frame"] == int(np.argmax(track)) and jaw["passed"] is False
    assert record["status"] == "fail"
    assert {c["rule"] for c in record["checks"] if c["passed"] is False} == {"jaw_follows_tracks"}


def test_continuum_steps_downgrade_segment_rules_but_not_the_rig_check(broken, tmp_path):
    from stimuli.designs.quality.validate import validate_stimulus
    from stimuli.face.loader import load_face

    folder, _ = broken
    for suffix in TOKEN_SUFFIXES:
        shutil.copy2(folder / f"afa{suffix}", tmp_path / f"afa{suffix}")
    sidecar = json.loads((tmp_path / "afa.json").read_text())
    sidecar["continuum"] = {"pure_token": False}
    (tmp_path / "afa.json").write_text(json.dumps(sidecar))
    record = validate_stimulus(tmp_path / "afa.json", face=_half_jaw(load_face()))
    assert record["articulatory_rules"] == "informational"
    lab = check(record, "labiodental_contact")
    assert lab["passed"] is False and lab["severity"] == "warning"
    jaw = check(record, "jaw_follows_tracks")
    assert jaw["passed"] is False and jaw["severity"] == "fail"
    assert record["status"] == "fail"


def _stamp(folder):
    return {
        p.name: (p.stat().st_mtime_ns, p.read_bytes())
        for p in sorted(folder.iterdir())
        for stem in ("afa", "atha", "awa")
        if p.name in [stem + suffix for suffix in TOKEN_SUFFIXES]
    }


def test_a_rerun_renders_nothing_and_force_renders_everything(vcv, tmp_path):
    folder = tmp_path / "set"
    shutil.copytree(vcv, folder)  # keeps mtimes
    before = _stamp(folder)
    assert len(before) == 12
    args = ("vcv", "--consonants", "f,th,w", "--vowels", "a", "--size", SIZE, "-o", folder)
    proc = lipstim(*args)
    assert proc.returncode == 0, proc.stderr
    assert "rendered 0, kept 3 already rendered" in proc.stdout
    assert _stamp(folder) == before  # untouched: same mtime_ns and bytes
    # An interrupted run: one token's video never made it.  Only that token renders.
    (folder / "atha.mp4").unlink()
    proc = lipstim(*args)
    assert "rendered 1, kept 2" in proc.stdout
    after = _stamp(folder)
    assert after["atha.mp4"][1] == before["atha.mp4"][1]  # the same bytes again
    assert after["atha.mp4"][0] != before["atha.mp4"][0]
    assert {k: v for k, v in after.items() if not k.startswith("atha")} == {
        k: v for k, v in before.items() if not k.startswith("atha")
    }
    proc = lipstim(*args, "--force")
    assert proc.returncode == 0 and "kept" not in proc.stdout  # every token rendered again ...
    assert _stamp(folder) == after  # ... to the same bytes, so no file is rewritten
