"""The design keys: how each value is checked, which Settings field it sets, how it names files.

:data:`PARAMS` is the one table from a design key (a factor, or a fixed setting) to a
:class:`~stimuli.designs.pipeline.stimulus.Settings` field.  To support a new setting in design files,
add one :class:`Param` row here.  Keys with no field build the input text (consonant, vowel,
text), choose a continuum step (``step``, ``sweep_step``, ``sweep2_step``:
:mod:`stimuli.batch.continua`), a McGurk pair and its speech (``visual_consonant``,
``audio_consonant``, ``align``, ``visual_timing``, ``voice``, ``recordings``:
:mod:`stimuli.batch.speech`) or, for ``degradation``, the chain applied to the rendered video
afterwards (:mod:`stimuli.batch.sources`).  A key whose field this version's ``Settings`` lacks is
accepted by the schema and refused, when used, with "not supported by this version".
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from stimuli.batch.sources import parse_audio, parse_degradation
from stimuli.batch.values import SAFE_PART, Bad
from visemes.datafiles import load_table
from visemes.errors import LipstimError

X264_PRESETS = (
    "ultrafast",
    "superfast",
    "veryfast",
    "faster",
    "fast",
    "medium",
    "slow",
    "slower",
    "veryslow",
)


@dataclass(frozen=True)
class Context:
    """What a value parser may need: the design file's folder (for relative face and audio
    paths) and the degradation chains named under ``[degradations]``."""

    base_dir: Path
    degradations: dict = field(default_factory=dict)  # name -> tuple of Specs
    steps: dict = field(default_factory=dict)  # step key -> the continuum axis's step count


@dataclass(frozen=True)
class Param:
    """One design key: how to check a value, which Settings field it sets, how it names files.

    ``field`` is the :class:`Settings` field (``None`` for the keys that build the input
    text); ``token`` turns a checked value into the text used for ``{key}`` in naming
    patterns; ``part`` is this key's piece of the default id when it varies.
    """

    key: str
    field: str | None
    parse: Callable[[Any, Context], Any]
    token: Callable[[Any], str]
    part: str


# --- value parsers ---------------------------------------------------------------------------


def _letters(vowels: bool) -> list[str]:
    from visemes.inventory import load_inventory
    from visemes.shorthand import shorthand_table

    inventory = load_inventory()
    return sorted(k for k, v in shorthand_table().items() if inventory[v].is_vowel == vowels)


def _string(value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise Bad(f"must be a non-empty string, got {value!r}")
    return value.strip()


def _choice(value: Any, allowed: list[str], what: str) -> str:
    text = _string(value)
    if text not in allowed:
        raise Bad(f"{text!r} is not a {what}; allowed: {', '.join(allowed)}")
    return text


def _number(value: Any, lo: float, hi: float) -> int | float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise Bad(f"must be a number in {lo:g}..{hi:g}, got {value!r}")
    if not lo <= value <= hi:
        raise Bad(f"{value:g} is outside the allowed range {lo:g}..{hi:g}")
    return value


def _consonant(value, ctx):
    return _choice(_string(value).lower(), _letters(vowels=False), "shorthand consonant")


def _vowel(value, ctx):
    return _choice(_string(value).lower(), _letters(vowels=True), "shorthand vowel")


def _text(value, ctx):
    from visemes.parse import segments_from_input

    text = _string(value)
    try:
        segments_from_input(text)
    except LipstimError as exc:
        raise Bad(f"{text!r} cannot be read: {exc}") from None
    return text


def _render_preset(table: str, what: str) -> Callable[[Any, Context], str]:
    """A parser for a preset name of the shipped ``stimuli/render/data/TABLE.toml``."""

    def parse(value, ctx):
        return _choice(value, list(load_table("stimuli.render", table).section(table)), what)

    return parse


_view = _render_preset("views", "view")
_lighting = _render_preset("lights", "lighting preset")
_background = _render_preset("backgrounds", "background preset")
_detail = _render_preset("detail", "level of detail")


def _antialias(value, ctx):
    from stimuli.render.renderer import ANTIALIASING

    return _choice(value, list(ANTIALIASING), "anti-aliasing")


def _fps(value, ctx):
    from coarticulation.timebase import fps_string, parse_fps

    if isinstance(value, bool) or not isinstance(value, str | int | float):
        raise Bad(f'must be a frame rate such as 25, 30 or "30000/1001", got {value!r}')
    try:
        return fps_string(parse_fps(value))
    except LipstimError as exc:
        raise Bad(f'{exc} (write fractions in quotes: "30000/1001")') from None


def _fps_token(value: str) -> str:
    num, den = value.split("/")
    return num if den == "1" else f"{num}-{den}"


def _rate(value, ctx):
    return float(_number(value, 0.25, 4.0))


def _size(value, ctx):
    how = 'must be [WIDTH, HEIGHT] or "WIDTHxHEIGHT", both even, 16..8192'
    if isinstance(value, str):
        try:
            value = [int(v) for v in value.lower().split("x")]
        except ValueError:
            raise Bad(f"{how}, got {value!r}") from None
    if (
        not isinstance(value, list)
        or len(value) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    ):
        raise Bad(f"{how}, got {value!r}")
    w, h = value
    if not (16 <= w <= 8192 and 16 <= h <= 8192) or w % 2 or h % 2:
        raise Bad(f"{how} (H.264 yuv420p needs even sizes), got {w}x{h}")
    return (w, h)


def _offset(value, ctx):
    return _number(value, -10000, 10000)


def _lead(value, ctx):
    return float(_number(value, 0, 60000))


def _webm_crf(value, ctx):
    if isinstance(value, bool) or not isinstance(value, int):
        raise Bad(f"must be an integer 0..63, got {value!r}")
    return int(_number(value, 0, 63))


def _audio(value, ctx):
    return parse_audio(_string(value), ctx.base_dir)


def _step_of(key: str) -> Callable[[Any, Context], int]:
    """The parser of a continuum step key (``step``, ``sweep_step``, ``sweep2_step``): a
    whole number 1..N, N being that axis's count in ``[continuum] steps``."""

    def parse(value, ctx):
        if key not in ctx.steps:
            have = ", ".join(ctx.steps)
            raise Bad(
                f"{key} is a step of a continuum axis that this design does not have "
                + (f"(its step keys: {have})" if have else "(it has no [continuum] table)")
            )
        n = ctx.steps[key]
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= n:
            raise Bad(f"must be a step number 1..{n} (the continuum's steps), got {value!r}")
        return value

    return parse


def _voice(value, ctx):
    text = _string(value)
    if not SAFE_PART.match(text.replace("/", "-")):
        raise Bad(f"{text!r} is not a voice name such as en-us or mb-us1")
    return text


def _recordings(value, ctx):
    text = _string(value)
    path = Path(text)
    path = path if path.is_absolute() else ctx.base_dir / path
    if not path.is_dir():
        raise Bad(
            f"recordings folder {str(path)!r} does not exist (relative paths start at the "
            "design file's folder; it holds TOKEN.wav and TOKEN.TextGrid, e.g. aba.wav)"
        )
    return str(path.resolve())


def _align(value, ctx):
    from stimuli.designs.speech.speech_audio import ANCHORS

    return _choice(value, list(ANCHORS), "McGurk anchor")


def _visual_timing(value, ctx):
    from stimuli.designs.sets.mcgurk import VISUAL_TIMINGS

    return _choice(value, list(VISUAL_TIMINGS), "visual timing")


def _degradation(value, ctx):
    return parse_degradation(_string(value), ctx.degradations)


def _design_path(text: str, ctx, what: str, hint: str = "") -> str | None:
    """A table named by path in a design (``/`` in it, or ending in ``.toml``): resolved from
    the design file's folder and required to exist; None for a name."""
    if "/" not in text and not text.endswith(".toml"):
        return None
    path = Path(text)
    path = path if path.is_absolute() else ctx.base_dir / path
    if not path.is_file():
        raise Bad(
            f"{what} {str(path)!r} does not exist (relative paths start at the "
            f"design file's folder{hint})"
        )
    return str(path.resolve())


def _face(value, ctx):
    text = _string(value)
    if text.startswith("talker:"):
        from stimuli.face.talker import parse_spec

        try:
            return parse_spec(text).spec()
        except LipstimError as exc:
            raise Bad(str(exc)) from None
    path = _design_path(text, ctx, "face file")
    if path is not None:
        return path
    from stimuli.face.params import face_names

    return _choice(text, face_names(), "shipped face (or give a path to a .toml)")


def _method(value, ctx):
    from coarticulation.blending import methods

    return _choice(value, list(methods()), "blending method")


def _crf(value, ctx):
    if isinstance(value, bool) or not isinstance(value, int):
        raise Bad(f"must be an integer 0..51, got {value!r}")
    return int(_number(value, 0, 51))


def _preset(value, ctx):
    return _choice(value, list(X264_PRESETS), "x264 preset")


def _blinks(value, ctx):
    from coarticulation.blinks import MODES

    return _choice(value, list(MODES), "blinks mode")


def _blink_guard(value, ctx):
    from coarticulation.blinks import MAX_GUARD_MS

    return float(_number(value, 0, MAX_GUARD_MS))


def _blink_seed(value, ctx):
    from coarticulation.blinks import MAX_SEED

    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= MAX_SEED:
        raise Bad(f"must be a whole number 0..2**63 - 1, got {value!r}")
    return value


def _blink_table(value, ctx):
    from coarticulation.blinks import load_blink_params

    text = _string(value)
    text = _design_path(text, ctx, "blink table", "; or name a shipped table: blinks") or text
    try:
        load_blink_params(text)
    except LipstimError as exc:
        raise Bad(str(exc)) from None
    return text


def _plain(value) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _expression(value, ctx):
    from stimuli.face.expressions import parse_expression

    try:
        return parse_expression(_string(value)).text()
    except LipstimError as exc:
        raise Bad(str(exc)) from None


def _expression_token(value: str) -> str:
    from stimuli.face.expressions import parse_expression

    return parse_expression(value).label()


def _face_token(value: str) -> str:
    if value.startswith("talker:"):  # a spec: too long and too odd for a file name
        return "talker-" + hashlib.sha256(value.encode()).hexdigest()[:8]
    return Path(value).stem if "/" in value else value


PARAMS: tuple[Param, ...] = (
    Param("consonant", None, _consonant, str, "{vcv}"),
    Param("vowel", None, _vowel, str, "{vcv}"),
    Param("text", None, _text, lambda t: t.replace("/", "").replace(" ", "-"), "{text}"),
    Param("view", "view", _view, str, "{view}"),
    Param("lighting", "lighting", _lighting, str, "{lighting}"),
    Param("background", "background", _background, str, "bg-{background}"),
    Param("antialias", "antialias", _antialias, str, "{antialias}"),
    Param("detail", "detail", _detail, str, "detail-{detail}"),
    Param("fps", "fps", _fps, _fps_token, "{fps}fps"),
    Param("rate", "rate", _rate, _plain, "rate{rate}"),
    Param("size", "size", _size, lambda s: f"{s[0]}x{s[1]}", "{size}"),
    Param("lead_in_ms", "lead_in_ms", _lead, _plain, "lead{lead_in_ms}ms"),
    Param("lead_out_ms", "lead_out_ms", _lead, _plain, "tail{lead_out_ms}ms"),
    Param("audio", "audio", _audio, lambda a: Path(a).stem, "{audio}"),
    Param("audio_offset_ms", "audio_offset_ms", _offset, _plain, "av{audio_offset_ms}ms"),
    Param("degradation", None, _degradation, str, "{degradation}"),
    Param("face", "face", _face, _face_token, "{face}"),
    Param("method", "method", _method, str, "{method}"),
    Param("crf", "crf", _crf, str, "crf{crf}"),
    Param("preset", "preset", _preset, str, "{preset}"),
    Param("webm_crf", "webm_crf", _webm_crf, str, "vp9crf{webm_crf}"),
    Param("blinks", "blinks", _blinks, str, "blinks-{blinks}"),
    Param("blink_guard_ms", "blink_guard_ms", _blink_guard, _plain, "guard{blink_guard_ms}ms"),
    Param("blink_seed", "blink_seed", _blink_seed, str, "bseed{blink_seed}"),
    Param("blink_table", "blink_table", _blink_table, _face_token, "{blink_table}"),
    Param("expression", "expression", _expression, _expression_token, "{expression}"),
    Param("step", None, _step_of("step"), str, "s{step}"),
    Param("sweep_step", None, _step_of("sweep_step"), str, "w{sweep_step}"),
    Param("sweep2_step", None, _step_of("sweep2_step"), str, "x{sweep2_step}"),
    Param("visual_consonant", None, _consonant, str, "V{visual_consonant}"),
    Param("audio_consonant", None, _consonant, str, "A{audio_consonant}"),
    Param("align", None, _align, str, "{align}"),
    Param("visual_timing", None, _visual_timing, str, "vt-{visual_timing}"),
    Param("voice", None, _voice, str, "{voice}"),
    Param("recordings", None, _recordings, lambda p: Path(p).name, "{recordings}"),
)
STEP_KEYS = ("step", "sweep_step", "sweep2_step")  # one per continuum axis, in axis order


def params() -> dict[str, Param]:
    """The design keys by name (a fresh dict)."""
    return {p.key: p for p in PARAMS}
