"""A graded articulatory continuum in one folder: plan the steps, render each, then trial lists,
review pages and validation.

``lipstim continuum b d --context a_a --steps 7 -o DIR`` is :func:`plan_continuum`, then
:func:`stimuli.batch.sets.continuum_specs` run by the one runner (each step rendered by
:func:`render_step`), then :func:`write_plan` + :func:`finish_continuum`.  How a step's tracks are made (time-aligned
blending in track space, sweeps) is in :mod:`stimuli.designs.sets.continuum_tracks`; where the steps
lie (linear, or equal steps of a measured metric) in :mod:`stimuli.designs.sets.continuum_spacing`.

**Axes.**  A continuum has one or two axes, each with its own number of steps (``--steps 7``,
``--steps 5x3``; one number applies to every axis):

* the consonant axis (tag ``s``), when two consonants are given: alpha from 0 (the first
  consonant's pure token) to 1 (the second's);
* one axis per ``--sweep NAME=LO:HI`` (tags ``w``, then ``x``), from LO to HI.

``--spacing`` applies to the first axis (the consonant axis when there is one), measured with
only that axis varied (no sweep applied); any second axis is spaced linearly.

**Names** (stable: the same arguments give the same names): the set's stem is the tokens'
shorthand, ``aba-ada`` (or ``aba`` for a sweep of one token), then one ``_TAG`` + 1-based
step number per axis, zero-padded to the axis's width: ``aba-ada_s1`` ... ``aba-ada_s7``;
``aba-ada_s2_w1``; ``aba_w01`` ... ``aba_w11``.  Step 1 of the consonant axis is the first
token, its last step the second.

Each step writes ``NAME.mp4``, ``NAME.json`` (with a ``continuum`` record: endpoints, axes,
step index, alpha, sweep values, the metric values, and what the face measures at the
consonant release), ``NAME.tracks.csv`` and ``NAME.TextGrid``; the folder gets
``continuum.json`` (the whole plan), the trial lists with the columns ``continuum``, ``step``,
``alpha``, ``sweep``, ``sweep_step``, ``sweep_value`` (``sweep2_*`` for a second sweep) and,
for a metric spacing, ``metric`` and ``metric_value``; and the review pages and validation
report.  In validation, the articulatory rules are informational (warnings) for every step that
is not a pure token.

**Blinks** (natural unless ``settings.blinks`` is ``"none"``): every step of a continuum
shares one schedule, keyed by the continuum's stem (:func:`coarticulation.blinks.shared_key`),
so the blinks do not change where the steps' phoneme labels do (at alpha 0.5).

**Rerunning resumes** (:mod:`stimuli.batch.key`): a step's render key covers the plan's
endpoints, axes and alphas, the step, the settings, face and software; a rerun keeps every
step finished with the same key and intact files and renders the rest.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

from coarticulation.rules import track_channels
from coarticulation.tracks import Tracks
from stimuli.designs.pipeline.sidecar import write_sidecar
from stimuli.designs.pipeline.stimulus import Settings, render_stimulus
from stimuli.designs.sets.continuum_spacing import Spacing, linear, metrics, space
from stimuli.designs.sets.continuum_tracks import (
    Context,
    Pair,
    Phoneme,
    Sweep,
    apply_sweeps,
    consonant_index,
    make_sweep,
    parse_context,
    parse_sweep,
    phoneme,
    sample,
    token_name,
    token_text,
    token_tracks,
)
from stimuli.encode.files import write_atomic
from visemes.errors import LipstimError
from visemes.limits import MAX_STEPS, MAX_STEPS_PER_AXIS, check_count

FORMAT = "lipstim-continuum/1"
SWEEP_TAGS = ("w", "x")
MAX_AXES = 2


@dataclass(frozen=True)
class Axis:
    """One axis: ``kind`` (``consonant`` or ``sweep``), file-name ``tag``, where its steps
    lie (``spacing``) and, for a sweep, what it sets."""

    kind: str
    tag: str
    spacing: Spacing
    sweep: Sweep | None = None

    @property
    def steps(self) -> int:
        return len(self.spacing.positions)

    def value(self, k: int) -> float:
        """Step k's (0-based) alpha, or the swept value."""
        p = self.spacing.positions[k]
        return p if self.sweep is None else self.sweep.value(p)

    def record(self) -> dict:
        out = {"kind": self.kind, "tag": self.tag, "steps": self.steps, **self.spacing.record()}
        if self.sweep is not None:
            out["sweep"] = self.sweep.record()
        out["values"] = [self.value(k) for k in range(self.steps)]
        return out


@dataclass(frozen=True)
class Step:
    """One stimulus: its ``name``, video path, 0-based ``index`` per axis, ``alpha`` (None
    without a consonant axis) and ``sweeps`` ((Sweep, value) pairs)."""

    name: str
    out: Path
    index: tuple[int, ...]
    alpha: float | None
    sweeps: tuple[tuple[Sweep, float], ...]

    @property
    def pure_token(self) -> bool:
        return not self.sweeps and self.alpha in (0.0, 1.0)


@dataclass(frozen=True)
class Continuum:
    """A planned continuum: endpoints, tracks, axes and steps (nothing rendered yet)."""

    context: Context
    first: Phoneme
    second: Phoneme | None
    stem: str
    first_tracks: Tracks
    second_tracks: Tracks | None
    axes: tuple[Axis, ...]
    steps: tuple[Step, ...]
    out_dir: Path
    settings: Settings

    @property
    def pair(self) -> Pair | None:
        return None if self.second_tracks is None else Pair(self.first_tracks, self.second_tracks)

    def text(self, which: Phoneme) -> str:
        return token_text(self.context, which)


# --- step tracks ----------------------------------------------------------------------------
def _tracks(first: Tracks, pair: Pair | None, alpha: float | None, sweeps) -> Tracks:
    base = first if pair is None else pair.step(alpha)
    return apply_sweeps(base, sweeps)


def _release(first: Tracks, pair: Pair | None, alpha: float | None, sweeps) -> tuple[float, dict]:
    """(release time in s, channel -> value there) of a step, through the same warp as its
    frames (not read between frames), with the sweeps at full weight."""
    if pair is None:
        t = first.segments[consonant_index(first.segments)].end
        values = sample(first, [t])[0]
    else:
        b = pair.boundaries(alpha)
        t = float(b[consonant_index(pair.first.segments) + 1])
        values = pair.values_at(alpha, [t])[0]
    out = dict(zip(first.channels, values.tolist(), strict=True))
    for sweep, v in sweeps:
        out.update({c: v for c in sweep.channels})
    return t, out


def continuum_step_tracks(
    first: str,
    second: str | None,
    context: str,
    alpha: float,
    settings: Settings,
    sweeps: Sequence[tuple[str, float]] = (),
) -> Tracks:
    """The tracks of one continuum step (for a batch runner, one call per step).

    Parameters
    ----------
    first, second : consonants, shorthand letters or ARPAbet (``"b"``, ``"TH"``); ``second``
        None for a sweep of the first token alone (then ``alpha`` must be 0).
    context : ``"a_a"``, ``"i_u"`` ...: the vowels before and after.
    alpha : 0 (the first token, value for value) .. 1 (the second).
    settings : its ``fps``, ``method`` and ``rate`` make the endpoint tokens.
    sweeps : (dimension name, value) pairs, e.g. ``[("lip_rounding", 0.5)]``.

    Returns
    -------
    Tracks at ``settings.fps``, one row per frame.
    """
    ctx = parse_context(context)
    a = phoneme(first, False, "first consonant")
    tr_a = token_tracks(token_text(ctx, a), settings.fps, settings.method, settings.rate)
    pair = None
    if second is not None:
        b = phoneme(second, False, "second consonant")
        pair = Pair(
            tr_a, token_tracks(token_text(ctx, b), settings.fps, settings.method, settings.rate)
        )
    elif alpha != 0.0:
        raise LipstimError(f"alpha {alpha} needs a second consonant to move towards")
    channels = track_channels()
    settled = [
        (make_sweep(name, float(v), float(v), channels, where=f"sweep {name}"), float(v))
        for name, v in sweeps
    ]
    return _tracks(tr_a, pair, alpha if pair else None, settled)


# --- planning -------------------------------------------------------------------------------
def parse_steps(text: str | int | Sequence[int], n_axes: int) -> tuple[int, ...]:
    """``"7"`` -> (7,) * n_axes; ``"5x3"`` -> (5, 3) (one count per axis, each >= 2)."""
    if isinstance(text, int):
        counts = [text]
    elif isinstance(text, str):
        try:
            counts = [int(v) for v in text.lower().split("x")]
        except ValueError:
            raise LipstimError(f"--steps '{text}' must be N or NxM, e.g. 7 or 5x3") from None
    else:
        counts = [int(v) for v in text]
    if len(counts) == 1:
        counts = counts * n_axes
    if len(counts) != n_axes:
        raise LipstimError(
            f"--steps {'x'.join(map(str, counts))} gives {len(counts)} axes but the continuum "
            f"has {n_axes}; give one count per axis or a single count"
        )
    if any(c < 2 for c in counts):
        raise LipstimError(f"--steps {'x'.join(map(str, counts))}: each axis needs at least 2")
    for c in counts:
        check_count(c, MAX_STEPS_PER_AXIS, "--steps on one axis")
    check_count(math.prod(counts), MAX_STEPS, f"--steps {'x'.join(map(str, counts))} in all")
    return tuple(counts)


def plan_continuum(
    first: str,
    second: str | None,
    out_dir: str | Path,
    settings: Settings,
    context: str = "a_a",
    steps: str | int | Sequence[int] = 7,
    spacing: str = "linear",
    sweeps: Sequence[str] = (),
    face=None,
) -> Continuum:
    """Every step of a continuum, named, with its alpha and sweep values (see the module
    docstring).  Errors (an unknown consonant, sweep, spacing; a non-monotone metric) come
    before anything renders.  ``face`` poses the metric spacing (default: ``settings.face``).
    """
    ctx = parse_context(context)
    a = phoneme(first, False, "first consonant")
    b = phoneme(second, False, "second consonant") if second is not None else None
    if b is not None and b == a:
        raise LipstimError(f"the two consonants are the same ({first}, {second})")
    channels = track_channels()
    parsed = [parse_sweep(s, channels) for s in sweeps]
    n_axes = (b is not None) + len(parsed)
    if n_axes == 0:
        raise LipstimError("give a second consonant (lipstim continuum b d) or a --sweep")
    if n_axes > MAX_AXES:
        raise LipstimError(
            f"{n_axes} axes; a continuum has at most {MAX_AXES} (two consonants and one "
            "--sweep, or one consonant and two --sweep)"
        )
    if len({s.name for s in parsed}) != len(parsed):
        raise LipstimError("the same --sweep is given twice")
    counts = parse_steps(steps, n_axes)
    s = settings
    tr_a = token_tracks(token_text(ctx, a), s.fps, s.method, s.rate)
    tr_b = token_tracks(token_text(ctx, b), s.fps, s.method, s.rate) if b is not None else None
    pair = Pair(tr_a, tr_b) if tr_b is not None else None
    if face is None and spacing != "linear":
        from stimuli.face.loader import load_face

        face = load_face(s.face)
    axes = []
    kinds = (["consonant"] if b is not None else []) + ["sweep"] * len(parsed)
    for i, kind in enumerate(kinds):
        sweep = parsed[i - (b is not None)] if kind == "sweep" else None
        if i == 0:
            if sweep is None:

                def pose_at(p, pair=pair):
                    return _release(tr_a, pair, p, ())[1]
            else:

                def pose_at(p, sweep=sweep):
                    return _release(tr_a, None, None, [(sweep, sweep.value(p))])[1]

            spaced = space(spacing, counts[i], pose_at, face)
        else:
            spaced = linear(counts[i])
        tag = "s" if kind == "consonant" else SWEEP_TAGS[i - (b is not None)]
        axes.append(Axis(kind, tag, spaced, sweep))
    stem = token_name(ctx, a) + (f"-{token_name(ctx, b)}" if b is not None else "")
    out_dir = Path(out_dir)
    plan_steps = []
    for index in _grid(counts):
        tags = "".join(
            f"_{ax.tag}{k + 1:0{len(str(ax.steps))}d}" for ax, k in zip(axes, index, strict=True)
        )
        alpha = axes[0].value(index[0]) if b is not None else None
        swept = tuple(
            (ax.sweep, ax.value(k)) for ax, k in zip(axes, index, strict=True) if ax.sweep
        )
        name = stem + tags
        plan_steps.append(Step(name, out_dir / f"{name}.mp4", index, alpha, swept))
    return Continuum(ctx, a, b, stem, tr_a, tr_b, tuple(axes), tuple(plan_steps), out_dir, s)


def _grid(counts: tuple[int, ...]) -> list[tuple[int, ...]]:
    """Every index tuple, the first axis slowest."""
    out = [()]
    for n in counts:
        out = [(*head, k) for head in out for k in range(n)]
    return out


# --- records --------------------------------------------------------------------------------
def step_tracks(plan: Continuum, step: Step) -> Tracks:
    """A planned step's tracks."""
    return _tracks(plan.first_tracks, plan.pair, step.alpha, step.sweeps)


def _at_release(plan: Continuum, step: Step, face) -> tuple[float, dict]:
    t, values = _release(plan.first_tracks, plan.pair, step.alpha, step.sweeps)
    posed = face.pose(values)
    return t, {m.key: round(float(m.measure(face, posed)), 6) for m in metrics().values()}


def _labels_from(step: Step) -> str:
    return "first" if step.alpha is None or step.alpha < 0.5 else "second"


def step_record(plan: Continuum, step: Step, face, lead_in_s: float = 0.0) -> dict:
    """The sidecar's ``continuum`` record of one step."""
    t, measured = _at_release(plan, step, face)
    first = {"consonant": plan.first.symbol, "input": plan.text(plan.first)}
    second = None
    if plan.second is not None:
        second = {"consonant": plan.second.symbol, "input": plan.text(plan.second)}
    return {
        "format": FORMAT,
        "set": plan.stem,
        "context": plan.context.spelled,
        "first": first,
        "second": second,
        "method": plan.settings.method,
        "speaking_rate": plan.settings.rate,
        "axes": [ax.record() for ax in plan.axes],
        "index": {ax.tag: k + 1 for ax, k in zip(plan.axes, step.index, strict=True)},
        "alpha": step.alpha,
        "sweeps": {s.name: v for s, v in step.sweeps},
        "labels_from": _labels_from(step),
        "pure_token": step.pure_token,
        "release_s": round(t + lead_in_s, 6),
        "at_release": measured,
        "blending": "track space: each endpoint time-warped onto the step's interpolated "
        "segment boundaries, then (1 - alpha) * first + alpha * second; see docs/designs.md",
    }


def _columns(plan: Continuum, step: Step) -> dict:
    cols = {"continuum": plan.stem}
    sweep_no = 0
    for ax, k in zip(plan.axes, step.index, strict=True):
        if ax.kind == "consonant":
            cols.update(step=k + 1, alpha=ax.value(k))
        else:
            sweep_no += 1
            prefix = "sweep" if sweep_no == 1 else f"sweep{sweep_no}"
            cols.update({prefix: ax.sweep.name, f"{prefix}_step": k + 1, f"{prefix}_value": ax.value(k)})  # fmt: skip
    first_axis = plan.axes[0].spacing
    if first_axis.metric is not None:
        cols.update(metric=first_axis.metric, metric_value=first_axis.values[step.index[0]])
    return cols


def design_record(plan: Continuum, step: Step) -> dict:
    """The sidecar's ``design`` record (what the trial lists read)."""
    labelled = plan.first if _labels_from(step) == "first" else plan.second
    return {
        "set": "continuum",
        "token": step.name,
        "consonant": labelled.name,
        "vowel": plan.context.vowel,
        "repetition": 1,
        "columns": [[k, v] for k, v in _columns(plan, step).items()],
    }


def input_label(plan: Continuum, step: Step) -> str:
    parts = []
    if plan.second is not None:
        parts.append(f"{plan.text(plan.first)} -> {plan.text(plan.second)} alpha {step.alpha!r}")
    else:
        parts.append(plan.text(plan.first))
    parts += [f"{s.name}={v!r}" for s, v in step.sweeps]
    return "continuum " + ", ".join(parts)


# --- rendering ------------------------------------------------------------------------------


def render_step(
    plan: Continuum,
    step: Step,
    out: str | Path,
    settings: Settings,
    face,
    progress: Callable[[int, int], None] | None = None,
) -> dict:
    """Render one planned step to ``out`` (``.mp4``, with its sidecar, tracks and TextGrid)
    and annotate its sidecar with the ``continuum`` and ``design`` records; returns the
    sidecar.  ``settings`` must make the plan's tracks
    (its fps); the rest (view, size, audio ...) is this stimulus's own (``lipstim batch``
    renders each step with the settings of its design row)."""
    out = Path(out)
    sidecar = render_stimulus(
        step_tracks(plan, step), out, settings, face=face, progress=progress,
        input_label=input_label(plan, step), blink_set=f"continuum {plan.stem}",
    )  # fmt: skip
    lead_in_s = float(Fraction(sidecar["lead_in_frames"]) / Fraction(sidecar["fps"]))
    sidecar["continuum"] = step_record(plan, step, face, lead_in_s)
    sidecar["design"] = design_record(plan, step)
    write_sidecar(out.with_suffix(".json"), sidecar)
    return sidecar


def write_plan(plan: Continuum) -> list[Path]:
    """Write ``continuum.json`` (the plan, and each rendered step's frame count and what the
    face measures at its release, read from its sidecar); returns the sidecar paths in step
    order."""
    paths, summary = [], []
    for step in plan.steps:
        path = step.out.with_suffix(".json")
        sidecar = json.loads(path.read_text(encoding="utf-8"))
        record = sidecar["continuum"]
        paths.append(path)
        summary.append(
            {
                "name": step.name,
                "video": step.out.name,
                "index": record["index"],
                "alpha": step.alpha,
                "sweeps": record["sweeps"],
                "frame_count": sidecar["frame_count"],
                "at_release": record["at_release"],
            }
        )
    write_atomic(
        plan.out_dir / "continuum.json",
        json.dumps(
            {
                "format": FORMAT,
                "set": plan.stem,
                "context": plan.context.spelled,
                "first": plan.text(plan.first),
                "second": plan.text(plan.second) if plan.second else None,
                "axes": [ax.record() for ax in plan.axes],
                "steps": summary,
            },
            indent=2,
        )
        + "\n",
    )
    return paths


def finish_continuum(plan: Continuum, sidecar_paths, lists: int = 0, seed: int = 0) -> dict:
    """Trial lists, validation report and review pages for a rendered continuum."""
    from stimuli.designs.sets.vcv_set import finish_set

    return finish_set(plan.out_dir, sidecar_paths, lists=lists, seed=seed)
