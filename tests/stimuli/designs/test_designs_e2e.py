"""``lipstim vcv``, ``degrade`` and ``review`` through the real command, renderer and encoder,
checked by probing the files, parsing the lists and pages, and measuring the images."""

from __future__ import annotations

import csv
import json
import shutil
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, lipstim, probe, run_python

pytestmark = pytest.mark.slow
CHROMIUM = "/usr/bin/chromium"


@pytest.fixture(scope="module")
def vcv(tmp_path_factory):
    out = tmp_path_factory.mktemp("vcv") / "set"
    proc = lipstim(
        "vcv",
        "--consonants",
        "b,d",
        "--vowels",
        "a",
        "--size",
        "160x120",
        "--lists",
        "2",
        "-o",
        out,
    )
    assert proc.returncode == 0, proc.stderr
    assert "2 pass, 0 with warnings, 0 fail" in proc.stdout
    return out


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


class Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.videos, self.links, self.images = [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "video":
            self.videos.append(a)
        elif tag == "a" and not a.get("href", "#").startswith("#"):
            self.links.append(a["href"])
        elif tag == "img":
            self.images.append(a["src"])


def test_the_set_folder_holds_what_the_docs_list(vcv):
    names = sorted(p.relative_to(vcv).as_posix() for p in vcv.rglob("*") if p.is_file())
    stimuli = [
        f"{s}{ext}" for s in ("aba", "ada") for ext in (".mp4", ".json", ".tracks.csv", ".TextGrid")
    ]
    review = [f"review/{s}.{k}.png" for s in ("aba", "ada") for k in ("contact", "tracks")]
    review += [f"review/{s}.measures.csv" for s in ("aba", "ada")]
    lists = ["lists/list_01.csv", "lists/list_01.json", "lists/list_02.csv", "lists/list_02.json"]
    expected = (
        stimuli
        + review
        + lists
        + [
            "conditions.csv",
            "index.html",
            "lists/lists.json",
            "stimuli.csv",
            "timeline.json",
            "validation.json",
            "validation.txt",
        ]
        # the runner's lock and finished markers
        + [".lipstim-batch/lock", ".lipstim-batch/done/aba.json", ".lipstim-batch/done/ada.json"]
    )
    assert names == sorted(expected)
    assert not [p for p in vcv.rglob(".*.partial*")]  # no partial files left behind


def test_videos_are_what_their_sidecars_and_lists_say(vcv):
    rows = read_csv(vcv / "conditions.csv")
    assert [(r["stimulus"], r["consonant"], r["vowel"]) for r in rows] == [
        ("aba.mp4", "b", "a"),
        ("ada.mp4", "d", "a"),
    ]
    for r in rows:
        info = probe(vcv / r["stimulus"])
        sidecar = json.loads((vcv / r["stimulus"]).with_suffix(".json").read_text())
        assert info["decoded_frames"] == int(r["frame_count"]) == sidecar["frame_count"]
        assert (info["width"], info["height"]) == (160, 120)
        assert float(r["duration_s"]) == sidecar["duration_s"]
        assert sidecar["design"]["consonant"] == r["consonant"]
    timeline = json.loads((vcv / "timeline.json").read_text())
    assert [t["stimulus"] for t in timeline["timeline"]] == [["aba.mp4"], ["ada.mp4"]]
    assert timeline["preload"]["video"] == ["aba.mp4", "ada.mp4"]
    assert timeline["timeline"][0]["choices"] == ["b", "d"]
    for k in (1, 2):
        lst = read_csv(vcv / "lists" / f"list_0{k}.csv")
        assert all((vcv / r["stimulus"]).is_file() for r in lst)
    firsts = {read_csv(vcv / "lists" / f"list_0{k}.csv")[0]["stimulus"] for k in (1, 2)}
    assert firsts == {"aba.mp4", "ada.mp4"}  # each stimulus first once


def test_validation_agrees_with_the_measured_apertures(vcv):
    report = json.loads((vcv / "validation.json").read_text())
    assert report["summary"] == {"stimuli": 2, "pass": 2, "warning": 0, "fail": 0}
    aba = next(s for s in report["stimuli"] if s["stimulus"] == "aba.mp4")
    sidecar = json.loads((vcv / "aba.json").read_text())
    b = next(p for p in sidecar["phonemes"] if p["symbol"] == "B")
    aperture = np.array(sidecar["measures"]["lip_aperture_mm"])
    t = np.arange(len(aperture)) / 30
    inside = (t >= b["start"]) & (t < b["end"])
    closure = next(c for c in aba["checks"] if c["rule"] == "bilabial_closure")
    assert closure["value"] == pytest.approx(aperture[inside].min(), abs=1e-4)
    assert closure["value"] <= 0.5 and closure["passed"]
    text = (vcv / "validation.txt").read_text()
    assert text.startswith("lipstim validation: 2 stimuli: 2 pass")
    assert "bilabial_closure" in text and "open_vowel" in text


def test_contact_sheet_shows_the_mouth_open_on_the_vowel_and_shut_on_b(vcv):
    from PIL import Image

    sheet = Image.open(vcv / "review/aba.contact.png")
    assert sheet.text["lipstim:phonemes"] == "sil,AA1,B,AA1,sil"
    frames = [int(n) for n in sheet.text["lipstim:key_frames"].split(",")]
    sidecar = json.loads((vcv / "aba.json").read_text())
    aperture = sidecar["measures"]["lip_aperture_mm"]
    assert aperture[frames[1]] > 8 and aperture[frames[2]] <= 0.5
    img = np.asarray(sheet.convert("RGB")).astype(int)
    tiles = []
    for i in range(5):  # tiles are 160 px wide with 4 px gaps, below the title
        x = 4 + i * 164
        tiles.append(img[24 : 24 + 120, x : x + 160])
    # Dark pixels that are not dark at rest (tile 0, silence: hair, brows and nostrils are
    # dark there too).  At 160x120 the whole head is framed, so the open mouth is a few
    # dozen; on /b/ there are none.
    rest_dark = tiles[0].sum(axis=2) < 90
    dark = [((t.sum(axis=2) < 90) & ~rest_dark).sum() for t in tiles]
    assert dark[2] <= 2 and dark[1] >= 20 and dark[3] >= 20, dark


def test_index_page_embeds_every_video_and_links_only_existing_files(vcv):
    page = Page()
    page.feed((vcv / "index.html").read_text())
    assert [v["src"] for v in page.videos] == ["aba.mp4", "ada.mp4"]
    for v in page.videos:
        assert "controls" in v and v["preload"] == "auto"
        assert (
            float(v["data-expected-duration"])
            == json.loads((vcv / v["src"]).with_suffix(".json").read_text())["duration_s"]
        )
    for href in page.links + page.images:
        assert (vcv / href).is_file(), href
    assert {"conditions.csv", "timeline.json", "stimuli.csv", "validation.txt"} <= set(page.links)


def test_framing_matches_the_rendered_face(vcv):
    # The face width and mouth centre the framing projects are where the rendered frames
    # put them: the face's silhouette at cheek height (rendered without the ears, which
    # "face width" excludes), and the mouth opening in
    # the widest-open frame (pixels dark there and not at rest).
    code = (
        "import json, numpy as np\n"
        "from stimuli.designs.video.framing import framing_from_sidecar\n"
        "from stimuli.designs.video.decode import frames_at\n"
        f"sc = json.load(open({str(vcv / 'aba.json')!r}))\n"
        "fr = framing_from_sidecar(sc)\n"
        "from stimuli.face.loader import load_face\n"
        "from stimuli.designs.video.framing import project\n"
        "from stimuli.render.scene import frame_camera, load_view\n"
        "face = load_face(); lm = face.landmarks\n"
        "view = frame_camera(load_view('front'), face.parts, lm, 160 / 120)\n"
        "row = int(project(0.5 * (lm['zygoma_l'] + lm['zygoma_r']), view, (160, 120))[0, 1])\n"
        "ap = np.array(sc['measures']['lip_aperture_mm'])\n"
        f"f = frames_at({str(vcv / 'aba.mp4')!r}, [0, int(ap.argmax())])\n"
        "rest, wide = f[0].astype(int), f[int(ap.argmax())].astype(int)\n"
        "from stimuli.designs.pipeline.outputs import coded_output as output\n"
        "from stimuli.render.renderer import FaceRenderer\n"
        "head = {k: p for k, p in face.parts.items() if k != 'ears'}\n"
        "with FaceRenderer(head, size=(160, 120), camera=view, antialias='none',\n"
        "                  outputs=[output('s', 'srgb', 'uint8')]) as r:\n"
        "    bare = r.render().astype(int)\n"
        "fg = np.abs(bare[row] - bare[2, 2]).max(axis=1) > 12\n"
        "xs = np.flatnonzero(fg)\n"
        "d = (wide.sum(axis=2) < 150) & (rest.sum(axis=2) >= 150)\n"
        # below the nose: the strands of brows and hairline flicker in the coded video
        "d[: int(project(lm['nose_tip'], view, (160, 120))[0, 1])] = False\n"
        "yy, xx = np.nonzero(d)\n"
        "print(json.dumps({'face_px': fr.face_px, 'width': int(xs.max() - xs.min() + 1),"
        " 'cx': fr.mouth_cx, 'cy': fr.mouth_cy, 'mw': fr.mouth_width_px,"
        " 'dx': float(xx.mean()), 'dy': float(yy.mean())}))\n"
    )
    proc = run_python(code)
    assert proc.returncode == 0, proc.stderr
    m = json.loads(proc.stdout)
    assert m["width"] == pytest.approx(m["face_px"], rel=0.06)
    assert abs(m["dx"] - m["cx"]) < 0.1 * m["mw"]
    assert 0 <= m["dy"] - m["cy"] < 0.5 * m["mw"]  # the opening is at or below the rest slit


def test_degrade_command_writes_a_reviewed_degraded_set(vcv, tmp_path):
    out = tmp_path / "mouth"
    proc = lipstim(
        "degrade",
        vcv / "aba.mp4",
        vcv / "ada.mp4",
        "--apply",
        "oval:fill=0.5",
        "--apply",
        "noise:sigma=0.02,seed=1",
        "-o",
        out,
    )
    assert proc.returncode == 0, proc.stderr
    for name in ("aba", "ada"):
        src = json.loads((vcv / f"{name}.json").read_text())
        sc = json.loads((out / f"{name}.json").read_text())
        info = probe(out / f"{name}.mp4")
        assert info["decoded_frames"] == src["frame_count"] == sc["frame_count"]
        assert info["avg_frame_rate"] == 30
        assert [d["name"] for d in sc["degradations"]] == ["oval", "noise"]
        assert sc["condition"] == "oval+noise"
        assert (out / f"{name}.tracks.csv").read_bytes() == (
            vcv / f"{name}.tracks.csv"
        ).read_bytes()
    rows = read_csv(out / "conditions.csv")
    assert {r["condition"] for r in rows} == {"oval+noise"}
    assert all((out / r["stimulus"]).is_file() for r in rows)
    assert (out / "index.html").is_file() and (out / "review/aba.contact.png").is_file()


def test_degrade_errors_are_one_line(vcv, tmp_path):
    proc = lipstim("degrade", vcv / "aba.mp4", "--apply", "blurr:sigma=2", "-o", tmp_path)
    assert proc.returncode == 1
    assert proc.stderr.count("\n") == 1 and "valid: bandpass, blur" in proc.stderr


def test_review_rebuilds_a_folder(vcv, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(vcv, copy)
    for p in ("index.html", "conditions.csv", "validation.json"):
        (copy / p).unlink()
    proc = lipstim("review", copy)
    assert proc.returncode == 0, proc.stderr
    assert read_csv(copy / "conditions.csv") == read_csv(vcv / "conditions.csv")
    assert (copy / "index.html").is_file() and (copy / "validation.json").is_file()


@pytest.mark.skipif(
    not Path(CHROMIUM).exists(),
    reason=f"{CHROMIUM} is not installed (apt-get install -y chromium); "
    "tools/browser_check.py checks the set in headless Chromium",
)
def test_videos_play_in_headless_chromium_with_the_recorded_durations(vcv):
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, str(ROOT / "tools/browser_check.py"), str(vcv), "--json"],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    result = json.loads(proc.stdout)
    assert [v["video"] for v in result["videos"]] == ["aba.mp4", "ada.mp4"]
    for v in result["videos"]:
        assert v["error"] is None
        assert v["browser_s"] == pytest.approx(v["expected_s"], abs=1e-3)


def test_equalised_set_from_the_command_has_equal_mean_luminance(vcv, tmp_path):
    from stimuli.designs.video.decode import iter_frames
    from stimuli.designs.video.degrade import light_stats
    from stimuli.designs.video.light import to_linear

    out = tmp_path / "eq"
    proc = lipstim(
        "degrade",
        vcv / "aba.mp4",
        vcv / "ada.mp4",
        "--equalise-target",
        "0.15,0.35",  # both moved from the set's own (about 0.19 mean, 0.25 RMS contrast)
        "--equalise",
        "--condition",
        "eq",
        "-o",
        out,
    )
    assert proc.returncode == 0, proc.stderr
    for name in ("aba", "ada"):
        mean, rms = light_stats(to_linear(f, "bt709") for f in iter_frames(out / f"{name}.mp4"))
        assert mean == pytest.approx(0.15, rel=0.03) and rms == pytest.approx(0.35, rel=0.03)
    assert {r["condition"] for r in read_csv(out / "conditions.csv")} == {"eq"}
    record = json.loads((out / "equalisation.json").read_text())
    assert record["target_mean"] == 0.15 and record["target_mean_from"] == "given"


@pytest.mark.parametrize("command", ["vcv", "degrade", "review"])
def test_design_commands_teach_by_example(command):
    proc = lipstim(command, "--help")
    assert proc.returncode == 0 and "example" in proc.stdout
    assert f"lipstim {command} " in proc.stdout
    if command == "degrade":
        assert "bandpass" in proc.stdout and "cycles per face" in proc.stdout
