"""A complete VCV stimulus set in one folder: render, then trial lists, review and validation.

``lipstim vcv --consonants b,d,g --vowels a,i,u -o DIR`` is :func:`plan_vcv_set` +
:func:`render_vcv_set` + :func:`finish_set`:

* names are stable and readable: ``aba.mp4`` (vowel, consonant, vowel as shorthand), or with
  ``repetitions > 1`` ``a-b-a_r1.mp4``, ``a-b-a_r2.mp4``, ...;
* repetitions are identical (byte copies of the first rendering, since rendering is
  deterministic; the sidecar says ``design.copy_of``; with PNG frames each repetition is
  rendered, since the frames carry their stimulus's name) unless a jitter seed is given: then
  every token's speaking rate is multiplied by a factor drawn uniformly from
  [1 - 0.05, 1 + 0.05] by ``numpy.random.default_rng(SeedSequence([seed, vowel, consonant,
  repetition]))`` (indices in the order given), recorded under ``design.jitter``;
* with an audio source (``--audio espeak|mbrola|recording``) every token is timed by its own
  speech, which is muxed (:mod:`stimuli.designs.spoken`); the sidecar's ``timing`` and
  ``audio`` records say which source, voice and espeak-ng version;
* each sidecar gets a ``design`` record (set, token, consonant, vowel, repetition) and a
  ``resume`` record (its render key: :mod:`stimuli.designs.resume`); a rerun with the same
  arguments keeps every token already finished with the same key, untouched, and renders
  the rest (``force`` renders everything);
* :func:`finish_set` writes the trial lists (:mod:`stimuli.designs.trials`), the validation
  report (:mod:`stimuli.designs.validate`), and the contact sheets, track plots and
  ``index.html`` (:mod:`stimuli.designs.review`).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from stimuli.designs.resume import FORMAT as RESUME_FORMAT
from stimuli.designs.resume import (
    face_record,
    finished,
    render_key,
    resume_record,
    speech_record,
)
from stimuli.designs.sidecar import settings_record, software_versions
from stimuli.designs.speech_audio import AudioSource
from stimuli.designs.spoken import render_spoken
from stimuli.designs.stimulus import Settings, render_stimulus
from stimuli.designs.vcv import vcv_jobs
from stimuli.encode.files import write_atomic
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


def _annotate(sidecar_path: Path, token: Token, key: str | None = None) -> dict:
    sidecar = json.loads(sidecar_path.read_text(encoding="utf-8"))
    sidecar["design"] = token.design()
    if key is not None:
        sidecar["resume"] = resume_record(key)
    write_atomic(sidecar_path, json.dumps(sidecar, indent=2, sort_keys=True) + "\n")
    return sidecar


def token_key(token: Token, s: Settings, face_part: dict, versions: dict, speech=None) -> str:
    """The render key (:mod:`stimuli.designs.resume`) of ``token`` rendered with settings
    ``s`` (its rate already jittered), the face ``face_part`` (name, fingerprint, table), the
    software ``versions`` and its ``speech`` (None when silent)."""
    return render_key(
        {
            "format": RESUME_FORMAT,
            "input": token.text,
            "design": token.design(),
            "settings": settings_record(s),
            "face": face_part,
            "speech": speech_record(speech),
            "software": versions,
        }
    )


def _copy(token: Token) -> Path:
    """Repetition ``token`` as a byte copy of its first rendering, under its own names."""
    src_stem, dst_stem = token.copy_of.with_suffix(""), token.out.with_suffix("")
    sidecar = json.loads(src_stem.with_suffix(".json").read_text(encoding="utf-8"))
    files, digests = {}, {}
    for key, name in sidecar["files"].items():
        suffix = name[len(src_stem.name) :]
        new = dst_stem.name + suffix
        write_atomic(dst_stem.parent / new, (src_stem.parent / name).read_bytes())
        files[key] = new
        digests[new] = sidecar["sha256"][name]
    sidecar["files"], sidecar["sha256"] = files, digests
    path = dst_stem.with_suffix(".json")
    write_atomic(path, json.dumps(sidecar, indent=2, sort_keys=True) + "\n")
    return path


def render_vcv_set(
    tokens: Sequence[Token],
    settings: Settings,
    on_frame: Callable[[str, int, int], None] | None = None,
    audio: AudioSource | None = None,
    force: bool = False,
    on_skip: Callable[[str], None] | None = None,
) -> list[Path]:
    """Render (or copy) every token; returns the sidecar paths in token order.

    With ``audio`` (:func:`stimuli.designs.speech_audio.audio_source`), each token is timed
    by its own speech from that source and the speech is muxed
    (:func:`stimuli.designs.spoken.render_spoken`); every token's speech is made (or its
    recording read) before anything renders, so a missing file fails at once.

    Resuming: a token whose sidecar holds the same render key (:func:`token_key`) and whose
    files all match their checksums is kept as it is (not rendered, not rewritten;
    ``on_skip(name)`` is called); ``force`` renders every token again."""
    from stimuli.face.loader import load_face

    tokens = [
        replace(t, copy_of=None) if t.copy_of is not None and settings.frames else t for t in tokens
    ]  # PNG frames carry their stimulus's name: render every repetition
    speech = {}
    if audio is not None:
        if audio.name == "recording" and any(t.rate_factor != 1.0 for t in tokens):
            raise LipstimError("--jitter varies the speaking rate, which a recording cannot")
        for t in tokens:
            if t.copy_of is None:
                speech[t.out] = audio.speech(t.text, rate=round(settings.rate * t.rate_factor, 6))
    face = load_face(settings.face)
    face_part = face_record(face, settings)
    versions = software_versions()
    paths = []
    for t in tokens:
        s = replace(settings, rate=round(settings.rate * t.rate_factor, 6))
        key = token_key(t, s, face_part, versions, speech.get(t.copy_of or t.out))
        path = t.out.with_suffix(".json")
        if not force and finished(path, key):
            if on_skip:
                on_skip(t.out.name)
            paths.append(path)
            continue
        if t.copy_of is not None:
            _copy(t)
        else:

            def progress(done, total, name=t.out.name):
                if on_frame:
                    on_frame(name, done, total)

            if audio is None:
                render_stimulus(t.text, t.out, s, face=face, progress=progress)
            else:
                render_spoken(t.text, t.out, s, speech[t.out], face=face, progress=progress)
        _annotate(path, t, key)
        paths.append(path)
    return paths


def finish_set(
    out_dir: str | Path, sidecar_paths: Sequence[Path], lists: int = 0, seed: int = 0
) -> dict:
    """Trial lists, validation report, contact sheets, track plots and index page for a
    rendered set in ``out_dir``.  Returns the validation report."""
    from stimuli.designs.review import review_set
    from stimuli.designs.trials import load_stimulus, write_trial_lists
    from stimuli.designs.validate import write_report

    stimuli = [load_stimulus(p) for p in sidecar_paths]
    write_trial_lists(stimuli, out_dir, lists=lists, seed=seed)
    report = write_report(sidecar_paths, out_dir)
    review_set(stimuli, out_dir, report)
    return report
