"""A complete VCV stimulus set in one folder: render, then trial lists, review and validation.

``lipstim vcv --consonants b,d,g --vowels a,i,u -o DIR`` is :func:`plan_vcv_set`, then
:func:`stimuli.batch.sets.vcv_specs` run by the one runner (:mod:`stimuli.batch.runner`),
then :func:`finish_set`:

* names are stable and readable: ``aba.mp4`` (vowel, consonant, vowel as shorthand), or with
  ``repetitions > 1`` ``a-b-a_r1.mp4``, ``a-b-a_r2.mp4``, ...;
* repetitions are identical (byte copies of the first rendering, since rendering is
  deterministic; the sidecar says ``design.copy_of``; with PNG frames each repetition is
  rendered, since the frames carry their stimulus's name) unless a jitter seed is given: then
  every token's speaking rate is multiplied by a factor drawn uniformly from
  [1 - 0.05, 1 + 0.05] by ``numpy.random.default_rng(SeedSequence([seed, vowel, consonant,
  repetition]))`` (indices in the order given), recorded under ``design.jitter``;
* with an audio source (``--audio espeak|mbrola|recording``) every token is timed by its own
  speech, which is muxed (:mod:`stimuli.designs.pipeline.spoken`); the sidecar's ``timing`` and
  ``audio`` records say which source, voice and espeak-ng version;
* each sidecar gets a ``design`` record (set, token, consonant, vowel, repetition); a rerun
  with the same arguments keeps every token already finished with the same render key
  (:mod:`stimuli.batch.key`), untouched, and renders the rest (``--force`` renders
  everything);
* :func:`finish_set` writes the trial lists (:mod:`stimuli.designs.quality.trials`), the validation
  report (:mod:`stimuli.designs.quality.validate`), and the contact sheets, track plots and
  ``index.html`` (:mod:`stimuli.designs.quality.review`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stimuli.designs.sets.vcv import vcv_jobs
from visemes.errors import LipstimError

JITTER_RANGE = 0.05


@dataclass(frozen=True)
class Token:
    """One stimulus of the set."""

    text: str
    out: Path
    consonant: str
    vowel: str
    repetition: int
    repetitions: int
    rate_factor: float = 1.0
    jitter_seed: int | None = None
    copy_of: Path | None = None

    @property
    def token(self) -> str:
        return f"{self.vowel}{self.consonant}{self.vowel}"

    def design(self) -> dict:
        d = {
            "set": "vcv",
            "token": self.token,
            "consonant": self.consonant,
            "vowel": self.vowel,
            "repetition": self.repetition,
            "repetitions": self.repetitions,
        }
        if self.jitter_seed is not None:
            d["jitter"] = {
                "seed": self.jitter_seed,
                "rate_factor": self.rate_factor,
                "range": JITTER_RANGE,
                "generator": "numpy default_rng(SeedSequence([seed, vowel_index, "
                "consonant_index, repetition])).uniform(-range, range)",
            }
        if self.copy_of is not None:
            d["copy_of"] = self.copy_of.name
        return d


def _split(items: Sequence[str] | str, what: str) -> list[str]:
    if isinstance(items, str):
        items = items.split(",")
    out = [s.strip() for s in items if s.strip()]
    if not out:
        raise LipstimError(f"no {what} given; write e.g. --{what} b,d,g")
    if len(set(out)) != len(out):
        raise LipstimError(f"--{what} lists one twice: {','.join(out)}")
    return out


def plan_vcv_set(
    consonants: Sequence[str] | str,
    vowels: Sequence[str] | str,
    out_dir: str | Path,
    repetitions: int = 1,
    jitter_seed: int | None = None,
) -> list[Token]:
    """The tokens of a set, vowel-major then consonant then repetition, named and seeded.

    Each token is checked (an unknown letter is a one-line error) before anything renders.
    """
    consonants, vowels = _split(consonants, "consonants"), _split(vowels, "vowels")
    if repetitions < 1:
        raise LipstimError(f"--repetitions {repetitions}: give 1 or more")
    jobs = vcv_jobs(consonants, vowels, out_dir)  # validates every token
    tokens = []
    k = 0
    for vi, v in enumerate(vowels):
        for ci, c in enumerate(consonants):
            job = jobs[k]
            k += 1
            first = None
            for r in range(1, repetitions + 1):
                out = job.out if repetitions == 1 else job.out.with_name(f"{v}-{c}-{v}_r{r}.mp4")
                factor = 1.0
                if jitter_seed is not None:
                    rng = np.random.default_rng(np.random.SeedSequence([jitter_seed, vi, ci, r]))
                    factor = round(1.0 + float(rng.uniform(-JITTER_RANGE, JITTER_RANGE)), 6)
                copy_of = first if (jitter_seed is None and first is not None) else None
                tokens.append(
                    Token(job.text, out, c, v, r, repetitions, factor, jitter_seed, copy_of)
                )
                first = first or out
    return tokens


def finish_set(
    out_dir: str | Path, sidecar_paths: Sequence[Path], lists: int = 0, seed: int = 0
) -> dict:
    """Trial lists, validation report, contact sheets, track plots and index page for a
    rendered set in ``out_dir``.  Returns the validation report."""
    from stimuli.designs.quality.review import review_set
    from stimuli.designs.quality.trials import load_stimulus, write_trial_lists
    from stimuli.designs.quality.validate import write_report

    stimuli = [load_stimulus(p) for p in sidecar_paths]
    write_trial_lists(stimuli, out_dir, lists=lists, seed=seed)
    report = write_report(sidecar_paths, out_dir)
    review_set(stimuli, out_dir, report)
    return report
