"""Trial lists: files that parse, reference existing files, and counterbalance as promised."""

from __future__ import annotations

import csv
import json
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stimuli.designs.quality.trials import (
    counterbalanced_orders,
    find_sidecars,
    load_stimulus,
    williams_rows,
    write_trial_lists,
)
from visemes.errors import LipstimError


def fake_stimulus(folder: Path, stem: str, text: str, phonemes, **extra) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{stem}.mp4").write_bytes(b"not decoded here")
    sidecar = {
        "format": "lipstim-stimulus/1",
        "input": text,
        "fps": "30/1",
        "frame_count": 35,
        "duration_s": 35 / 30,
        "phonemes": [{"symbol": s, "start": a, "end": b} for s, a, b in phonemes],
        "render": {"view": "front", "width": 160, "height": 120},
        "model": {"face": "default", "blending": "waters-parke", "speaking_rate": 1.0},
        "files": {"video": f"{stem}.mp4"},
        "sha256": {f"{stem}.mp4": "0" * 64},
        **extra,
    }
    path = folder / f"{stem}.json"
    path.write_text(json.dumps(sidecar))
    return path


def vcv(v, c):
    V = {"a": "AA1", "i": "IY1", "u": "UW1"}[v]
    C = {"b": "B", "d": "D", "g": "G", "th": "TH"}[c]
    return [("sil", 0, 0.3), (V, 0.3, 0.52), (C, 0.52, 0.62), (V, 0.62, 0.9), ("sil", 0.9, 1.1667)]


@pytest.fixture
def stimset(tmp_path):
    paths = [
        fake_stimulus(tmp_path / "set", f"{v}{c}{v}", f"{v}/{c}/{v}", vcv(v, c))
        for v in ("a", "i")
        for c in ("b", "d", "th")
    ]
    paths.append(
        fake_stimulus(
            tmp_path / "set",
            "aba_late",
            "a/b/a",
            vcv("a", "b"),
            audio_offset_ms=120,
            condition="late",
        )
    )
    return tmp_path / "set", [load_stimulus(p) for p in paths]


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_consonant_and_vowel_come_from_the_phonemes(stimset):
    _, stimuli = stimset
    got = {(s.token, s.consonant, s.vowel, s.condition) for s in stimuli}
    assert ("atha", "th", "a", "intact") in got and ("idi", "d", "i", "intact") in got
    assert ("aba", "b", "a", "late") in got


def test_trial_lists_parse_and_reference_existing_files(stimset, tmp_path):
    folder, stimuli = stimset
    written = write_trial_lists(stimuli, folder, lists=7, seed=3)
    rows = read_csv(written["conditions"])
    assert len(rows) == 7
    for r in rows:
        assert (folder / r["stimulus"]).is_file()
        assert float(r["duration_s"]) == pytest.approx(35 / 30)
        assert r["correct_response"] == r["consonant"]
    late = next(r for r in rows if r["condition"] == "late")
    assert late["audio_offset_ms"] == "120"
    assert {r["audio_offset_ms"] for r in rows if r["condition"] != "late"} == {""}

    timeline = json.loads(written["timeline"].read_text())
    trials = timeline["timeline"]
    assert timeline["plugins"]["video-keyboard-response"] == "jsPsychVideoKeyboardResponse"
    assert [t["type"] for t in trials] == ["video-keyboard-response"] * 7
    assert all(isinstance(t["stimulus"], list) and len(t["stimulus"]) == 1 for t in trials)
    assert sorted(timeline["preload"]["video"]) == sorted({t["stimulus"][0] for t in trials})
    for t in trials:
        assert (folder / t["stimulus"][0]).is_file()
        assert (t["width"], t["height"]) == (160, 120)
    assert trials[0]["choices"] == "ALL_KEYS"  # "th" is not one key

    meta = read_csv(written["stimuli"])
    assert [m["stimulus"] for m in meta] == [r["stimulus"] for r in rows]
    assert all((folder / m["sidecar"]).is_file() for m in meta)

    for k in range(1, 8):
        lst = read_csv(folder / "lists" / f"list_{k:02d}.csv")
        assert sorted(r["stimulus"] for r in lst) == sorted(r["stimulus"] for r in rows)
        assert [int(r["order"]) for r in lst] == list(range(1, 8))
        for r in lst:
            assert (folder / r["stimulus"]).is_file()  # relative to the set folder
        tl = json.loads((folder / "lists" / f"list_{k:02d}.json").read_text())
        assert [t["stimulus"][0] for t in tl["timeline"]] == [r["stimulus"] for r in lst]
    positions = Counter()
    for k in range(1, 8):
        for r in read_csv(folder / "lists" / f"list_{k:02d}.csv"):
            positions[(r["stimulus"], r["order"])] += 1
    assert set(positions.values()) == {1} and len(positions) == 49


def test_single_letter_consonants_become_the_keys(tmp_path):
    paths = [fake_stimulus(tmp_path, f"a{c}a", f"a/{c}/a", vcv("a", c)) for c in ("b", "d", "g")]
    out = write_trial_lists([load_stimulus(p) for p in paths], tmp_path)
    trials = json.loads(out["timeline"].read_text())["timeline"]
    assert trials[0]["choices"] == ["b", "d", "g"]


def test_lists_are_seeded(stimset, tmp_path):
    _, stimuli = stimset
    a = counterbalanced_orders(len(stimuli), 7, seed=1)
    assert a == counterbalanced_orders(len(stimuli), 7, seed=1)
    assert a != counterbalanced_orders(len(stimuli), 7, seed=2)


@settings(max_examples=80, deadline=None)
@given(st.integers(1, 13), st.integers(0, 2**32 - 1))
def test_n_lists_put_every_stimulus_at_every_position_once(n, seed):
    orders = counterbalanced_orders(n, n, seed)
    assert len(orders) == n
    for order in orders:
        assert sorted(order) == list(range(n))
    for pos in range(n):
        assert sorted(o[pos] for o in orders) == list(range(n))


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 13), st.integers(0, 2**32 - 1))
def test_williams_lists_balance_which_stimulus_follows_which(n, seed):
    lists = n if n % 2 == 0 else 2 * n
    orders = counterbalanced_orders(n, lists, seed)
    pairs = Counter((o[i], o[i + 1]) for o in orders for i in range(n - 1))
    assert len(pairs) == n * (n - 1)
    assert set(pairs.values()) == {1 if n % 2 == 0 else 2}


def test_williams_square_for_four():
    assert williams_rows(4) == [[0, 1, 3, 2], [1, 2, 0, 3], [2, 3, 1, 0], [3, 0, 2, 1]]


def test_errors_are_one_line_and_say_what_to_do(tmp_path):
    with pytest.raises(LipstimError, match="no stimuli"):
        write_trial_lists([], tmp_path)
    p = fake_stimulus(tmp_path, "aba", "a/b/a", vcv("a", "b"))
    (tmp_path / "aba.mp4").unlink()
    with pytest.raises(LipstimError, match="video .* is missing; re-render"):
        load_stimulus(p)
    (tmp_path / "junk.json").write_text("{")
    (tmp_path / "other.json").write_text('{"format": "something-else"}')
    assert find_sidecars(tmp_path) == [p]
