"""One runner: the same stimulus made by ``lipstim say``, ``lipstim vcv`` and ``lipstim batch``
has one render key and the same bytes, and a folder written by the previous version's set
commands (sidecars with a ``resume`` record, no finished markers) is kept, not rendered again.

The real commands, the real renderer at 64x48 and ffmpeg.  The keys are compared as the
runner computes them; the files byte for byte.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from conftest import lipstim
from stimuli.batch.sets import utterance_spec, vcv_specs
from stimuli.batch.tasks import stimulus_keys
from stimuli.designs.pipeline.stimulus import Settings
from stimuli.designs.sets.vcv_set import plan_vcv_set

pytestmark = [pytest.mark.slow, pytest.mark.render]
VERSIONS = {"lipstim": "test"}
DESIGN = """
[factors]
consonant = ["b"]
[naming]
id = "{vcv}"
[settings]
size = [64, 48]
"""


def test_say_vcv_and_a_design_give_one_spec_and_one_key(tmp_path):
    from stimuli.batch.design import load_design

    s = Settings(size=(64, 48))
    said = utterance_spec("a/b/a", tmp_path / "aba.mp4", s)
    (token,) = vcv_specs(plan_vcv_set("b", "a", tmp_path), s)
    design_file = tmp_path / "d.toml"
    design_file.write_text(DESIGN)
    (row,) = load_design(design_file).stimuli
    keys = [stimulus_keys([spec], VERSIONS)[0][0] for spec in (said, token, row)]
    assert len(set(keys)) == 1 and len(keys[0]) == 64
    assert row.settings == said.settings == token.settings
    other = utterance_spec("a/d/a", tmp_path / "aba.mp4", s)
    assert stimulus_keys([other], VERSIONS)[0][0] != keys[0]


def _files(folder: Path, stem: str) -> dict[str, bytes]:
    return {n: (folder / n).read_bytes() for n in (f"{stem}.mp4", f"{stem}.tracks.csv",
                                                     f"{stem}.TextGrid")}  # fmt: skip


def _sidecar(folder: Path, stem: str) -> dict:
    sidecar = json.loads((folder / f"{stem}.json").read_text())
    sidecar.pop("design", None)
    return sidecar


def _marker(folder: Path, stem: str) -> dict:
    return json.loads((folder / ".lipstim-batch" / "done" / f"{stem}.json").read_text())


def test_say_vcv_and_batch_write_the_same_files_under_the_same_key(tmp_path):
    said, vcv, batch = tmp_path / "say", tmp_path / "vcv", tmp_path / "batch"
    design = tmp_path / "d.toml"
    design.write_text(DESIGN)
    for args in (
        ("say", "a/b/a", "--size", "64x48", "-o", said / "aba.mp4"),
        ("vcv", "--consonants", "b", "--vowels", "a", "--size", "64x48", "-o", vcv),
        ("batch", design, "-o", batch, "--workers", "1"),
    ):
        proc = lipstim(*args, "--quiet")
        assert proc.returncode == 0, proc.stderr
    assert _files(said, "aba") == _files(vcv, "aba") == _files(batch, "aba")
    assert _sidecar(said, "aba") == _sidecar(vcv, "aba") == _sidecar(batch, "aba")
    assert json.loads((vcv / "aba.json").read_text())["design"]["set"] == "vcv"
    keys = {_marker(f, "aba")["hash"] for f in (said, vcv, batch)}
    assert len(keys) == 1
    # a rerun of each keeps the stimulus: nothing is rendered, no file is rewritten
    before = {f: (f / "aba.mp4").stat().st_mtime_ns for f in (said, vcv)}
    proc = lipstim("say", "a/b/a", "--size", "64x48", "-o", said / "aba.mp4")
    assert proc.returncode == 0 and "kept" in proc.stdout, proc.stderr
    proc = lipstim("vcv", "--consonants", "b", "--vowels", "a", "--size", "64x48", "-o", vcv)
    assert proc.returncode == 0 and "rendered 0, kept 1" in proc.stdout, proc.stderr
    assert before == {f: (f / "aba.mp4").stat().st_mtime_ns for f in (said, vcv)}


def _as_previous_version(folder: Path, stems, key_of) -> None:
    """Make ``folder`` what the previous version's ``lipstim vcv`` left: no finished markers,
    each sidecar with its ``resume`` record (the key that version computed, ``key_of(stem)``)."""
    shutil.rmtree(folder / ".lipstim-batch")
    for stem in stems:
        path = folder / f"{stem}.json"
        sidecar = json.loads(path.read_text())
        sidecar["resume"] = {"format": "lipstim-resume/1", "key": key_of(stem), "covers": []}
        path.write_text(json.dumps(sidecar, indent=2, sort_keys=True) + "\n")


def test_a_folder_of_the_previous_version_is_kept_where_its_key_holds(tmp_path):
    from stimuli.batch import legacy

    out = tmp_path / "set"
    args = ("vcv", "--consonants", "b,d", "--vowels", "a", "--size", "64x48", "-o", out)
    assert lipstim(*args, "--quiet").returncode == 0
    s = Settings(size=(64, 48))
    tokens = {t.out.stem: t for t in plan_vcv_set("b,d", "a", out)}

    def old_key(stem):
        t = tokens[stem]
        return legacy.vcv_key(t.text, t.design(), s) if stem == "aba" else "0" * 64

    _as_previous_version(out, tokens, old_key)
    mtimes = {p.name: p.stat().st_mtime_ns for p in out.glob("a?a.mp4")}
    proc = lipstim(*args)
    assert proc.returncode == 0, proc.stderr
    assert "rendered 1, kept 1" in proc.stdout  # ada's recorded key is not its key: rendered
    assert (out / "aba.mp4").stat().st_mtime_ns == mtimes["aba.mp4"]
    assert _marker(out, "aba").get("adopted") == "lipstim-resume/1"
    assert "adopted" not in _marker(out, "ada")
    assert "resume" in json.loads((out / "aba.json").read_text())  # kept as it was
    assert "resume" not in json.loads((out / "ada.json").read_text())  # written again
    # the adopted stimulus now has this version's key: the next run keeps both
    proc = lipstim(*args)
    assert "rendered 0, kept 2" in proc.stdout, proc.stdout


class _Handed(Exception):
    """Raised by the stand-in runner once it has the specs (nothing renders)."""


def test_every_command_hands_its_specs_to_the_one_runner(tmp_path, monkeypatch):
    import ctypes.util

    from coarticulation.blending import make_tracks
    from stimuli.batch import run as batch_run
    from stimuli.batch import runner
    from stimuli.cli.main import main
    from visemes.parse import segments_from_input

    handed = []

    def stand_in(specs, out_dir, **kw):
        handed.append((len(specs), {type(s.recipe).__name__ for s in specs}))
        raise _Handed

    monkeypatch.setattr(runner, "run_specs", stand_in)
    monkeypatch.setattr(batch_run, "run_specs", stand_in)
    tracks = tmp_path / "t.tracks.csv"
    tracks.write_text(make_tracks(segments_from_input("a/b/a"), fps="30").to_csv())
    design = tmp_path / "d.toml"
    design.write_text(DESIGN)
    commands = {
        "say": (["say", "a/b/a", "-o", tmp_path / "s" / "aba.mp4"], (1, {"NoneType"})),
        "demo": (["demo", "-o", tmp_path / "demo"], (3, {"NoneType"})),
        "render": (["render", tracks, "-o", tmp_path / "r" / "x.mp4"], (1, {"TracksFile"})),
        "vcv": (["vcv", "--consonants", "b,d", "--vowels", "a", "-o", tmp_path / "v"],
                (2, {"NoneType"})),
        "continuum": (["continuum", "b", "d", "--steps", "3", "-o", tmp_path / "c"],
                      (3, {"ContinuumStep"})),
        "batch": (["batch", design, "-o", tmp_path / "b"], (1, {"NoneType"})),
    }  # fmt: skip
    if ctypes.util.find_library("espeak-ng") is not None:
        commands["mcgurk"] = (["mcgurk", "--visual", "g", "--audio", "b", "-o", tmp_path / "m"],
                              (1, {"McGurk"}))  # fmt: skip
        commands["say --timing espeak"] = (
            ["say", "a/b/a", "--timing", "espeak", "-o", tmp_path / "e" / "aba.mp4"],
            (1, {"Timed"}),
        )
    for name, (argv, want) in commands.items():
        handed.clear()
        with pytest.raises(_Handed):
            main([str(a) for a in argv])
        assert handed == [want], name
