"""VCV sets: names, repetitions and jitter, resuming through the one runner (with a stand-in
renderer, no OpenGL), validation rules on constructed sidecars."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from stimuli.batch.runner import run_specs
from stimuli.batch.sets import vcv_specs
from stimuli.designs.pipeline.stimulus import Settings
from stimuli.designs.quality.validate import validate_stimulus
from stimuli.designs.sets import vcv_set
from visemes.errors import LipstimError


def test_names_are_stable_and_readable(tmp_path):
    one = vcv_set.plan_vcv_set("b,d,th", "a,i", tmp_path)
    assert [t.out.name for t in one] == [
        "aba.mp4",
        "ada.mp4",
        "atha.mp4",
        "ibi.mp4",
        "idi.mp4",
        "ithi.mp4",
    ]
    assert [t.text for t in one[:3]] == ["a/b/a", "a/d/a", "a/th/a"]
    three = vcv_set.plan_vcv_set(["b"], ["a", "u"], tmp_path, repetitions=3)
    assert [t.out.name for t in three] == [
        "a-b-a_r1.mp4",
        "a-b-a_r2.mp4",
        "a-b-a_r3.mp4",
        "u-b-u_r1.mp4",
        "u-b-u_r2.mp4",
        "u-b-u_r3.mp4",
    ]
    assert [t.copy_of.name if t.copy_of else None for t in three[:3]] == [
        None,
        "a-b-a_r1.mp4",
        "a-b-a_r1.mp4",
    ]


def test_jitter_is_seeded_within_five_percent_and_no_copies(tmp_path):
    a = vcv_set.plan_vcv_set("b,d,g", "a,i,u", tmp_path, repetitions=4, jitter_seed=9)
    b = vcv_set.plan_vcv_set("b,d,g", "a,i,u", tmp_path, repetitions=4, jitter_seed=9)
    c = vcv_set.plan_vcv_set("b,d,g", "a,i,u", tmp_path, repetitions=4, jitter_seed=10)
    factors = [t.rate_factor for t in a]
    assert factors == [t.rate_factor for t in b] != [t.rate_factor for t in c]
    assert all(0.95 <= f <= 1.05 for f in factors) and len(set(factors)) == len(factors)
    assert all(t.copy_of is None for t in a)
    assert min(factors) < 0.98 and max(factors) > 1.02  # the range is used


@pytest.mark.parametrize(
    ("consonants", "vowels", "reps", "message"),
    [
        ("b,x", "a", 1, "'x' .* is not a shorthand phoneme"),
        ("", "a", 1, "no consonants given"),
        ("b,b", "a", 1, "lists one twice"),
        ("b", "a", 0, "--repetitions 0"),
    ],
)
def test_bad_sets_fail_before_rendering(tmp_path, consonants, vowels, reps, message):
    with pytest.raises(LipstimError, match=message):
        vcv_set.plan_vcv_set(consonants, vowels, tmp_path, repetitions=reps)


def fake_render(calls):
    """Writes what render_stimulus writes (video, tracks, TextGrid, sidecar), from the
    settings it is given, so the set logic can be tested without OpenGL."""

    def render(text, out, settings, face=None, progress=None):
        out = Path(out)
        stem = out.with_suffix("")
        calls.append((text, out.name, settings.rate))
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(f"video {text} {settings.rate}".encode())
        stem.with_name(stem.name + ".tracks.csv").write_text("time,jaw_deg\n0.0,0.0\n")
        stem.with_name(stem.name + ".TextGrid").write_text("tg")
        from stimuli.encode.files import sha256

        files = {
            "video": out.name,
            "tracks": stem.name + ".tracks.csv",
            "textgrid": stem.name + ".TextGrid",
        }
        sidecar = {
            "format": "lipstim-stimulus/1",
            "input": text,
            "model": {"speaking_rate": settings.rate},
            "files": files,
            "sha256": {n: sha256(out.parent / n) for n in files.values()},
        }
        stem.with_suffix(".json").write_text(json.dumps(sidecar))
        return sidecar

    return render


def render_set(tmp_path, monkeypatch, tokens, settings, force=False):
    """Run a set's specs through the runner in this process, with the stand-in renderer;
    returns (the renders' (text, name, rate), the names kept, the sidecar paths)."""
    calls = []
    monkeypatch.setattr("stimuli.designs.pipeline.stimulus.render_stimulus", fake_render(calls))
    monkeypatch.setattr("stimuli.face.loader.load_face", lambda name: None)
    run = run_specs(vcv_specs(tokens, settings), tmp_path, workers=1, force=force)
    run.raise_failed()
    kept = [o["id"] + ".mp4" for o in run.outcomes if o["status"] == "skipped"]
    return calls, kept, [t.out.with_suffix(".json") for t in tokens]


def test_repetitions_are_copies_under_their_own_names(tmp_path, monkeypatch):
    tokens = vcv_set.plan_vcv_set("b", "a", tmp_path, repetitions=2)
    calls, _, paths = render_set(tmp_path, monkeypatch, tokens, Settings())
    assert [c[0] for c in calls] == ["a/b/a"]  # rendered once
    r1, r2 = (json.loads(p.read_text()) for p in paths)
    assert (tmp_path / "a-b-a_r2.mp4").read_bytes() == (tmp_path / "a-b-a_r1.mp4").read_bytes()
    assert r2["files"] == {
        "video": "a-b-a_r2.mp4",
        "tracks": "a-b-a_r2.tracks.csv",
        "textgrid": "a-b-a_r2.TextGrid",
    }
    assert set(r2["sha256"]) == set(r2["files"].values())
    assert list(r2["sha256"].values()) == list(r1["sha256"].values())
    assert r2["design"]["copy_of"] == "a-b-a_r1.mp4" and r2["design"]["repetition"] == 2
    assert r1["design"] == {
        "set": "vcv",
        "token": "aba",
        "consonant": "b",
        "vowel": "a",
        "repetition": 1,
        "repetitions": 2,
    }


def test_jittered_repetitions_render_at_their_recorded_rates(tmp_path, monkeypatch):
    tokens = vcv_set.plan_vcv_set("b", "a", tmp_path, repetitions=3, jitter_seed=4)
    calls, _, paths = render_set(tmp_path, monkeypatch, tokens, Settings(rate=1.2))
    assert len(calls) == 3
    for (_, _, rate), p in zip(calls, paths, strict=True):
        design = json.loads(p.read_text())["design"]
        assert design["jitter"]["seed"] == 4
        assert rate == pytest.approx(1.2 * design["jitter"]["rate_factor"], abs=1e-6)
        assert abs(rate / 1.2 - 1) <= 0.05


# -- resuming ------------------------------------------------------------------------------


def _stamp(folder):
    return {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in sorted(folder.iterdir())
            if p.is_file()}  # fmt: skip


def _resume_run(tmp_path, monkeypatch, settings, force=False, repetitions=2):
    tokens = vcv_set.plan_vcv_set("b,d", "a", tmp_path, repetitions=repetitions)
    calls, kept, _ = render_set(tmp_path, monkeypatch, tokens, settings, force)
    return [c[1] for c in calls], kept


def test_a_rerun_keeps_finished_tokens_untouched(tmp_path, monkeypatch):
    first, _ = _resume_run(tmp_path, monkeypatch, Settings())
    assert first == ["a-b-a_r1.mp4", "a-d-a_r1.mp4"]  # the r2s are copies
    before = _stamp(tmp_path)
    again, kept = _resume_run(tmp_path, monkeypatch, Settings())
    assert again == [] and kept == ["a-b-a_r1.mp4", "a-b-a_r2.mp4", "a-d-a_r1.mp4", "a-d-a_r2.mp4"]
    assert _stamp(tmp_path) == before  # nothing rewritten: same mtime_ns and bytes
    marker = json.loads((tmp_path / ".lipstim-batch" / "done" / "a-b-a_r2.json").read_text())
    assert len(marker["hash"]) == 64 and "a-b-a_r2.mp4" in marker["files"]


def test_a_rerun_with_more_repetitions_relabels_without_rendering(tmp_path, monkeypatch):
    _resume_run(tmp_path, monkeypatch, Settings())
    calls, kept = _resume_run(tmp_path, monkeypatch, Settings(), repetitions=3)
    assert calls == [] and len(kept) == 4  # the r3s are copies of the kept r1s
    design = json.loads((tmp_path / "a-b-a_r1.json").read_text())["design"]
    assert design["repetitions"] == 3 and (tmp_path / "a-d-a_r3.mp4").is_file()


def test_a_changed_setting_a_changed_file_or_force_renders_again(tmp_path, monkeypatch):
    _resume_run(tmp_path, monkeypatch, Settings())
    calls, kept = _resume_run(tmp_path, monkeypatch, Settings(crf=20))
    assert calls == ["a-b-a_r1.mp4", "a-d-a_r1.mp4"] and kept == []
    (tmp_path / "a-d-a_r1.TextGrid").write_text("edited")  # its checksum no longer matches
    calls, kept = _resume_run(tmp_path, monkeypatch, Settings(crf=20))
    assert calls == ["a-d-a_r1.mp4"] and kept == ["a-b-a_r1.mp4", "a-b-a_r2.mp4", "a-d-a_r2.mp4"]
    (tmp_path / "a-b-a_r1.json").unlink()  # as if the run stopped before its sidecar
    calls, _ = _resume_run(tmp_path, monkeypatch, Settings(crf=20))
    assert calls == ["a-b-a_r1.mp4"]
    calls, kept = _resume_run(tmp_path, monkeypatch, Settings(crf=20), force=True)
    assert calls == ["a-b-a_r1.mp4", "a-d-a_r1.mp4"] and kept == []


def test_the_render_key_covers_software_settings_and_face_but_not_the_set_record(tmp_path):
    from dataclasses import replace

    from stimuli.batch.key import render_key

    (spec,) = vcv_specs(vcv_set.plan_vcv_set("b", "a", tmp_path), Settings())
    digests = {"face": "f", "audio": None}
    base = render_key(spec, digests, {"lipstim": "0.1"})
    assert base == render_key(spec, digests, {"lipstim": "0.1"})
    assert base != render_key(spec, digests, {"lipstim": "0.2"})
    assert base != render_key(spec, {**digests, "face": "g"}, {"lipstim": "0.1"})
    assert base != render_key(spec, {**digests, "face_files": {"m.obj": "h"}}, {"lipstim": "0.1"})
    faster = replace(spec, settings=Settings(rate=1.01))
    assert base != render_key(faster, digests, {"lipstim": "0.1"})
    relabelled = replace(spec, annotation={"design": {"set": "other"}})
    assert base == render_key(relabelled, digests, {"lipstim": "0.1"})


# -- validation rules on constructed sidecars ----------------------------------------------


def sidecar(tmp_path, name, phonemes, aperture, tracks=None):
    fps = 10
    n = len(aperture)
    files = {"video": f"{name}.mp4"}
    (tmp_path / f"{name}.mp4").write_bytes(b"v")
    if tracks is not None:
        rows = "\n".join(f"{k / fps!r},{v!r}" for k, v in enumerate(tracks))
        (tmp_path / f"{name}.tracks.csv").write_text("time,lip_closure\n" + rows + "\n")
        files["tracks"] = f"{name}.tracks.csv"
    from stimuli.encode.files import sha256

    sc = {
        "format": "lipstim-stimulus/1",
        "input": name,
        "fps": f"{fps}/1",
        "frame_count": n,
        "duration_s": n / fps,
        "phonemes": [{"symbol": s, "start": a, "end": b} for s, a, b in phonemes],
        "files": files,
        "sha256": {f: sha256(tmp_path / f) for f in files.values()},
    }
    if aperture is not None and tracks is None:
        sc["measures"] = {"lip_aperture_mm": aperture}
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(sc))
    return path


ABA = [("sil", 0, 0.2), ("AA1", 0.2, 0.5), ("B", 0.5, 0.7), ("AA1", 0.7, 1.0)]


def checks_by_rule(record):
    return {(c["rule"], c.get("phoneme")): c for c in record["checks"]}


def test_a_bilabial_that_never_closes_fails(tmp_path):
    #            sil   sil  AA1          B          AA1
    aperture = [0, 0, 5, 12, 9, 2.0, 1.5, 6, 12, 7]
    rec = validate_stimulus(sidecar(tmp_path, "aba", ABA, aperture))
    c = checks_by_rule(rec)[("bilabial_closure", "B")]
    assert c["value"] == 1.5 and c["frames"] == [5, 6] and c["passed"] is False
    assert rec["status"] == "fail"


def test_an_open_vowel_that_barely_opens_fails_and_a_good_token_passes(tmp_path):
    bad = validate_stimulus(sidecar(tmp_path, "small", ABA, [0, 0, 3, 6, 5, 0, 0, 4, 7, 2]))
    vowels = [c for c in bad["checks"] if c["rule"] == "open_vowel"]
    assert [c["value"] for c in vowels] == [6.0, 7.0] and not any(c["passed"] for c in vowels)
    good = validate_stimulus(sidecar(tmp_path, "good", ABA, [0, 0, 5, 12, 9, 0, 0.2, 9, 12, 7]))
    assert good["status"] == "pass"


def test_lips_closing_on_d_is_a_warning(tmp_path):
    ada = [("sil", 0, 0.2), ("AA1", 0.2, 0.5), ("D", 0.5, 0.7), ("AA1", 0.7, 1.0)]
    rec = validate_stimulus(sidecar(tmp_path, "ada", ada, [0, 0, 5, 12, 9, 0, 0, 9, 12, 7]))
    assert checks_by_rule(rec)[("no_closure_on_lingual", "D")]["passed"] is False
    assert rec["status"] == "warning"


def test_without_measures_closure_comes_from_the_tracks(tmp_path):
    rec = validate_stimulus(
        sidecar(tmp_path, "aba", ABA, [0] * 10, tracks=[0, 0, 0, 0, 0.5, 1, 1, 0.5, 0, 0])
    )
    c = checks_by_rule(rec)[("bilabial_closure", "B")]
    assert c["source"] == "tracks.lip_closure" and c["passed"] is True
    assert checks_by_rule(rec)[("open_vowel", "AA1")]["passed"] is None  # not checked


def test_a_changed_file_fails_its_checksum(tmp_path):
    path = sidecar(tmp_path, "aba", ABA, [0, 0, 5, 12, 9, 0, 0, 9, 12, 7])
    (tmp_path / "aba.mp4").write_bytes(b"changed")
    rec = validate_stimulus(path)
    assert checks_by_rule(rec)[("sha256:aba.mp4", None)]["passed"] is False
    assert rec["status"] == "fail"


# -- the rules table ------------------------------------------------------------------------


def _rules(tmp_path, text):
    path = tmp_path / "rules.toml"
    path.write_text(text + "\n[tracks_fallback]\nclosure_at_least = 0.99\n")
    from stimuli.designs.quality.validate_rules import load_rules

    return load_rules(path)


def test_the_shipped_rules_have_the_new_facts():
    from stimuli.designs.quality.validate_rules import load_rules

    rules = load_rules()
    by_name = {r.name: r for r in rules.rules}
    lab = by_name["labiodental_contact"].conditions[0]
    assert (lab.measure, lab.statistic, lab.bound, lab.value) == ("lip_to_incisor_mm", "min",
                                                                   "at_most", 1.0)  # fmt: skip
    tongue = by_name["dental_tongue"].conditions[0]
    assert (tongue.measure, tongue.statistic, tongue.bound, tongue.value) == (
        "tongue_tip_mm", "max", "at_least", 0.0)  # fmt: skip
    protrusion, width = by_name["rounding"].conditions
    assert by_name["rounding"].phonemes == ("UW", "UH", "OW", "W")
    assert (protrusion.measure, protrusion.bound) == ("lip_protrusion_mm", "at_least")
    assert (width.measure, width.reference, width.bound) == ("lip_width_mm", "neighbour_vowel",
                                                             "at_most")  # fmt: skip
    assert width.limit(52.0) == 52.0 - width.value
    (jaw,) = rules.tracks_rules
    assert (jaw.name, jaw.measure, jaw.channel, jaw.severity) == (
        "jaw_follows_tracks", "jaw_deg", "jaw_deg", "fail")  # fmt: skip
    assert all(r.message for r in rules.rules)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            '[rules.x]\nphonemes = ["F"]\nstatistic = "min"\nat_most_mm = 1\nseverty = "fail"',
            "key 'rules.x.severty': unknown key; valid: places",
        ),
        (
            '[rules.x]\nphonemes = ["F"]\nmeasure = "lip_gap"\nstatistic = "min"\nat_most_mm = 1',
            "key 'rules.x.measure': must be one of lip_aperture_mm, lip_width_mm",
        ),
        (
            '[rules.x]\nphonemes = ["F"]\nmeasure = "jaw_deg"\nstatistic = "max"\nat_most_mm = 1',
            "key 'rules.x.at_most_mm': unknown key; valid: places, kinds, heights, phonemes, "
            "severity, message, require, measure, statistic, reference, at_most_deg, at_least_deg",
        ),
        (
            '[rules.x]\nphonemes = ["F"]\nmeasure = "jaw_deg"\nstatistic = "max"',
            "key 'rules.x': needs exactly one of at_most_deg, at_least_deg, below_reference_deg",
        ),
        (
            '[rules.x]\nphonemes = ["W"]\nmeasure = "lip_width_mm"\nstatistic = "min"\n'
            "below_reference_mm = 1",
            "key 'rules.x.reference': must be one of rest, neighbour_vowel",
        ),
        (
            '[rules.x]\nphonemes = ["W"]\n[[rules.x.require]]\nstatistic = "median"\nat_most_mm = 1',
            'key \'rules.x.require[0].statistic\': must be "min" or "max"',
        ),
        ('[rules.x]\nphonemes = ["W"]', "key 'rules.x': states no condition"),
        (
            '[tracks_rules.j]\nmeasure = "jaw_deg"\nchannel = "jaw_deg"',
            "key 'tracks_rules.j.tolerance': missing",
        ),
        (
            '[tracks_rules.j]\nmeasure = "jaw_deg"\nchannel = "jaw_deg"\ntolerance = 1\nlimit = 2',
            "key 'tracks_rules.j.limit': unknown key; valid: measure, channel, tolerance",
        ),
        ("[checks]\nx = 1", "key 'checks': unknown key; valid: rules, tracks_rules"),
    ],
)
def test_a_bad_rules_table_is_a_one_line_error_naming_file_and_key(tmp_path, text, message):
    with pytest.raises(LipstimError, match=re.escape(message)) as err:
        _rules(tmp_path, text)
    assert "rules.toml" in str(err.value) and "\n" not in str(err.value)


def test_a_rounded_vowel_is_compared_with_its_unrounded_neighbour_or_rest(tmp_path):
    # Widths measured by hand-made values: W (frames 5-6) must be 1 mm narrower than the
    # nearest unrounded vowel's midpoint frame; UW beside only rounded sounds uses rest.
    rules = _rules(
        tmp_path,
        '[rules.round]\nphonemes = ["W", "UW"]\nmeasure = "lip_width_mm"\n'
        'statistic = "min"\nreference = "neighbour_vowel"\nbelow_reference_mm = 1.0',
    )
    from stimuli.designs.quality import validate

    segs = [{"symbol": s, "start": a, "end": b} for s, a, b in
            [("sil", 0, 0.2), ("AA1", 0.2, 0.5), ("W", 0.5, 0.7), ("IY1", 0.7, 1.0)]]  # fmt: skip
    width = np.array([52, 52, 53, 54, 53, 49, 50, 60, 62, 61], dtype=float)

    class Posed:
        face, rest = "hand", {"lip_width_mm": 52.0}
        values, unavailable = {"lip_width_mm": width}, {}

    from fractions import Fraction

    from visemes.inventory import load_inventory

    cond, rule = rules.rules[0].conditions[0], rules.rules[0]
    value, ref = validate._reference(cond, rule, 2, segs, width, Posed, load_inventory(),
                                     Fraction(10), 10)  # fmt: skip
    # AA1 0.2-0.5 s: frames 2-4, midpoint 0.35 s -> frame 3 (54); IY1: frames 7-9 -> frame 8
    # (62); the stricter (narrower) one is AA1's.
    assert (value, ref["what"]) == (54.0, "AA1 at frame 3 (its midpoint)")
    alone = [segs[0], {"symbol": "UW1", "start": 0.2, "end": 1.0}]
    value, ref = validate._reference(cond, rule, 1, alone, width, Posed, load_inventory(),
                                     Fraction(10), 10)  # fmt: skip
    assert (value, ref["what"]) == (52.0, "rest pose")
