"""What a design file names besides settings: degradation chains and audio WAV files.

**Degradations.**  A design names its degradation chains under ``[degradations]``, each a list
of specs applied in order, written as in ``lipstim degrade --apply`` (``"blur:sigma=3"``) or
as inline tables (``{ name = "blur", sigma = 3 }``)::

    [degradations]
    blur3 = ["blur:sigma=3"]
    mouth-noisy = ["oval", "noise:sigma=0.05,seed=1"]

A ``degradation`` level (a factor level, or the fixed setting) is ``"none"`` (the stimulus as
rendered), the name of such a chain, or one spec written inline (``"blur:sigma=6"``).  Every
spec is checked against ``stimuli/designs/data/degradations.toml``
(:mod:`stimuli.designs.video.degrade_specs`) when the design is read.

**Audio.**  ``audio = "aba.wav"`` is a mono 16-bit PCM WAV file, relative to the design
file's folder (or absolute: it is an input, and may be anywhere readable).  It may hold
naming placeholders (``"wav/{vcv}.wav"``), filled per stimulus.  It may instead name a
speech source, ``"espeak"``, ``"mbrola"`` or ``"recording"``
(:data:`stimuli.designs.speech.speech_audio.SOURCES`): each token is then timed by its own speech
(:mod:`stimuli.batch.speech`).
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

from stimuli.batch.values import SAFE_PART, Bad
from visemes.datafiles import DataTable
from visemes.errors import LipstimError

NONE = "none"
SECTION = "degradations"
SYNTHESIS = ("espeak-ng", "tts", "synthesis", "synth", "speech")  # near-misses of a source


# --- degradations ------------------------------------------------------------------------------


def _check_chain(specs: tuple) -> None:
    for i, spec in enumerate(specs[:-1]):
        if spec.name == "equalise":
            raise LipstimError(
                f"step {i + 1} ({spec}): equalise must come last, since it matches the "
                "statistics of what the others produce"
            )


def read_chains(table: DataTable, section: Any) -> dict[str, tuple]:
    """``[degradations]`` -> {name: tuple of checked :class:`~stimuli.designs.video.degrade_specs.Spec`}.

    Errors cite the file and key (``degradations.blur3[0]``) and say what is allowed.
    """
    from stimuli.designs.video.degrade_specs import make_spec, parse_spec

    if section is None:
        return {}
    if not isinstance(section, Mapping):
        raise table.error(SECTION, 'must be a table of NAME = ["spec", ...], e.g. [degradations]')
    chains = {}
    for name, steps in section.items():
        where = f"{SECTION}.{name}"
        if name == NONE:
            raise table.error(where, f"'{NONE}' is reserved for the undegraded stimulus")
        if not SAFE_PART.match(name):
            raise table.error(where, "a chain's name must be letters, digits and . _ + -")
        if isinstance(steps, str | Mapping):
            steps = [steps]
        if not isinstance(steps, list) or not steps:
            raise table.error(
                where, 'must be a non-empty list of specs, e.g. ["blur:sigma=3", "invert"]'
            )
        specs = []
        for i, step in enumerate(steps):
            key = f"{where}[{i}]"
            try:
                if isinstance(step, str):
                    specs.append(parse_spec(step))
                elif isinstance(step, Mapping) and isinstance(step.get("name"), str):
                    params = {k: v for k, v in step.items() if k != "name"}
                    specs.append(make_spec(step["name"], params, f"degradation '{step['name']}'"))
                else:
                    raise LipstimError(
                        'a step is a spec string ("blur:sigma=3") or a table with name = "..."'
                    )
            except LipstimError as exc:
                raise table.error(key, str(exc)) from None
        try:
            _check_chain(tuple(specs))
        except LipstimError as exc:
            raise table.error(where, str(exc)) from None
        chains[name] = tuple(specs)
    return chains


def parse_degradation(text: str, chains: Mapping[str, tuple]) -> str:
    """A ``degradation`` level: ``none``, a chain's name, or one inline spec (returned in its
    canonical form, ``blur:sigma=6``).  Raises ``Bad`` saying what is allowed."""
    from stimuli.designs.video.degrade_specs import parse_spec

    if text == NONE or text in chains:
        return text
    try:
        return str(parse_spec(text))
    except LipstimError as exc:
        named = ", ".join(chains) if chains else "none defined"
        raise Bad(
            f"{text!r} is not '{NONE}', a chain named under [{SECTION}] ({named}), nor a "
            f"degradation spec such as blur:sigma=3 ({exc})"
        ) from None


def chain_of(level: str | None, chains: Mapping[str, tuple]) -> tuple:
    """The specs of a level (``()`` for ``none`` or no level)."""
    from stimuli.designs.video.degrade_specs import parse_spec

    if level is None or level == NONE:
        return ()
    if level in chains:
        return chains[level]
    return (parse_spec(level),)


@lru_cache(maxsize=1)
def degradations_table_sha256() -> str:
    """sha256 of the shipped degradations table (its defaults shape every degraded video)."""
    data = resources.files("stimuli.designs").joinpath("data", "degradations.toml").read_bytes()
    return hashlib.sha256(data).hexdigest()


# --- audio -----------------------------------------------------------------------------------------


def parse_audio(text: str, base_dir: Path) -> str:
    """An ``audio`` value: a speech source's name (``espeak``, ``mbrola``, ``recording``),
    a WAV path (checked, made absolute), or a pattern with placeholders (checked per stimulus
    by :func:`check_wav`).  Raises ``Bad``."""
    from stimuli.designs.speech.speech_audio import SOURCES

    if text in SOURCES:
        return text
    sources = ", ".join(f'"{s}"' for s in SOURCES)
    if (
        text.lower() in SYNTHESIS
        or text.lower() in SOURCES
        or text.lower().startswith(("espeak", "mbrola"))
    ):
        raise Bad(f"{text!r} is not a speech source; write one of {sources}, or a .wav file")
    if not text.lower().endswith(".wav"):
        raise Bad(
            f"{text!r} is not a .wav file nor a speech source ({sources}); give a mono 16-bit "
            "PCM WAV (relative paths start at the design file's folder)"
        )
    if "{" in text:
        return text
    try:
        return check_wav(text, base_dir)
    except LipstimError as exc:
        raise Bad(str(exc)) from None


def check_wav(text: str, base_dir: Path) -> str:
    """The absolute path of a readable mono 16-bit WAV (``text`` relative to ``base_dir``)."""
    from stimuli.encode.audio import read_wav

    path = Path(text)
    path = path if path.is_absolute() else base_dir / path
    if not path.is_file():
        raise LipstimError(
            f"audio file {str(path)!r} does not exist (relative paths start at the design "
            "file's folder)"
        )
    read_wav(path)  # mono, 16-bit, a sample rate lipstim takes
    return str(path.resolve())


def file_sha256(path: str | Path) -> str:
    """sha256 of a file's bytes (hex)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
