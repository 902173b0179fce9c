"""The specs of each command's stimuli: a set command is "build specs, run them, write the set".

``lipstim say``, ``demo``, ``vcv``, ``continuum`` and ``mcgurk`` plan their stimuli in
:mod:`stimuli.designs` (names, jitter, steps, pairs: every input checked before anything
renders), then turn the plan into :class:`~stimuli.batch.spec.StimulusSpec` here and hand them
to :func:`stimuli.batch.runner.run_specs`, as ``lipstim batch`` hands a design's rows.  A
stimulus made by two commands is the same spec, with the same render key and the same bytes;
only the set's records in its sidecar (``design``) differ.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from stimuli.batch.recipes import ContinuumStep, McGurk, Spoken, speech_of
from stimuli.batch.spec import StimulusSpec
from stimuli.designs.pipeline.stimulus import Settings
from visemes.errors import LipstimError


def check_mp4(out: str | Path) -> Path:
    """A one-stimulus command's ``-o``: a ``.mp4`` whose name can be a stimulus id."""
    from stimuli.batch.values import SAFE_PART

    out = Path(out)
    if out.suffix.lower() != ".mp4":
        raise LipstimError(f"output '{out}' must end in .mp4 (e.g. out/aba.mp4)")
    if not SAFE_PART.match(out.stem):
        raise LipstimError(
            f"output '{out}': name it with letters, digits and . _ + - only, not starting "
            "with . or - (e.g. out/aba.mp4)"
        )
    return out


def utterance_spec(
    text: str, out: str | Path, settings: Settings, recipe=None, annotation=None
) -> StimulusSpec:
    """``lipstim say INPUT -o OUT.mp4`` (or ``render TRACKS``, with its recipe): one
    stimulus named by ``out``'s stem, in ``out``'s folder."""
    out = check_mp4(out)
    return StimulusSpec(out.stem, "", text, {}, settings, recipe=recipe, annotation=annotation)


def vcv_specs(tokens, settings: Settings, audio=None) -> list[StimulusSpec]:
    """A VCV set's tokens (:func:`stimuli.designs.sets.vcv_set.plan_vcv_set`): each at its
    jittered rate (a recording's files are checked when the runner hashes them), timed by its
    own speech with ``audio``
    (:func:`~stimuli.designs.speech.speech_audio.audio_source`), a ``design`` record in its sidecar;
    identical repetitions are copies of the first (rendered each with PNG frames, which carry
    their stimulus's name)."""
    from stimuli.batch import legacy

    if audio is not None and audio.name == "recording":
        if any(t.rate_factor != 1.0 for t in tokens):
            raise LipstimError("--jitter varies the speaking rate, which a recording cannot")
    speech = speech_of(audio) if audio is not None else None
    specs = []
    for t in tokens:
        s = replace(settings, rate=round(settings.rate * t.rate_factor, 6))
        copy_of = t.copy_of if not settings.frames else None
        design = replace(t, copy_of=copy_of).design()

        def old_key(text=t.text, design=design, s=s):  # only for a folder of that version
            spoken = None if audio is None else audio.speech(text, rate=s.rate)
            return legacy.vcv_key(text, design, s, spoken)

        specs.append(
            StimulusSpec(
                t.out.stem, "", t.text, {"consonant": t.consonant, "vowel": t.vowel}, s,
                recipe=Spoken(t.text, speech) if speech is not None else None,
                annotation={"design": design},
                copy_of=copy_of.stem if copy_of is not None else None,
                legacy=old_key,
            )
        )  # fmt: skip
    return specs


def continuum_specs(plan) -> list[StimulusSpec]:
    """A planned continuum's steps (:func:`stimuli.designs.sets.continuum.plan_continuum`); the
    step's sidecar records come from its recipe."""
    from stimuli.batch import legacy

    specs = []
    for step in plan.steps:
        recipe = ContinuumStep(plan, step)

        def old_key(step=step):
            return legacy.step_key(plan, step, plan.settings)

        levels = {"step": step.name}
        specs.append(StimulusSpec(step.out.stem, "", recipe.label, levels, plan.settings,
                                  recipe=recipe, legacy=old_key))  # fmt: skip
    return specs


def mcgurk_specs(pairs, settings: Settings, source, visual_timing: str = "source"):
    """McGurk pairs (:func:`stimuli.designs.sets.mcgurk.plan_mcgurk`) with speech from ``source``;
    every pair's speech is made and its placement checked here, before anything renders."""
    from stimuli.batch import legacy
    from stimuli.designs.sets.mcgurk import prepare_mcgurk

    prepared = prepare_mcgurk(pairs, settings, source, visual_timing)
    speech = speech_of(source)
    specs = []
    for p, place in zip(pairs, prepared.placements, strict=True):

        def old_key(p=p, place=place):
            return legacy.pair_key(p, place, prepared, settings, source.name)

        recipe = McGurk(p, speech, prepared.visual_timing)
        levels = {"visual": p.visual, "audio": p.audio, "offset_ms": p.offset_ms}
        s = replace(settings, audio_offset_ms=p.offset_ms)  # as a design's row has it
        specs.append(StimulusSpec(p.out.stem, "", p.label, levels, s, recipe=recipe,
                                  legacy=old_key))  # fmt: skip
    return specs
