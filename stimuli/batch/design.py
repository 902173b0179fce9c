"""Experiment design files (TOML): factors and levels, fixed settings, exclusions, naming, outputs.

A design expands into a list of :class:`StimulusSpec`, one per combination of factor levels
that no ``[[exclude]]`` table removes, in a fixed order (the first factor written varies
slowest).  Every stimulus has an id made from its levels by ``[naming] id``; the same design
always gives the same ids.  Nothing in a design is executed: values are checked against the
table :data:`stimuli.batch.params.PARAMS`, which is also the one place that maps a design key
to a :class:`~stimuli.designs.pipeline.stimulus.Settings` field.

A row says a VCV token (``consonant``, ``vowel``) or any input (``text``), or is a continuum
step (a ``[continuum]`` table and its ``step`` keys: :mod:`stimuli.batch.continua`) or a
McGurk pair (``visual_consonant``, ``audio_consonant``: :mod:`stimuli.batch.speech`).  A
speech source as ``audio`` (``espeak``, ``mbrola``, ``recording``) times each token by its
own speech.  Those rows carry a recipe (:mod:`stimuli.batch.recipes`) that the worker renders.

See ``stimuli/batch/data/example.toml`` (``lipstim batch --example``) and ``docs/batch.md``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from stimuli.batch.continua import check_step_keys, read_continuum
from stimuli.batch.params import PARAMS, STEP_KEYS, Context, params
from stimuli.batch.sources import NONE, chain_of, check_wav, read_chains
from stimuli.batch.spec import StimulusSpec
from stimuli.batch.speech import PAIR_KEYS, SpeechReader, is_source, pair_name, where_of
from stimuli.batch.values import SAFE_PART, Bad
from stimuli.designs.pipeline.stimulus import Settings
from visemes.datafiles import DataTable, load_table
from visemes.errors import LipstimError
from visemes.limits import MAX_LISTS, MAX_STIMULI

SECTIONS = (
    "experiment", "factors", "settings", "degradations", "continuum", "exclude", "naming",
    "outputs",
)  # fmt: skip
# design keys that build the input text (the default id's head holds them)
SPEECH = ("consonant", "vowel", "text", *PAIR_KEYS, *STEP_KEYS)
PLACEHOLDER = re.compile(r"\{([^{}]*)\}")
VIDEO_FORMATS = ("mp4",)  # every stimulus has its H.264 MP4; WebM is outputs.webm
OUTPUTS = ("video", "webm", "frames", "audio", "trial_lists")
RESERVED_IDS = ("batch-report", "batch-design")


def settings_fields() -> set[str]:
    """The fields of this version's :class:`Settings`."""
    return {f.name for f in dataclasses.fields(Settings)}


# --- the expanded design ---------------------------------------------------------------------


@dataclass(frozen=True)
class Design:
    """A checked, expanded design file."""

    origin: str
    sha256: str
    raw: bytes
    name: str
    description: str
    factors: dict[str, list]
    fixed: dict[str, Any]
    stimuli: list[StimulusSpec]
    excluded: int
    video: str
    trial_lists: bool | dict  # False, True (hook defaults) or the hook's options
    chains: dict = dataclasses.field(default_factory=dict)  # [degradations]: name -> Specs


def _tokens(spec_values: Mapping[str, Any], index: int, total: int) -> dict[str, str]:
    table = params()
    out = {key: table[key].token(v) for key, v in spec_values.items() if key in table}
    if "consonant" in spec_values:
        vowel = spec_values.get("vowel", "a")
        out["vcv"] = f"{vowel}{spec_values['consonant']}{vowel}"
        out.setdefault("vowel", vowel)
    out["index"] = str(index).zfill(len(str(total)))
    return {k: re.sub(r"[^A-Za-z0-9._+-]+", "-", v) or "x" for k, v in out.items()}


def _fill(table: DataTable, key: str, pattern: str, tokens: dict[str, str]) -> str:
    def sub(m):
        name = m.group(1)
        if name not in tokens:
            raise table.error(
                key,
                f"unknown placeholder {{{name}}}; allowed: "
                + ", ".join("{" + t + "}" for t in sorted(tokens)),
            )
        return tokens[name]

    return PLACEHOLDER.sub(sub, pattern)


def _defaults(ctx: Context, fields: set[str]) -> dict[str, Any]:
    """The checked value of every design key that has a Settings default (for placeholders)."""
    base = Settings()
    out = {}
    for p in PARAMS:
        if p.field is not None and p.field in fields:
            try:
                out[p.key] = p.parse(getattr(base, p.field), ctx)
            except Bad:
                continue
    out["degradation"] = NONE
    return out


def _default_id(factors: dict[str, list], fixed: dict[str, Any], head: str) -> str:
    table = params()
    parts = [head] + [
        table[k].part for k, levels in factors.items() if k not in SPEECH and len(levels) > 1
    ]
    return "_".join(parts)


def _check_trial_list_options(table: DataTable, options: Mapping[str, Any]) -> None:
    from stimuli.batch import hooks

    if (hooks.HOOK_MODULE, hooks.HOOK_FUNCTION) != hooks.DEFAULT_HOOK:
        return  # another writer: its options are its own
    for key, value in options.items():
        where = f"outputs.trial_lists.{key}"
        if key not in hooks.TRIAL_LIST_OPTIONS:
            raise table.error(
                where, f"unknown option; allowed: {', '.join(hooks.TRIAL_LIST_OPTIONS)}"
            )
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise table.error(where, f"must be a whole number >= 0, got {value!r}")
        if key == "lists" and value > MAX_LISTS:
            raise table.error(where, f"{value} lists is more than the {MAX_LISTS} lipstim allows "
                                     "(docs/limits.md)")  # fmt: skip


def _check_outputs(table: DataTable, outputs: Mapping[str, Any]):
    """``[outputs]`` -> (video format, Settings overrides, audio switch, trial-list option).

    The audio switch is True, False or None (not given: on when an audio file is given)."""
    from stimuli.encode.frames import FORMATS

    for key in outputs:
        if key == "degradations":
            raise table.error(
                "outputs.degradations",
                "degradations are a factor: write degradation = [...] under [factors] instead",
            )
        if key not in OUTPUTS:
            raise table.error(f"outputs.{key}", f"unknown output; allowed: {', '.join(OUTPUTS)}")
    video = outputs.get("video", "mp4")
    if video not in VIDEO_FORMATS:
        hint = " (for WebM write webm = true: it comes beside the MP4)" if video == "webm" else ""
        raise table.error(
            "outputs.video",
            f"{video!r} is not supported; allowed: {', '.join(VIDEO_FORMATS)}{hint}",
        )
    overrides: dict[str, Any] = {}
    webm = outputs.get("webm", False)
    if not isinstance(webm, bool):
        raise table.error("outputs.webm", f"must be true or false, got {webm!r}")
    if webm:
        overrides["webm"] = True
    frames = outputs.get("frames", False)
    allowed = "false, true (png8), " + ", ".join(FORMATS)
    if frames is True or frames == "png":
        overrides["frames"] = "png8"
    elif isinstance(frames, str) and frames in FORMATS:
        overrides["frames"] = frames
    elif frames is not False:
        raise table.error("outputs.frames", f"{frames!r} is not a frame format; allowed: {allowed}")
    audio = outputs.get("audio")
    if audio is not None and not isinstance(audio, bool):
        raise table.error("outputs.audio", f"must be true or false, got {audio!r}")
    trial_lists = outputs.get("trial_lists", True)
    if not isinstance(trial_lists, bool | Mapping):
        raise table.error("outputs.trial_lists", "must be true, false or a table of options")
    if trial_lists is not True and trial_lists is not False:
        trial_lists = dict(trial_lists)
        _check_trial_list_options(table, trial_lists)
    if outputs.get("trial_lists") not in (None, False):
        from stimuli.batch.hooks import trial_list_writer

        if trial_list_writer() is None:
            raise table.error(
                "outputs.trial_lists",
                "trial lists are not supported by this version (no "
                "trial-list writer); remove the key or set it to false",
            )
    return video, overrides, audio, trial_lists


def _check_audio(table: DataTable, factors, fixed, switch: bool | None) -> bool:
    """Whether the design has audio; refuses contradictions (file and key cited)."""
    given = "audio" in factors or "audio" in fixed
    if switch is True and not given:
        raise table.error(
            "outputs.audio",
            'audio = true needs audio: write audio = "speech.wav" (a WAV file) or audio = '
            '"espeak" (speech synthesis) under [settings], or audio = [...] under [factors]',
        )
    if switch is False and given:
        raise table.error(
            "outputs.audio", "is false but the design gives an audio file; remove one of them"
        )
    if not given:
        for where, keys in (("factors", factors), ("settings", fixed)):
            if "audio_offset_ms" in keys:
                raise table.error(
                    f"{where}.audio_offset_ms",
                    'offsets need audio: write audio = "speech.wav" under [settings] (a mono '
                    '16-bit WAV, relative to the design file) or audio = "espeak"',
                )
    return given


def _levels(table: DataTable, where: str, key: str, value: Any, ctx: Context) -> Any:
    table_of = params()
    try:
        return table_of[key].parse(value, ctx)
    except Bad as exc:
        raise table.error(where, str(exc)) from None


def _check_tokens(table: DataTable, factors, fixed, continuum, reader) -> str:
    """What each stimulus says must be given one way; returns the default id's head."""

    def has(k):
        return k in factors or k in fixed

    if continuum is not None:
        for k in ("consonant", "text", *PAIR_KEYS):
            if has(k):
                raise table.error(
                    where_of(k, factors, fixed),
                    f"a continuum design's tokens are [continuum] from and to; remove {k}",
                )
        if continuum.context is not None and has("vowel"):
            raise table.error(
                where_of("vowel", factors, fixed),
                "[continuum] context sets the vowels; remove vowel or continuum.context",
            )
        return "{continuum}"
    if reader.mcgurk:
        return "{mcgurk}"
    if has("text"):
        for k in ("consonant", "vowel"):
            if has(k):
                raise table.error(k, "give either text or consonant (with vowel), not both")
        return "{text}"
    if not has("consonant"):
        raise table.error(
            "factors",
            "the design needs a consonant factor (VCV tokens), a text factor, "
            "visual_consonant and audio_consonant (McGurk pairs) or a [continuum] table",
        )
    return "{vcv}"


def _text_of(values: Mapping[str, Any], settings_kwargs: dict, continuum, reader):
    """(input text, recipe or None, extra placeholders) of one design row; a spoken token's
    or McGurk pair's recipe is made later, once its id is known (for its errors)."""
    if continuum is not None:
        base = Settings(**{k: v for k, v in settings_kwargs.items() if k != "audio"})
        recipe, name = continuum.recipe(values, base)
        return recipe.label, recipe, {"continuum": name}
    if reader.mcgurk:
        name, label = pair_name(values)
        return label, None, {"mcgurk": name}
    if "text" in values:
        return values["text"], None, {}
    vowel = values.get("vowel", "a")
    return f"{vowel}/{values['consonant']}/{vowel}", None, {}


def load_design(path: str | Path) -> Design:
    """Read, check and expand a design file.

    Raises :class:`LipstimError` citing the file and key, with the allowed values, for any
    unknown section, key, factor, level, placeholder or output, and for duplicate ids.
    """
    path = Path(path)
    table = load_table("stimuli.batch", path)
    raw = path.read_bytes() if path.is_file() else b""
    data = table.data
    keys = params()
    fields = settings_fields()
    for section in data:
        if section not in SECTIONS:
            raise table.error(section, f"unknown section; allowed: {', '.join(SECTIONS)}")
    chains = read_chains(table, data.get("degradations"))
    continuum = read_continuum(table, data.get("continuum"))
    ctx = Context(path.resolve().parent, chains, continuum.steps if continuum else {})
    for section in ("experiment", "factors", "settings", "naming", "outputs"):
        if section in data and not isinstance(data[section], Mapping):
            raise table.error(section, "must be a table, e.g. [" + section + "]")
    experiment = data.get("experiment", {})
    for key in experiment:
        if key not in ("name", "description"):
            raise table.error(f"experiment.{key}", "unknown key; allowed: name, description")
    name = experiment.get("name", path.stem)
    if not isinstance(name, str):
        raise table.error("experiment.name", "must be a string")

    def check_key(where: str, key: str) -> None:
        if key not in keys:
            raise table.error(where, f"unknown factor or setting; allowed: {', '.join(keys)}")
        field = keys[key].field
        if field is not None and field not in fields:
            raise table.error(
                where,
                f"factor {key} is not supported by this version of lipstim (its renderer has "
                f"no '{field}' setting); remove it or update lipstim",
            )

    factors: dict[str, list] = {}
    for key, value in data.get("factors", {}).items():
        where = f"factors.{key}"
        check_key(where, key)
        if key in STEP_KEYS and value == "all" and key in ctx.steps:
            value = list(range(1, ctx.steps[key] + 1))  # every step of that axis
        if not isinstance(value, list) or not value:
            raise table.error(where, f"must be a non-empty list of levels, e.g. {key} = [...]")
        levels = [_levels(table, f"{where}[{i}]", key, v, ctx) for i, v in enumerate(value)]
        for i, level in enumerate(levels):
            if level in levels[:i]:
                raise table.error(f"{where}[{i}]", f"level {value[i]!r} is listed twice")
        factors[key] = levels
    fixed: dict[str, Any] = {}
    for key, value in data.get("settings", {}).items():
        where = f"settings.{key}"
        check_key(where, key)
        if key in factors:
            raise table.error(where, f"{key} is also a factor; keep it in one place")
        if key in STEP_KEYS and value == "all":
            raise table.error(where, f'a setting is one step; write {key} = "all" under [factors]')
        fixed[key] = _levels(table, where, key, value, ctx)
    reader = SpeechReader(table, factors, fixed)
    head = _check_tokens(table, factors, fixed, continuum, reader)
    check_step_keys(table, continuum, factors, fixed)
    reader.check_keys(continuum is not None)

    exclusions = data.get("exclude", [])
    if not isinstance(exclusions, list):
        raise table.error("exclude", "must be an array of tables: [[exclude]]")
    rules = []
    for i, rule in enumerate(exclusions):
        if not isinstance(rule, Mapping) or not rule:
            raise table.error(f"exclude[{i}]", "must be a table of factor = level(s)")
        checked = {}
        for key, value in rule.items():
            where = f"exclude[{i}].{key}"
            if key not in factors:
                raise table.error(
                    where, f"not a factor of this design; factors: {', '.join(factors)}"
                )
            values = value if isinstance(value, list) else [value]
            levels = [_levels(table, where, key, v, ctx) for v in values]
            for v, level in zip(values, levels, strict=True):
                if level not in factors[key]:
                    raise table.error(
                        where, f"{v!r} is not a level of {key}; levels: {factors[key]}"
                    )
            checked[key] = levels
        rules.append(checked)

    naming = data.get("naming", {})
    for key in naming:
        if key not in ("id", "folder"):
            raise table.error(f"naming.{key}", "unknown key; allowed: id, folder")
    id_pattern = naming.get("id", _default_id(factors, fixed, head))
    folder_pattern = naming.get("folder", "")
    for key, pattern in (("naming.id", id_pattern), ("naming.folder", folder_pattern)):
        if not isinstance(pattern, str):
            raise table.error(key, 'must be a string pattern such as "{vcv}_{view}"')
    outputs = data.get("outputs", {})
    if not isinstance(outputs, Mapping):
        raise table.error("outputs", "must be a table, e.g. [outputs]")
    video, overrides, audio_switch, trial_lists = _check_outputs(table, outputs)
    _check_audio(table, factors, fixed, audio_switch)

    defaults = _defaults(ctx, fields)
    size = math.prod(len(v) for v in factors.values())
    if size > MAX_STIMULI:  # before the product is made
        raise table.error("factors", f"the factors make {size} stimuli, more than the "
                                     f"{MAX_STIMULI} lipstim allows in one design "
                                     "(docs/limits.md); split the design into several files")  # fmt: skip
    combos = [
        dict(zip(factors, values, strict=True)) for values in itertools.product(*factors.values())
    ]
    kept = [c for c in combos if not any(all(c[k] in v for k, v in r.items()) for r in rules)]
    if not kept:
        raise table.error("exclude", "excludes every stimulus; nothing is left to render")
    stimuli: list[StimulusSpec] = []
    seen: dict[str, dict] = {}
    for index, levels in enumerate(kept, start=1):
        values = {**fixed, **levels}
        settings_kwargs = {keys[k].field: v for k, v in values.items() if keys[k].field}
        spoken = is_source(values.get("audio"))
        if spoken:  # the speech is made by the recipe, not read from a file
            del settings_kwargs["audio"]
        text, recipe, extra = _text_of(values, settings_kwargs, continuum, reader)
        tokens = _tokens({**defaults, **values}, index, len(kept)) | extra
        sid = _fill(table, "naming.id", id_pattern, tokens)
        if not SAFE_PART.match(sid) or sid in RESERVED_IDS or len(sid) > 120:
            raise table.error(
                "naming.id",
                f"gives {sid!r}, which is not a file name of letters, digits and . _ + - "
                f"(not starting with . or -, at most 120 characters, not {' or '.join(RESERVED_IDS)})",
            )
        folder = _fill(table, "naming.folder", folder_pattern, tokens).strip("/")
        if folder and (
            folder_pattern.startswith("/")
            or not all(SAFE_PART.match(p) for p in folder.split("/"))
            or any(p.startswith(".") for p in folder.split("/"))
        ):
            raise table.error(
                "naming.folder",
                f"gives {folder!r}; folders must be relative names of letters, digits and "
                "_ + - (no absolute paths, no '..', no hidden folders)",
            )
        if sid in seen:
            differ = [k for k in levels if levels[k] != seen[sid][k]]
            raise table.error(
                "naming.id",
                f"gives the same id {sid!r} to two stimuli that differ in "
                f"{', '.join(differ)}; add "
                + ", ".join("{" + k + "}" for k in differ)
                + " to the pattern",
            )
        seen[sid] = levels
        if not spoken and "{" in values.get("audio", ""):  # a pattern: this stimulus's file
            where = where_of("audio", factors, fixed, values["audio"])
            wav = _fill(table, where, values["audio"], tokens)
            try:
                settings_kwargs["audio"] = check_wav(wav, ctx.base_dir)
            except LipstimError as exc:
                raise table.error(where, f"for {sid}: {exc}") from None
        settings = Settings(**{**settings_kwargs, **overrides})
        if spoken and reader.mcgurk:
            recipe = reader.pair(values, settings, sid)
        elif spoken:
            recipe = reader.spoken(text, values, settings, sid)
        level = values.get("degradation")
        chain = chain_of(level, chains)
        condition = level if chain else None
        stimuli.append(StimulusSpec(sid, folder, text, levels, settings, chain, condition, recipe))
    if overrides.get("frames") and all(s.degradation for s in stimuli):
        raise table.error(
            "outputs.frames",
            "every stimulus of this design is degraded, and degraded versions get no frames; "
            'add the "none" degradation level or set frames = false',
        )
    return Design(
        origin=table.origin,
        sha256=hashlib.sha256(raw).hexdigest(),
        raw=raw,
        name=name,
        description=str(experiment.get("description", "")),
        factors=factors,
        fixed=fixed,
        stimuli=stimuli,
        excluded=len(combos) - len(kept),
        video=video,
        trial_lists=trial_lists,
        chains=chains,
    )


def example_design() -> str:
    """The commented example design shipped with lipstim (``lipstim batch --example``)."""
    return resources.files("stimuli.batch").joinpath("data", "example.toml").read_text("utf-8")
