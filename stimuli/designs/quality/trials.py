"""Trial lists for presentation software, from a set of stimulus sidecars.

For a folder ``DIR`` of stimuli it writes, atomically:

* ``DIR/conditions.csv``: a PsychoPy conditions file, one row per stimulus: ``stimulus``
  (the video's path relative to ``DIR``), ``token``, ``consonant``, ``vowel``,
  ``condition``, ``repetition``, ``duration_s``, ``fps``, ``frame_count``,
  ``audio_offset_ms`` (empty when the sidecar has none), for audiovisual (McGurk) sets
  ``visual``, ``audio``, ``offset_ms`` and ``congruent`` (:data:`AUDIOVISUAL_COLUMNS`, from the
  sidecar's ``design``; only when a stimulus has them), and ``correct_response`` (the
  consonant; the audio's for audiovisual stimuli);
* ``DIR/timeline.json``: a jsPsych 7 timeline of ``video-keyboard-response`` trials
  (``jsPsychVideoKeyboardResponse``), each with ``stimulus: [path]`` and its ``data``, plus
  a ``preload`` trial listing every video (see ``docs/designs.md`` for the five lines of
  JavaScript that run it);
* extra columns, after those, when a design puts them in its sidecars
  (``design.columns``: ``[name, value]`` pairs, e.g. a continuum's ``step`` and ``alpha``): in every
  file above and in each trial's ``data``; a stimulus without one leaves it empty;
* ``DIR/stimuli.csv``: plain metadata, one row per stimulus (sidecar, input, view, size,
  face, blending, speaking rate, degradations, the video's sha256);
* optionally ``DIR/lists/list_NN.csv`` and ``list_NN.json``: counterbalanced orders
  (:func:`counterbalanced_orders`), and ``DIR/lists/lists.json`` saying how they were made.

A caller may add columns of its own per stimulus (``columns=``; ``lipstim batch`` adds the
stimulus id and its factor levels): they follow the standard columns in every CSV and are
added to each jsPsych trial's ``data``.

Every path in every one of these files is relative to ``DIR`` (the lists' too), so an
experiment placed in ``DIR`` can use any of them as they are.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stimuli.encode.files import write_atomic
from visemes.errors import LipstimError

CONDITION_COLUMNS = (
    "stimulus",
    "token",
    "consonant",
    "vowel",
    "condition",
    "repetition",
    "duration_s",
    "fps",
    "frame_count",
    "audio_offset_ms",
    "correct_response",
)
METADATA_COLUMNS = (
    "stimulus",
    "sidecar",
    "input",
    "token",
    "consonant",
    "vowel",
    "condition",
    "repetition",
    "fps",
    "frame_count",
    "duration_s",
    "audio_offset_ms",
    "view",
    "width",
    "height",
    "face",
    "blending",
    "speaking_rate",
    "degradations",
    "video_sha256",
)
DEFAULT_CONDITION = "intact"
# Columns an audiovisual (McGurk) set adds to conditions.csv, stimuli.csv and each jsPsych
# trial's data, from the sidecar's design record; written only when a stimulus has them.
AUDIOVISUAL_COLUMNS = ("visual", "audio", "offset_ms", "congruent")


@dataclass(frozen=True)
class Stimulus:
    """One stimulus of a set: its sidecar, where it is, and what it is."""

    sidecar_path: Path
    sidecar: dict
    video: Path
    token: str
    consonant: str
    vowel: str
    condition: str
    repetition: int
    columns: dict = field(default_factory=dict)

    @property
    def audiovisual(self) -> dict:
        """``visual``, ``audio``, ``offset_ms``, ``congruent`` from an audiovisual design
        (empty for other stimuli)."""
        design = self.sidecar.get("design") or {}
        if not all(k in design for k in AUDIOVISUAL_COLUMNS):
            return {}
        return {k: design[k] for k in AUDIOVISUAL_COLUMNS}


def _design_columns(path: Path, design: dict) -> dict:
    """A design's extra trial-list columns (``design.columns``: a list of ``[name, value]``
    pairs, kept in order, or an object of name -> value), checked."""
    columns = design.get("columns") or {}
    problem = LipstimError(
        f"{path}: key 'design.columns' must be a list of [name, value] pairs or an object"
    )
    if isinstance(columns, list):
        if not all(isinstance(c, list) and len(c) == 2 and isinstance(c[0], str) for c in columns):
            raise problem
        columns = dict(columns)
    if not isinstance(columns, dict):
        raise problem
    clash = sorted(set(columns) & set(METADATA_COLUMNS))
    if clash:
        raise LipstimError(
            f"{path}: key 'design.columns' repeats the standard column(s) {', '.join(clash)}"
        )
    return dict(columns)


def extra_columns(stimuli: Sequence[Stimulus]) -> tuple[str, ...]:
    """The design columns of ``stimuli``, in order of first appearance."""
    out: dict[str, None] = {}
    for s in stimuli:
        out.update(dict.fromkeys(s.columns))
    return tuple(out)


def _shorthand(symbol: str) -> str | None:
    from visemes.inventory import load_inventory

    phone = load_inventory().get(re.sub(r"\d$", "", symbol))
    return phone.shorthand if phone else None


def _vcv_parts(sidecar: dict) -> tuple[str, str]:
    """(consonant, vowel) in shorthand letters for a V C V token, else ('', '')."""
    from visemes.inventory import load_inventory

    design = sidecar.get("design") or {}
    if design.get("consonant") and design.get("vowel"):
        return str(design["consonant"]), str(design["vowel"])
    inventory = load_inventory()
    phones = [p["symbol"] for p in sidecar.get("phonemes", []) if p["symbol"] != "sil"]
    bare = [re.sub(r"\d$", "", p) for p in phones]
    if len(bare) < 3 or any(b not in inventory for b in bare):
        return "", ""
    if not (inventory[bare[0]].is_vowel and inventory[bare[-1]].is_vowel and bare[0] == bare[-1]):
        return "", ""
    middle = bare[1:-1]
    if any(inventory[b].is_vowel for b in middle):
        return "", ""
    letters = [_shorthand(b) for b in middle]
    vowel = _shorthand(bare[0])
    if vowel is None or None in letters:
        return "", ""
    return "".join(letters), vowel


def load_stimulus(sidecar_path: str | Path) -> Stimulus:
    """Read one sidecar and find its video (``files.video``, beside the sidecar)."""
    path = Path(sidecar_path)
    try:
        sidecar = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise LipstimError(f"cannot read sidecar {path}: {exc.strerror}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise LipstimError(f"{path}: not valid JSON ({exc}); re-render the stimulus") from None
    try:
        video = path.parent / sidecar["files"]["video"]
    except (KeyError, TypeError):
        raise LipstimError(f"{path}: no files.video; is it a lipstim stimulus sidecar?") from None
    if not video.is_file():
        raise LipstimError(f"{path}: its video {video} is missing; re-render the stimulus")
    consonant, vowel = _vcv_parts(sidecar)
    design = sidecar.get("design") or {}
    token = design.get("token") or (f"{vowel}{consonant}{vowel}" if consonant else video.stem)
    return Stimulus(
        sidecar_path=path,
        sidecar=sidecar,
        video=video,
        token=str(token),
        consonant=consonant,
        vowel=vowel,
        condition=str(sidecar.get("condition") or design.get("condition") or DEFAULT_CONDITION),
        repetition=int(design.get("repetition", 1)),
        columns=_design_columns(path, design),
    )


def find_sidecars(folder: str | Path) -> list[Path]:
    """The stimulus sidecars (``format`` lipstim-stimulus) directly in ``folder``, by name."""
    folder = Path(folder)
    if not folder.is_dir():
        raise LipstimError(f"no folder {folder}")
    out = []
    for p in sorted(folder.glob("*.json")):
        try:
            data = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if isinstance(data, dict) and str(data.get("format", "")).startswith("lipstim-stimulus"):
            out.append(p)
    return out


def _rel(path: Path, base: Path) -> str:
    return Path(os.path.relpath(path.resolve(), base.resolve())).as_posix()


def _csv(rows: list[dict], columns: Sequence[str]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({c: row.get(c, "") for c in columns})
    return buf.getvalue()


def _offset(sidecar: dict):
    value = sidecar.get("audio_offset_ms")
    return "" if value is None else value


def condition_row(s: Stimulus, base: Path) -> dict:
    """A stimulus's row of ``conditions.csv`` (with :data:`AUDIOVISUAL_COLUMNS` for an
    audiovisual stimulus)."""
    sc = s.sidecar
    return s.audiovisual | {
        "stimulus": _rel(s.video, base),
        "token": s.token,
        "consonant": s.consonant,
        "vowel": s.vowel,
        "condition": s.condition,
        "repetition": s.repetition,
        "duration_s": sc.get("duration_s", ""),
        "fps": sc.get("fps", ""),
        "frame_count": sc.get("frame_count", ""),
        "audio_offset_ms": _offset(sc),
        "correct_response": s.consonant,
        **s.columns,
    }


def metadata_row(s: Stimulus, base: Path) -> dict:
    """A stimulus's row of ``stimuli.csv``."""
    sc = s.sidecar
    render, model = sc.get("render", {}), sc.get("model", {})
    size = sc.get("frame_size", render)
    return {
        **condition_row(s, base),
        "sidecar": _rel(s.sidecar_path, base),
        "input": sc.get("input", ""),
        "view": render.get("view", ""),
        "width": size.get("width", ""),
        "height": size.get("height", ""),
        "face": model.get("face", ""),
        "blending": model.get("blending", ""),
        "speaking_rate": model.get("speaking_rate", ""),
        "degradations": " | ".join(d.get("spec", d["name"]) for d in sc.get("degradations", [])),
        "video_sha256": sc.get("sha256", {}).get(s.video.name, ""),
    }


def condition_columns(stimuli: Sequence[Stimulus]) -> tuple[str, ...]:
    """The columns of ``conditions.csv``: :data:`CONDITION_COLUMNS`, with
    :data:`AUDIOVISUAL_COLUMNS` before ``correct_response`` when any stimulus has them, then
    the designs' extra columns (:func:`extra_columns`)."""
    base = CONDITION_COLUMNS
    if any(s.audiovisual for s in stimuli):
        base = (*CONDITION_COLUMNS[:-1], *AUDIOVISUAL_COLUMNS, CONDITION_COLUMNS[-1])
    return (*base, *extra_columns(stimuli))


def _metadata_columns(stimuli: Sequence[Stimulus]) -> tuple[str, ...]:
    base = METADATA_COLUMNS
    if any(s.audiovisual for s in stimuli):
        k = METADATA_COLUMNS.index("audio_offset_ms") + 1
        base = (*METADATA_COLUMNS[:k], *AUDIOVISUAL_COLUMNS, *METADATA_COLUMNS[k:])
    return (*base, *extra_columns(stimuli))


def _choices(stimuli: Sequence[Stimulus]):
    keys = sorted({s.consonant for s in stimuli if s.consonant})
    if len(keys) >= 2 and all(len(k) == 1 for k in keys):
        return keys
    return "ALL_KEYS"


def _extra(stimuli: Sequence[Stimulus], columns) -> list[dict]:
    if columns is None:
        return [{} for _ in stimuli]
    extra = [dict(c) for c in columns]
    if len(extra) != len(stimuli):
        raise LipstimError(f"{len(extra)} rows of extra columns for {len(stimuli)} stimuli")
    for c in extra:
        if "stimulus" in c:
            raise LipstimError("an extra trial-list column may not be named 'stimulus'")
    return extra


def _columns(standard: Sequence[str], extra: list[dict]) -> tuple[str, ...]:
    names = dict.fromkeys(k for row in extra for k in row)
    return (*standard, *(k for k in names if k not in standard))


def jspsych_timeline(
    stimuli: Sequence[Stimulus], base: Path, columns: Sequence[dict] | None = None
) -> dict:
    """The jsPsych description: a preload trial and one video trial per stimulus
    (``columns``: extra data per stimulus, as in :func:`write_trial_lists`)."""
    choices = _choices(stimuli)
    standard = condition_columns(stimuli)
    extra = _extra(stimuli, columns)
    trials = []
    for s, more in zip(stimuli, extra, strict=True):
        row = condition_row(s, base) | more
        size = s.sidecar.get("frame_size", s.sidecar.get("render", {}))
        trial = {
            "type": "video-keyboard-response",
            "stimulus": [row["stimulus"]],
            "choices": choices,
            "autoplay": True,
            "controls": False,
            "response_allowed_while_playing": True,
            "trial_ends_after_video": False,
            "data": {k: row.get(k, "") for k in standard} | more,
        }
        if size.get("width") and size.get("height"):
            trial["width"], trial["height"] = int(size["width"]), int(size["height"])
        trials.append(trial)
    return {
        "format": "lipstim-jspsych-timeline/1",
        "jspsych": "7",
        "plugins": {
            "preload": "jsPsychPreload",
            "video-keyboard-response": "jsPsychVideoKeyboardResponse",
        },
        "preload": {"type": "preload", "video": sorted({t["stimulus"][0] for t in trials})},
        "timeline": trials,
    }


def williams_rows(n: int) -> list[list[int]]:
    """Williams (1949) balanced Latin square rows for ``n`` items.

    For even n: n rows; each item at each position once, and each ordered pair of items
    adjacent exactly once.  For odd n: 2n rows (the square and its mirror image); each half
    is a Latin square, and over all 2n rows each ordered pair is adjacent exactly twice.
    """
    if n < 1:
        raise ValueError("n must be >= 1")
    first, lo, hi = [0], 1, n - 1
    while len(first) < n:
        first.append(lo)
        lo += 1
        if len(first) < n:
            first.append(hi)
            hi -= 1
    rows = [[(x + i) % n for x in first] for i in range(n)]
    if n % 2:
        rows += [row[::-1] for row in rows]
    return rows


def counterbalanced_orders(n_items: int, n_lists: int, seed: int = 0) -> list[list[int]]:
    """``n_lists`` orders of ``n_items`` items (indices), each a permutation.

    Built from a Williams balanced Latin square whose item labels and row order are shuffled
    by ``numpy.random.default_rng(seed)``: with ``n_lists = n_items`` (or a multiple) every
    item is at every serial position equally often; for even ``n_items`` every ordered pair
    is also adjacent once per square, and for odd ``n_items`` it is with ``2 * n_items``
    lists.
    """
    if n_items < 1 or n_lists < 1:
        raise LipstimError("counterbalanced lists need at least one stimulus and one list")
    rng = np.random.default_rng(seed)
    rows = williams_rows(n_items)
    halves = [rows[:n_items], rows[n_items:]] if n_items % 2 else [rows]
    if len(halves) == 2 and rng.random() < 0.5:
        halves.reverse()
    ordered = [row for half in halves for row in (half[i] for i in rng.permutation(len(half)))]
    labels = rng.permutation(n_items)
    return [[int(labels[x]) for x in ordered[k % len(ordered)]] for k in range(n_lists)]


def write_trial_lists(
    stimuli: Sequence[Stimulus],
    out_dir: str | Path,
    lists: int = 0,
    seed: int = 0,
    columns: Sequence[dict] | None = None,
) -> dict[str, Path]:
    """Write conditions.csv, timeline.json, stimuli.csv (and ``lists`` counterbalanced lists
    under ``lists/``) into ``out_dir``; paths inside are relative to ``out_dir``.  Returns
    what was written, by name.

    ``columns``: one dict per stimulus, in order, of extra columns (name -> value), written
    after the standard columns of every CSV and added to each jsPsych trial's ``data``; a
    name that is already a column sets that column's value.
    """
    base = Path(out_dir)
    if not stimuli:
        raise LipstimError(f"no stimuli for the trial lists in {base}")
    extra = _extra(stimuli, columns)
    base.mkdir(parents=True, exist_ok=True)
    seen = {}
    for s in stimuli:
        key = s.video.resolve()
        if key in seen:
            raise LipstimError(f"{s.sidecar_path} and {seen[key]} name the same video {s.video}")
        seen[key] = s.sidecar_path
    rows = [condition_row(s, base) | e for s, e in zip(stimuli, extra, strict=True)]
    conditions = _columns(condition_columns(stimuli), extra)
    timeline = jspsych_timeline(stimuli, base, extra)
    meta = [metadata_row(s, base) | e for s, e in zip(stimuli, extra, strict=True)]
    written = {
        "conditions": write_atomic(base / "conditions.csv", _csv(rows, conditions)),
        "timeline": write_atomic(base / "timeline.json", json.dumps(timeline, indent=2) + "\n"),
        "stimuli": write_atomic(
            base / "stimuli.csv", _csv(meta, _columns(_metadata_columns(stimuli), extra))
        ),
    }
    if lists:
        folder = base / "lists"
        folder.mkdir(exist_ok=True)
        orders = counterbalanced_orders(len(stimuli), lists, seed)
        width = max(2, len(str(lists)))
        for k, order in enumerate(orders, start=1):
            name = f"list_{k:0{width}d}"
            chosen = [stimuli[i] for i in order]
            # paths stay relative to the set folder, as in conditions.csv: the experiment
            # (a .psyexp or an HTML page) sits there and picks one list
            listed = [dict(rows[i], order=j + 1) for j, i in enumerate(order)]
            written[name] = write_atomic(
                folder / f"{name}.csv", _csv(listed, ("order", *conditions))
            )
            write_atomic(
                folder / f"{name}.json",
                json.dumps(jspsych_timeline(chosen, base, [extra[i] for i in order]), indent=2)
                + "\n",
            )
        summary = {
            "format": "lipstim-lists/1",
            "method": "Williams balanced Latin square, labels and rows shuffled by "
            "numpy.random.default_rng(seed)",
            "seed": seed,
            "lists": lists,
            "orders": [[_rel(stimuli[i].video, base) for i in order] for order in orders],
        }
        written["lists"] = write_atomic(folder / "lists.json", json.dumps(summary, indent=2) + "\n")
    return written
