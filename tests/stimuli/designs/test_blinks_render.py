"""Natural blinks end to end: every speech command takes ``--blinks``, a design file takes
``blinks``, and a rendered stimulus's sidecar, TextGrid, tracks and frames show its blinks
(the real command, renderer and encoder, at 160x120)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from conftest import decode_luma, lipstim
from visemes.errors import LipstimError

SIZE = (160, 120)
LEADS = {"lead_in_ms": 1000.0, "lead_out_ms": 1000.0}

# The commands that render speech, with what each needs besides the blink options.
SPEECH_COMMANDS = {
    "say": ("a/b/a", "-o", "T/x.mp4"),
    "demo": ("-o", "T/demo"),
    "vcv": ("-o", "T/set"),
    "continuum": ("b", "d", "-o", "T/c"),
    "render": ("T/t.csv", "-o", "T/x.mp4"),
    "mcgurk": ("--visual", "g", "--audio", "b", "-o", "T/m"),
}


def _paths(args, tmp_path):
    return [str(tmp_path / a[2:]) if a.startswith("T/") else a for a in args]


def _tracks_file(tmp_path):
    from coarticulation.blending import make_tracks
    from visemes.parse import segments_from_input

    (tmp_path / "t.csv").write_text(make_tracks(segments_from_input("a/b/a")).to_csv())


@pytest.mark.parametrize("name", sorted(SPEECH_COMMANDS))
def test_every_speech_command_takes_the_blink_options(name, tmp_path):
    from stimuli.cli.main import build_parser
    from stimuli.cli.options import settings

    args = _paths(SPEECH_COMMANDS[name], tmp_path)
    for mode in ("natural", "none"):
        extra = ["--blinks", mode, "--blink-guard-ms", "80", "--blink-seed", "4"]
        parsed = build_parser().parse_args([name, *args, *extra])
        if name == "render":
            parsed.fps = "30"  # the command fills it in from the tracks file
        s = settings(parsed)
        assert (s.blinks, s.blink_guard_ms, s.blink_seed, s.blink_table) == (
            mode, 80.0, 4, "blinks",
        )  # fmt: skip
    default = settings(build_parser().parse_args([name, *args, "--fps", "30"]))
    assert (default.blinks, default.blink_guard_ms, default.blink_seed) == ("natural", None, 0)


@pytest.mark.parametrize("name", sorted(SPEECH_COMMANDS))
def test_every_speech_command_refuses_an_unknown_mode_in_one_line(name, tmp_path):
    if name == "render":
        _tracks_file(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    proc = lipstim(name, *_paths(SPEECH_COMMANDS[name], tmp_path), "--blinks", "sometimes")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines == ["lipstim: error: unknown blinks mode 'sometimes'; valid: natural, none"]
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written


@pytest.mark.parametrize(
    ("flag", "value", "message"),
    [
        ("--blink-guard-ms", "nan", "blink guard nan ms must be a number of milliseconds"),
        ("--blink-guard-ms", "-20", "blink guard -20.0 ms must be a number of milliseconds"),
        ("--blink-seed", "-3", "blink seed -3 must be a whole number"),
        ("--blink-table", "T/none.toml", "T/none.toml: cannot read"),
    ],
)
def test_bad_blink_options_are_one_line_errors(flag, value, message, tmp_path):
    value = _paths([value], tmp_path)[0]
    proc = lipstim("say", "a/b/a", "-o", tmp_path / "x.mp4", flag, value)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("lipstim: error: ")
    assert message.replace("T/", f"{tmp_path}/") in lines[0]
    assert not list(tmp_path.iterdir())


def test_design_files_check_the_blink_keys(tmp_path):
    from stimuli.batch.design import load_design

    def error_of(text):
        path = tmp_path / "exp.toml"
        path.write_text(text)
        with pytest.raises(LipstimError) as exc:
            load_design(path)
        message = str(exc.value)
        assert "\n" not in message and str(path) in message
        return message

    head = '[factors]\nconsonant = ["b"]\n'
    message = error_of(head + '[settings]\nblinks = "sometimes"\n')
    assert "key 'settings.blinks': 'sometimes' is not a blinks mode; allowed: natural, none" in (
        message
    )
    message = error_of('[factors]\nconsonant = ["b"]\nblinks = ["natural", "sometimes"]\n')
    assert "key 'factors.blinks[1]'" in message and "allowed: natural, none" in message
    assert "settings.blink_guard_ms" in error_of(head + "[settings]\nblink_guard_ms = -1\n")
    assert "settings.blink_guard_ms" in error_of(head + '[settings]\nblink_guard_ms = "x"\n')
    assert "settings.blink_seed" in error_of(head + "[settings]\nblink_seed = 1.5\n")
    message = error_of(head + '[settings]\nblink_table = "mine.toml"\n')
    assert "settings.blink_table" in message and "does not exist" in message
    (tmp_path / "bad.toml").write_text("rate_per_min = 0\n")
    message = error_of(head + '[settings]\nblink_table = "bad.toml"\n')
    assert "settings.blink_table" in message and "'rate_per_min'" in message

    path = tmp_path / "ok.toml"
    path.write_text(
        '[factors]\nconsonant = ["b"]\nblinks = ["natural", "none"]\nblink_seed = [1, 2]\n'
        "[settings]\nblink_guard_ms = 100\n"
    )
    design = load_design(path)
    got = [(s.id, s.settings.blinks, s.settings.blink_seed) for s in design.stimuli]
    assert got == [
        ("aba_blinks-natural_bseed1", "natural", 1),
        ("aba_blinks-natural_bseed2", "natural", 2),
        ("aba_blinks-none_bseed1", "none", 1),
        ("aba_blinks-none_bseed2", "none", 2),
    ]
    assert {s.settings.blink_guard_ms for s in design.stimuli} == {100.0}


def _seed_with_blinks_in_the_lead_in_and_after():
    """The first seed whose blinks fall both in the neutral lead-in and in the utterance's
    frames (found with the library, so the test needs no magic number)."""
    from stimuli.designs.pipeline.stimulus import Settings, plan_timeline

    for seed in range(200):
        t = plan_timeline("a/b/a", Settings(size=SIZE, blink_seed=seed, **LEADS))
        frames = [b.peak_frame for b in t.blinks.blinks]
        if any(k < t.lead_in_frames for k in frames) and any(k >= t.lead_in_frames for k in frames):
            return seed
    raise AssertionError("no seed below 200 blinks in the lead-in and after it")


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """a/b/a with 1 s lead-in and lead-out and PNG frames, with natural blinks (a seed that
    blinks in the lead-in and after it) and without."""
    root = tmp_path_factory.mktemp("blinks")
    seed = _seed_with_blinks_in_the_lead_in_and_after()
    out = {}
    for mode in ("natural", "none"):
        video = root / mode / "aba.mp4"
        proc = lipstim(
            "say", "a/b/a", "-o", video, "--size", "160x120", "--lead-in-ms", "1000",
            "--lead-out-ms", "1000", "--frames", "png8", "--blinks", mode,
            "--blink-seed", seed, "-q",
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        out[mode] = video
    out["seed"] = seed
    return out


def _frames(video):
    from PIL import Image

    folder = video.with_name("aba_frames")
    return [np.asarray(Image.open(p)).astype(np.int32) for p in sorted(folder.glob("*.png"))]


def _lids(video):
    with open(video.with_suffix(".tracks.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    return np.array([float(r["eyelid_close_l"]) for r in rows]), rows


@pytest.mark.slow
def test_the_sidecar_and_textgrid_record_the_blinks(rendered):
    from visemes.textgrid import read_interval_tier, read_textgrid

    video = rendered["natural"]
    sidecar = json.loads(video.with_suffix(".json").read_text())
    record = sidecar["blinks"]
    assert record["mode"] == "natural" and record["seed"] == rendered["seed"]
    assert record["params"]["guard_ms"] == 150.0 and record["params"]["rate_per_min"] == 15.0
    assert record["count"] == len(record["blinks"]) >= 2
    grid = video.with_suffix(".TextGrid")
    tier = read_interval_tier(grid, "blinks")
    labelled = [(a, b) for a, b, label in tier if label == "blink"]
    assert labelled == [(b["start"], b["end"]) for b in record["blinks"]]
    assert {label for _, _, label in tier} == {"blink", ""}  # empty intervals between
    assert tier[0][0] == 0.0 and tier[-1][1] == pytest.approx(sidecar["duration_s"], abs=1e-6)
    assert all(a[1] == b[0] for a, b in zip(tier, tier[1:], strict=False))  # contiguous
    # the phones tier reads as before, and the events tier is still there
    phones = read_textgrid(grid)
    assert [s.label for s in phones] == [p["symbol"] for p in sidecar["phonemes"]]
    assert "events" in grid.read_text() and "release:B" in grid.read_text()
    # the tracks carry the channels; each peak frame is fully shut, both eyes
    lids, rows = _lids(video)
    for b in record["blinks"]:
        k = b["peak_frame"]
        assert rows[k]["eyelid_close_l"] == rows[k]["eyelid_close_r"] == "1.0"
        assert float(rows[k]["time"]) == pytest.approx(b["peak"], abs=1e-6)
    assert lids.min() == 0.0

    none = rendered["none"]
    record = json.loads(none.with_suffix(".json").read_text())["blinks"]
    assert record == {"mode": "none", "count": 0, "blinks": []}
    assert "blinks" not in none.with_suffix(".TextGrid").read_text()
    assert "eyelid_close_l" not in none.with_suffix(".tracks.csv").read_text()


@pytest.mark.slow
def test_none_writes_the_tracks_lipstim_tracks_writes(tmp_path):
    proc = lipstim("say", "a/b/a", "-o", tmp_path / "aba.mp4", "--size", "160x120",
                       "--blinks", "none", "-q")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    proc = lipstim("tracks", "a/b/a", "-o", tmp_path / "plain.csv", "-q")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "aba.tracks.csv").read_bytes() == (tmp_path / "plain.csv").read_bytes()


@pytest.mark.slow
def test_the_rendered_eyes_close_at_each_peak_and_nothing_else_changes(rendered):
    natural, none = _frames(rendered["natural"]), _frames(rendered["none"])
    assert len(natural) == len(none) == 95
    lids, _ = _lids(rendered["natural"])
    sidecar = json.loads(rendered["natural"].with_suffix(".json").read_text())
    peaks = [b["peak_frame"] for b in sidecar["blinks"]["blinks"]]
    assert min(peaks) < sidecar["lead_in_frames"] <= max(peaks)  # one in the neutral lead-in
    h, w = SIZE[1], SIZE[0]
    for n, (a, b) in enumerate(zip(natural, none, strict=True)):
        if lids[n] == 0.0:  # no blink: the very same pixels
            np.testing.assert_array_equal(a, b, err_msg=f"frame {n}")
    luma_n, luma_0 = decode_luma(rendered["natural"]), decode_luma(rendered["none"])
    for k in peaks:
        diff = np.abs(natural[k] - none[k]).sum(axis=2)
        ys, xs = np.nonzero(diff > 30)
        assert len(ys) >= 60, (k, len(ys))  # the lids cover the eyes
        assert ys.max() < 0.6 * h  # the eyes, not the mouth
        assert (xs < w / 2).sum() >= 20 and (xs >= w / 2).sum() >= 20  # both eyes
        # against the last frame before the blink, the eye region changes too
        box = (slice(ys.min(), ys.max() + 1), slice(xs.min(), xs.max() + 1))
        before = next(n for n in range(k, -1, -1) if lids[n] == 0.0)
        assert np.abs(natural[k][box] - natural[before][box]).mean() > 10
        # and in the decoded video: the eye region's luma differs from the blink-free
        # video's, the face below it does not (beyond the encoder's noise)
        luma = np.abs(luma_n[k].astype(int) - luma_0[k].astype(int))
        assert luma[box].mean() > 8, luma[box].mean()
        assert luma[int(0.6 * h) :].mean() < 0.5


def _aba_seed(shared=None):
    """The first seed that blinks a plain a/b/a (35 frames at 30 fps)."""
    from coarticulation.blending import make_tracks
    from coarticulation.blinks import schedule_blinks
    from visemes.parse import segments_from_input

    tracks = make_tracks(segments_from_input("a/b/a"))
    return next(
        s
        for s in range(200)
        if schedule_blinks(tracks.segments, tracks.n_frames, 30, seed=s, shared=shared).blinks
    )


@pytest.mark.slow
def test_a_continuums_steps_blink_alike(tmp_path):
    seed = _aba_seed(shared="continuum aba-ada")
    folder = tmp_path / "c"
    proc = lipstim("continuum", "b", "d", "--steps", "3", "--size", "64x48",
                       "--blink-seed", seed, "--lists", "0", "-o", folder, "-q")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    records = [json.loads((folder / f"aba-ada_s{k}.json").read_text()) for k in (1, 2, 3)]
    assert [r["phonemes"][2]["symbol"] for r in records] == ["B", "D", "D"]  # labels change ...
    blinks = [r["blinks"] for r in records]
    assert blinks[0]["count"] >= 1 and blinks[0]["seed"] == seed
    assert blinks[0] == blinks[1] == blinks[2]  # ... the blinks do not
    assert "continuum aba-ada" in blinks[0]["stimulus_key_of"]
    grids = [(folder / f"aba-ada_s{k}.TextGrid").read_text() for k in (1, 2, 3)]
    tiers = [g[g.index('name = "blinks"') :] for g in grids]
    assert tiers[0] == tiers[1] == tiers[2]


@pytest.mark.slow
def test_say_and_render_of_its_tracks_blink_alike(tmp_path):
    seed = str(_aba_seed())
    small = ("--size", "64x48", "--blink-seed", seed, "-q")
    assert lipstim("tracks", "a/b/a", "-o", tmp_path / "x.json").returncode == 0
    runs = {
        "say": ("say", "a/b/a", "-o", tmp_path / "say.mp4"),
        "json": ("render", tmp_path / "x.json", "-o", tmp_path / "json.mp4"),
        "phon": ("render", tmp_path / "x.json", "--phonemes", "a/b/a", "-o", tmp_path / "phon.mp4"),
    }
    for args in runs.values():
        proc = lipstim(*args, *small)
        assert proc.returncode == 0, proc.stderr
    # say's own tracks, blinks included, rendered again with its phonemes: the same blinks
    # again, combined by max with themselves
    proc = lipstim("render", tmp_path / "say.tracks.csv", "--phonemes", "a/b/a",
                       "-o", tmp_path / "again.mp4", *small)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    say = json.loads((tmp_path / "say.json").read_text())["blinks"]
    assert say["count"] >= 1
    video = (tmp_path / "say.mp4").read_bytes()
    tracks = (tmp_path / "say.tracks.csv").read_bytes()
    for name in ("json", "phon", "again"):
        assert json.loads((tmp_path / f"{name}.json").read_text())["blinks"] == say, name
        assert (tmp_path / f"{name}.mp4").read_bytes() == video, name
        assert (tmp_path / f"{name}.tracks.csv").read_bytes() == tracks, name
