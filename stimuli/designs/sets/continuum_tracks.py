"""The tracks of a graded continuum: endpoint tokens, time-aligned blending, parameter sweeps.

A continuum between two consonants in one vowel context (``b`` and ``d`` in ``a_a``) is made
in **track space**, between the two pure tokens' tracks (``a/b/a`` and ``a/d/a``, computed
exactly as ``lipstim tracks`` computes them: :func:`coarticulation.blending.make_tracks` over
:func:`visemes.parse.segments_from_input`, with the same blending method, speaking rate and
frame rate).

**Time alignment.**  The two tokens may differ in segment durations and so in frame count
(``a/th/a`` is 20 ms longer than ``a/b/a``).  They have the same segments in the same order
(silence, vowel, consonant, vowel, silence), so step alpha is built on boundaries interpolated
segment by segment, ``b = (1 - alpha) * b_first + alpha * b_second`` (seconds, rounded to the
microsecond as every segment time is), with ``round((1 - alpha) * n_first + alpha * n_second)``
frames (half rounds up) and its last boundary at that frame count / fps.  A piecewise-linear
time warp on those boundaries maps each of the step's frame times into each endpoint's own
time; the endpoint's tracks are read there (linearly between its frames, its last frame held
beyond it) and blended linearly::

    step(t) = (1 - alpha) * first(w_first(t)) + alpha * second(w_second(t))

Alpha 0 and 1 are the pure tokens themselves, value for value (not recomputed through the
warp, where float rounding could move a value in its last bit).

**Phoneme labels.**  A step's segments have the interpolated times and the *labels of the
nearer endpoint*: the first's for alpha < 0.5, the second's for alpha >= 0.5 (so the
TextGrid, the events and the trial lists' ``consonant`` column name one endpoint); the
sidecar's ``continuum`` record holds the alpha and both endpoints.

**Sweeps** (``--sweep CHANNEL=LO:HI``) *set* one articulatory dimension to a value during the
consonant: every channel of the dimension follows

    c(t) = base(t) + w(t) * (value - base(t))

with w = 1 from the consonant's start to its end, easing to 0 (Parke's cosine ease, as the
``waters-parke`` blending joins keyframes) at the midpoints of the vowels on either side,
where ``waters-parke`` places the vowels' own keyframes; outside those midpoints the token is
unchanged.  A dimension is a track channel (``jaw_deg``, ``orbicularis_oris``), a bilateral
muscle name (``risorius`` = ``risorius_l`` and ``risorius_r``), or a named dimension from
``stimuli/designs/data/continuum.toml`` (``lip_rounding``, ...).  Values must lie in the
channels' ranges (``visemes/data/targets.toml``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from fractions import Fraction

import numpy as np

from coarticulation.timebase import frame_times
from coarticulation.tracks import Tracks
from visemes.errors import LipstimError
from visemes.segments import SILENCE, Segment

CONTEXT_EXAMPLE = "a_a (vowel before _ vowel after; also i_u, or ARPAbet AA_IY)"


# --- tokens -------------------------------------------------------------------------------
@dataclass(frozen=True)
class Phoneme:
    """One phoneme as the user named it: ARPAbet ``symbol`` and the ``name`` used in file
    names (its shorthand letters, else its ARPAbet symbol in lower case)."""

    symbol: str
    name: str
    shorthand: str | None


def phoneme(text: str, vowel: bool, where: str) -> Phoneme:
    """A consonant (``vowel=False``) or vowel by shorthand letters (``b``, ``th``, ``a``) or
    ARPAbet (``B``, ``TH``, ``AA``; a stress digit is ignored).  ``where`` names the
    argument for the error message."""
    from visemes.inventory import load_inventory
    from visemes.shorthand import shorthand_table

    inventory = load_inventory()
    table = shorthand_table()
    raw = text.strip()
    symbol = table.get(raw.lower())
    if symbol is None:
        bare = raw.upper().rstrip("012")
        symbol = bare if bare in inventory else None
    what = "vowel" if vowel else "consonant"
    valid = sorted(
        {k for k, s in table.items() if inventory[s].is_vowel == vowel}
        | {s for s, p in inventory.items() if p.is_vowel == vowel}
    )
    if symbol is None or symbol == SILENCE or inventory[symbol].is_vowel != vowel:
        raise LipstimError(
            f"{where} '{text}' is not a {what}; write shorthand letters or ARPAbet, one of: "
            f"{', '.join(valid)}"
        )
    return Phoneme(
        symbol, inventory[symbol].shorthand or symbol.lower(), inventory[symbol].shorthand
    )


@dataclass(frozen=True)
class Context:
    """The vowels before and after the consonant (``a_a``, ``i_u``)."""

    before: Phoneme
    after: Phoneme

    @property
    def spelled(self) -> str:
        return f"{self.before.name}_{self.after.name}"

    @property
    def vowel(self) -> str:
        """The trial lists' ``vowel``: ``a`` for ``a_a``, ``i_u`` when they differ."""
        return self.before.name if self.before == self.after else self.spelled


def parse_context(text: str) -> Context:
    """``"a_a"`` -> Context(AA, AA); ``"i_u"``, ``"AA_IY"`` likewise."""
    parts = str(text).split("_")
    if len(parts) != 2 or not all(p.strip() for p in parts):
        raise LipstimError(f"--context '{text}' must be VOWEL_VOWEL, e.g. {CONTEXT_EXAMPLE}")
    return Context(
        phoneme(parts[0], True, f"--context '{text}': vowel"),
        phoneme(parts[1], True, f"--context '{text}': vowel"),
    )


def token_text(context: Context, consonant: Phoneme) -> str:
    """The input of the pure token: ``"a/b/a"`` when all three have shorthand letters (what
    ``lipstim tracks a/b/a`` reads), else ARPAbet with stressed vowels (``"AE1 B AE1"``)."""
    parts = (context.before, consonant, context.after)
    if all(p.shorthand for p in parts):
        return "/".join(p.shorthand for p in parts)
    return f"{context.before.symbol}1 {consonant.symbol} {context.after.symbol}1"


def token_name(context: Context, consonant: Phoneme) -> str:
    """File-name stem of a token: ``aba`` (shorthand letters), ``ae-b-ae`` otherwise."""
    parts = (context.before, consonant, context.after)
    if all(p.shorthand for p in parts):
        return "".join(p.name for p in parts)
    return "-".join(p.name for p in parts)


def token_tracks(text: str, fps: str | Fraction, method: str, rate: float) -> Tracks:
    """A pure token's tracks, as ``lipstim tracks TEXT --fps --method --rate`` makes them."""
    from coarticulation.blending import make_tracks
    from visemes.parse import segments_from_input

    return make_tracks(segments_from_input(text, rate=rate), fps=fps, method=method)


def consonant_index(segments: Sequence[Segment]) -> int:
    """Index of the consonant of a V C V token's segments (the second non-silence one)."""
    speech = [i for i, s in enumerate(segments) if s.symbol != SILENCE]
    if len(speech) != 3:
        raise LipstimError(
            f"a continuum token must be vowel, consonant, vowel; got "
            f"{' '.join(s.label for s in segments)}"
        )
    return speech[1]


# --- time-aligned blending ------------------------------------------------------------------
def boundaries(tracks: Tracks) -> np.ndarray:
    """``(n_segments + 1,)`` float64 seconds: the segments' starts and the last end."""
    segs = tracks.segments
    return np.array([s.start for s in segs] + [segs[-1].end], dtype=np.float64)


def sample(tracks: Tracks, times: np.ndarray) -> np.ndarray:
    """``(len(times), n_channels)``: the tracks read at arbitrary times (seconds), linearly
    between frames, the first and last frames held outside them."""
    grid = tracks.times
    return np.stack([np.interp(times, grid, tracks.values[:, j]) for j in range(len(tracks.channels))], axis=1)  # fmt: skip


@dataclass(frozen=True)
class Pair:
    """The two endpoint tokens' tracks, checked to be blendable."""

    first: Tracks
    second: Tracks

    def __post_init__(self):
        a, b = self.first, self.second
        if a.fps != b.fps:
            raise LipstimError(f"the endpoints are at {a.fps} and {b.fps} fps; use one rate")
        if a.channels != b.channels:
            raise LipstimError(
                f"the endpoints have different channels ({', '.join(a.channels)} vs "
                f"{', '.join(b.channels)}); make both with the same rules table"
            )
        if len(a.segments) != len(b.segments) or not a.segments:
            raise LipstimError(
                f"the endpoints have {len(a.segments)} and {len(b.segments)} segments; a "
                "continuum needs the same segments in both (e.g. a/b/a and a/d/a)"
            )

    def frames(self, alpha: float) -> int:
        """The step's frame count: the endpoints' counts interpolated, half rounding up."""
        return math.floor((1 - alpha) * self.first.n_frames + alpha * self.second.n_frames + 0.5)

    def boundaries(self, alpha: float) -> np.ndarray:
        """The step's segment boundaries (seconds, to the microsecond); the last is the
        step's frame count / fps."""
        b = np.round((1 - alpha) * boundaries(self.first) + alpha * boundaries(self.second), 6)
        b[-1] = round(float(Fraction(self.frames(alpha)) / self.first.fps), 6)
        if np.any(np.diff(b) <= 0):
            raise LipstimError(f"alpha {alpha}: the interpolated segments do not follow in time")
        return b

    def values_at(self, alpha: float, times: np.ndarray) -> np.ndarray:
        """``(len(times), n_channels)``: step ``alpha``'s values at step times (seconds),
        through the time warp (at any time, not only at frames: the spacing metrics read the
        step at its consonant release)."""
        b = self.boundaries(alpha)
        times = np.asarray(times, dtype=np.float64)
        a_t = np.interp(times, b, boundaries(self.first))
        b_t = np.interp(times, b, boundaries(self.second))
        return (1 - alpha) * sample(self.first, a_t) + alpha * sample(self.second, b_t)

    def step(self, alpha: float) -> Tracks:
        """Step ``alpha`` (0 = first, 1 = second) as Tracks at the endpoints' fps.

        ``params`` record the alpha, the warp and both endpoints' own parameters."""
        if not 0.0 <= alpha <= 1.0:
            raise LipstimError(f"alpha {alpha} must be between 0 and 1")
        a, b = self.first, self.second
        label_from = a if alpha < 0.5 else b
        if alpha == 0.0:
            values, segments = a.values.copy(), list(a.segments)
        elif alpha == 1.0:
            values, segments = b.values.copy(), list(b.segments)
        else:
            n = self.frames(alpha)
            edges = self.boundaries(alpha).tolist()
            values = self.values_at(alpha, frame_times(n, a.fps))
            segments = [
                replace(s, start=edges[i], end=edges[i + 1])
                for i, s in enumerate(label_from.segments)
            ]
        params = {
            "continuum": {
                "alpha": alpha,
                "labels_from": "first" if label_from is a else "second",
                "time_warp": "piecewise linear on the segment boundaries, interpolated by alpha",
            },
            "first": a.params,
            "second": b.params,
        }
        return Tracks(a.fps, a.channels, values, segments, a.method, params)


# --- sweeps ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Sweep:
    """One swept dimension: ``name`` as given, the ``channels`` it sets, ``lo`` .. ``hi`` in
    ``unit``."""

    name: str
    channels: tuple[str, ...]
    lo: float
    hi: float
    unit: str

    def value(self, p: float) -> float:
        """The value at position ``p`` in [0, 1] along the sweep (p = 0: lo, 1: hi)."""
        return self.lo if p == 0.0 else self.hi if p == 1.0 else self.lo + p * (self.hi - self.lo)

    def record(self) -> dict:
        return {
            "name": self.name,
            "channels": list(self.channels),
            "lo": self.lo,
            "hi": self.hi,
            "unit": self.unit,
        }


def dimensions(channels: Sequence, table: str = "continuum") -> dict[str, tuple[str, ...]]:
    """Sweepable names -> channels: every channel, every bilateral muscle (``risorius``),
    and the named dimensions of ``stimuli/designs/data/continuum.toml``, checked against
    ``channels`` (:class:`visemes.targets.Channel` objects)."""
    from visemes.datafiles import load_table

    names = [c.name for c in channels]
    out = {n: (n,) for n in names}
    for n in names:
        if n.endswith("_l") and f"{n[:-2]}_r" in names:
            out[n[:-2]] = (n, f"{n[:-2]}_r")
    data = load_table("stimuli.designs", table)
    for key, spec in data.section("dimensions").items():
        where = f"dimensions.{key}"
        if not isinstance(spec, Mapping) or set(spec) - {"channels", "description"}:
            raise data.error(where, "must be a table with channels and description only")
        chans = spec.get("channels")
        if not isinstance(chans, list) or not chans or not all(isinstance(c, str) for c in chans):
            raise data.error(f"{where}.channels", "must be a non-empty list of channel names")
        unknown = [c for c in chans if c not in names]
        if unknown:
            raise data.error(
                f"{where}.channels", f"no channel {', '.join(unknown)}; valid: {', '.join(names)}"
            )
        if not isinstance(spec.get("description"), str):
            raise data.error(f"{where}.description", "missing; say what the dimension is")
        out[key] = tuple(chans)
    return out


def parse_sweep(text: str, channels: Sequence) -> Sweep:
    """``"lip_rounding=0:1"`` -> Sweep; ``channels`` are the tracks' Channel objects (with
    ranges).  An unknown name is an error listing the valid ones."""
    name, eq, span = str(text).partition("=")
    lo_s, colon, hi_s = span.partition(":")
    usage = f"--sweep '{text}' must be NAME=LO:HI, e.g. lip_rounding=0:1 or jaw_deg=4:14"
    if not (eq and colon and name.strip()):
        raise LipstimError(usage)
    try:
        lo, hi = float(lo_s), float(hi_s)
    except ValueError:
        raise LipstimError(usage) from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo == hi:
        raise LipstimError(f"--sweep '{text}': LO and HI must be two different finite numbers")
    return make_sweep(name.strip(), lo, hi, channels, where=f"--sweep '{text}'")


def make_sweep(name: str, lo: float, hi: float, channels: Sequence, where: str = "sweep") -> Sweep:
    """The Sweep of dimension ``name`` from ``lo`` to ``hi``, both checked against every
    channel's range."""
    dims = dimensions(channels)
    if name not in dims:
        raise LipstimError(f"{where}: no channel or dimension '{name}'; valid: {', '.join(dims)}")
    by_name = {c.name: c for c in channels}
    for c in dims[name]:
        ch = by_name[c]
        if not (ch.lo <= min(lo, hi) and max(lo, hi) <= ch.hi):
            raise LipstimError(
                f"{where}: {name} {lo:g}..{hi:g} is outside channel {c}'s range, "
                f"{ch.lo:g} to {ch.hi:g} {ch.unit}"
            )
    return Sweep(name, dims[name], lo, hi, by_name[dims[name][0]].unit)


def sweep_window(times: np.ndarray, segments: Sequence[Segment]) -> np.ndarray:
    """``(len(times),)`` weights in [0, 1]: 1 over the consonant, cosine ease to 0 at the
    midpoints of the segments before and after it."""
    c = consonant_index(segments)
    start, end = segments[c].start, segments[c].end
    before, after = segments[c - 1].midpoint, segments[c + 1].midpoint
    t = np.asarray(times, dtype=np.float64)
    w = np.zeros_like(t)
    w[(t >= start) & (t <= end)] = 1.0
    rise = (t > before) & (t < start)
    w[rise] = (1 - np.cos(np.pi * (t[rise] - before) / (start - before))) / 2
    fall = (t > end) & (t < after)
    w[fall] = (1 + np.cos(np.pi * (t[fall] - end) / (after - end))) / 2
    return w


def apply_sweeps(tracks: Tracks, settings: Sequence[tuple[Sweep, float]]) -> Tracks:
    """``tracks`` with each sweep's channels set to its value over the consonant (see the
    module docstring); ``params.sweeps`` records the values."""
    if not settings:
        return tracks
    values = tracks.values.copy()
    w = sweep_window(tracks.times, tracks.segments)
    for sweep, v in settings:
        for ch in sweep.channels:
            j = tracks.channels.index(ch)
            values[:, j] = values[:, j] + w * (v - values[:, j])
    params = {
        **tracks.params,
        "sweeps": [{**s.record(), "value": v} for s, v in settings],
        "sweep_window": "1 over the consonant, cosine ease to 0 at the neighbouring vowels' "
        "midpoints",
    }
    return Tracks(tracks.fps, tracks.channels, values, tracks.segments, tracks.method, params)
