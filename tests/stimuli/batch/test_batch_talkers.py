"""Talker as an experimental factor: a design with ``face = [...]`` renders every talker with
the same tracks, its trial lists carry the face, and the validation report is per talker."""

from __future__ import annotations

import csv
import json

import pytest

from conftest import lipstim

DESIGN = """
[experiment]
name = "talkers"

[factors]
face = ["amara", "tom", "leo"]
consonant = ["b", "f", "m"]

[settings]
vowel = "a"
size = [96, 72]
blinks = "none"

[naming]
id = "{face}_{vcv}"

[outputs]
trial_lists = { lists = 1 }
"""


@pytest.mark.render
def test_a_three_talker_by_three_consonant_set(tmp_path):
    design = tmp_path / "talkers.toml"
    design.write_text(DESIGN)
    out = tmp_path / "out"
    proc = lipstim("batch", design, "-o", out, "-q")
    assert proc.returncode == 0, proc.stderr
    with open(out / "conditions.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert sorted((r["face"], r["consonant"]) for r in rows) == sorted(
        (face, c) for face in ("amara", "tom", "leo") for c in "bfm"
    )
    sidecars = {r["id"]: json.loads((out / f"{r['id']}.json").read_text()) for r in rows}
    # One articulation, any talker: the tracks are the same for every face ...
    for c in ("aba", "afa", "ama"):
        tracks = {(out / f"{face}_{c}.tracks.csv").read_text() for face in ("amara", "tom", "leo")}
        assert len(tracks) == 1, c
    # ... and the faces are the talkers, recorded with what made them.
    leo = sidecars["leo_aba"]["model"]["rig"]
    assert leo["talker"]["age"] == 8.0 and leo["talker"]["spec"].startswith("talker:")
    assert leo["scale"] < sidecars["tom_aba"]["model"]["rig"]["scale"]
    # /a/ opens less in mm on the child for the same activation.
    open_a = {face: max(sidecars[f"{face}_aba"]["measures"]["lip_aperture_mm"])
              for face in ("amara", "tom", "leo")}  # fmt: skip
    assert open_a["leo"] < min(open_a["amara"], open_a["tom"])
    proc = lipstim("review", out, "-q")
    assert proc.returncode == 0, proc.stderr
    report = (out / "validation.txt").read_text()
    assert "by talker:" in report
    for face in ("amara", "tom", "leo"):
        assert f"  {face}: 3 pass, 0 with warnings, 0 fail" in report, report[:600]
    # The review page's talker x phoneme grid: a row per talker, a column per consonant.
    from stimuli.encode.frames import read_frame

    grid, meta = read_frame(out / "review" / "talkers.png")
    assert meta["lipstim:talkers"] == "amara,leo,tom" and meta["lipstim:phonemes"] == "B,F,M"
    assert grid.shape[0] > 3 * 72 and grid.shape[1] > 3 * 96
    assert 'src="review/talkers.png"' in (out / "index.html").read_text()
