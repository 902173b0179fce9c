"""Audiovisual and McGurk sets: a visual token's video with an audio token's speech, at
stated audio-video offsets.

``lipstim mcgurk --visual g --audio b --context a_a --offsets-ms -100,0,100 -o DIR`` is
:func:`plan_mcgurk`, then :func:`stimuli.batch.sets.mcgurk_specs` run by the one runner
(each pair rendered by :func:`render_pair`), then :func:`stimuli.designs.sets.vcv_set.finish_set`.

**Video.** The visual token's tracks.  ``visual_timing="source"`` (default) times them by
the visual token's own speech from the same source (espeak-ng's synthesis of /aga/, or
``aga.TextGrid`` of the recordings), with stops re-timed to their acoustic closure and
burst (:mod:`stimuli.designs.speech.speech_audio`): the visual token then moves as it would when
spoken, and a congruent pair at offset 0 is exactly that token's audio-timed stimulus.
``visual_timing="default"`` uses lipstim's default duration model instead.

**Anchors.** ``align="release"`` (default): the video's anchor is the end of the visual
token's consonant in its tracks (the consonant-to-vowel boundary; for /b/ the lips open
there, it is the sidecar's ``release:B`` event), the audio's is the audio token's release (the
burst of a stop, found in the audio; else the consonant-to-vowel boundary).
``align="onset"``: the start of the consonant (closure onset) in both.

**Offset.** The audio is shifted so that its anchor falls at the video's anchor plus
``offset_ms``: positive = audio later than the video (lagging), negative = audio first.
The shift is done at 48 kHz, to the nearest sample (within 10.4 µs); the rest of the
placement is :func:`stimuli.encode.audio.place_audio`'s, with the offset itself as
``audio_offset_ms`` (exactly 48 samples per ms).  Audio before the first frame or after the
last is trimmed, but only silence may be: if any of the audio token's speech (its first to
last non-silent segment) would fall outside the video, planning stops with an error giving
the ``--lead-in-ms`` / ``--lead-out-ms`` that make room.  The sidecar records how many
samples were trimmed.

**Names** (letters, digits, ``+ - _ .`` only): ``V-aga_A-aba_+100ms.mp4``, with
``_onset`` added for onset alignment (``V-aga_A-aba_+0ms_onset.mp4``).  Offsets are written
with their sign and without trailing zeros (``-12.5ms``).

**Rerunning resumes** (:mod:`stimuli.batch.key`): a pair's render key covers the pair and
offset, its speech source and engine, settings, face and software; a rerun keeps every pair
finished with the same key and intact files and renders the rest.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from fractions import Fraction
from pathlib import Path

import numpy as np

from stimuli.designs.pipeline.stimulus import Settings, plan_timeline, render_stimulus
from stimuli.designs.speech.speech_audio import ANCHORS, AudioSource, consonant_span, token_name
from stimuli.encode.audio import OUTPUT_RATE, Audio, resample
from visemes.errors import LipstimError

VISUAL_TIMINGS = ("source", "default")
SAFE_NAME = re.compile(r"^[A-Za-z0-9_+.-]+$")
MAX_OFFSET_MS = 1000.0


@dataclass(frozen=True)
class Pair:
    """One audiovisual stimulus: visual token, audio token (shorthand ``a/g/a``), offset."""

    visual: str
    audio: str
    visual_consonant: str
    audio_consonant: str
    before: str
    after: str
    offset_ms: float
    align: str
    out: Path

    @property
    def congruent(self) -> bool:
        return self.visual == self.audio

    @property
    def label(self) -> str:
        """The sidecar's ``input``: ``visual a/g/a, audio a/b/a``."""
        return f"visual {self.visual}, audio {self.audio}"

    @property
    def name(self) -> str:
        return self.out.stem


def parse_context(text: str) -> tuple[str, str]:
    """``"a_a"`` -> ``("a", "a")``: the shorthand vowels before and after the consonant."""
    from visemes.inventory import load_inventory
    from visemes.shorthand import shorthand_table

    parts = text.strip().split("_")
    table, inventory = shorthand_table(), load_inventory()
    if len(parts) != 2 or not all(p in table and inventory[table[p]].is_vowel for p in parts):
        vowels = sorted(k for k, v in table.items() if inventory[v].is_vowel)
        raise LipstimError(
            f"--context '{text}': write the vowels before and after the consonant as "
            f"BEFORE_AFTER, e.g. a_a or i_u (vowels: {', '.join(vowels)})"
        )
    return parts[0], parts[1]


def parse_offsets(values: Sequence[float] | str) -> list[float]:
    """Offsets in ms from ``"-100,0,100"`` or a sequence; each finite, within +-1000 ms, and
    given once."""
    if isinstance(values, str):
        try:
            values = [float(v) for v in values.split(",") if v.strip()]
        except ValueError:
            raise LipstimError(
                f"--offsets-ms '{values}': write comma-separated milliseconds, e.g. -100,0,100"
            ) from None
    out = [float(v) for v in values]
    if not out:
        raise LipstimError("no offsets given; write e.g. --offsets-ms -100,0,100")
    for v in out:
        if not math.isfinite(v) or abs(v) > MAX_OFFSET_MS:
            raise LipstimError(f"offset {v} ms must be within +-{MAX_OFFSET_MS:g} ms")
    if len(set(out)) != len(out):
        raise LipstimError(f"--offsets-ms lists one twice: {','.join(f'{v:g}' for v in out)}")
    return out


def offset_label(offset_ms: float) -> str:
    """``+100ms``, ``-12.5ms``, ``+0ms``: the offset as file names write it."""
    text = f"{abs(offset_ms):.3f}".rstrip("0").rstrip(".")
    return f"{'-' if offset_ms < 0 else '+'}{text}ms"


def stimulus_name(visual: str, audio: str, offset_ms: float, align: str = "release") -> str:
    """``V-aga_A-aba_+100ms`` (``_onset`` appended for onset alignment)."""
    name = f"V-{token_name(visual)}_A-{token_name(audio)}_{offset_label(offset_ms)}"
    name += "_onset" if align == "onset" else ""
    if not SAFE_NAME.match(name):
        raise LipstimError(f"stimulus name '{name}' has characters file systems may refuse")
    return name


def _split(items: Sequence[str] | str, what: str) -> list[str]:
    if isinstance(items, str):
        items = items.split(",")
    out = [s.strip() for s in items if s.strip()]
    if not out:
        raise LipstimError(f"no {what} consonants given; write e.g. --{what} b,d,g")
    if len(set(out)) != len(out):
        raise LipstimError(f"--{what} lists one twice: {','.join(out)}")
    return out


def plan_mcgurk(
    visual: Sequence[str] | str,
    audio: Sequence[str] | str,
    out_dir: str | Path,
    context: str = "a_a",
    offsets_ms: Sequence[float] | str = (0.0,),
    matrix: bool = False,
    align: str = "release",
) -> list[Pair]:
    """The stimuli of a set, in order visual, audio, offset (each as given).

    ``matrix``: every visual consonant with every audio consonant (congruent and
    incongruent); otherwise ``visual`` and ``audio`` are paired in order and must have the
    same length.  Every token is checked before anything renders."""
    from visemes.shorthand import parse_shorthand

    if align not in ANCHORS:
        raise LipstimError(f"unknown --align '{align}'; valid: {', '.join(ANCHORS)}")
    vis, aud = _split(visual, "visual"), _split(audio, "audio")
    before, after = parse_context(context)
    offsets = parse_offsets(offsets_ms)
    if matrix:
        pairs = [(v, a) for v in vis for a in aud]
    elif len(vis) != len(aud):
        raise LipstimError(
            f"--visual has {len(vis)} consonants and --audio {len(aud)}; pair them one to one "
            "or give --matrix for every combination"
        )
    else:
        pairs = list(zip(vis, aud, strict=True))
    for c in dict.fromkeys(vis + aud):
        text = f"{before}/{c}/{after}"
        phones = parse_shorthand(text)  # one-line error for an unknown letter
        if len(phones) != 3:
            raise LipstimError(f"'{c}' is not one consonant; give shorthand consonants: b,d,g")
    out_dir = Path(out_dir)
    plan = []
    for v, a in pairs:
        vt, at = f"{before}/{v}/{after}", f"{before}/{a}/{after}"
        for off in offsets:
            name = stimulus_name(vt, at, off, align)
            plan.append(Pair(vt, at, v, a, before, after, off, align, out_dir / f"{name}.mp4"))
    return plan


@dataclass(frozen=True)
class Placement:
    """Where one pair's audio goes, computed before rendering (times in seconds on the
    file's timeline, frame 0 at 0, lead-in included)."""

    audio: Audio  # at 48 kHz, sample 0 at the utterance's t = 0 (before offset and lead-in)
    shift_samples: int
    shift_exact: Fraction
    video_anchor_s: Fraction
    audio_anchor_s: Fraction
    audio_anchor_source_s: float
    lead_in_s: Fraction
    fps: Fraction
    frame_count: int

    def record(self) -> dict:
        video = float(self.video_anchor_s)
        return {
            "video_s": round(video, 9),
            "video_frame": math.floor(self.video_anchor_s * self.fps),
            "audio_s": round(float(self.audio_anchor_s), 9),
            "audio_source_s": round(self.audio_anchor_source_s, 9),
            "audio_minus_video_ms": round(
                float(self.audio_anchor_s - self.video_anchor_s) * 1000, 6
            ),
        }


def _anchor(segments: list, which: str, where: str) -> float:
    first, last = consonant_span(segments, where)
    return segments[first].start if which == "onset" else segments[last].end


def _place(pair: Pair, tracks, settings: Settings, speech) -> Placement:
    timeline = plan_timeline(tracks, settings)
    fps = timeline.fps
    lead = Fraction(timeline.lead_in_frames) / fps
    # the tracks' own segments are on the utterance's time (plan_timeline shifts copies)
    video_utt = Fraction(_anchor(tracks.segments, pair.align, f"visual {pair.visual}"))
    audio_src = Fraction(speech.anchor(pair.align))
    exact = (video_utt - audio_src) * OUTPUT_RATE
    shift = math.floor(exact + Fraction(1, 2))
    src = resample(speech.audio.samples, speech.audio.rate, OUTPUT_RATE)
    if shift >= 0:
        samples = np.concatenate([np.zeros(shift, np.int16), src])
    else:
        samples = src[-shift:]
    offset = Fraction(pair.offset_ms).limit_denominator(10**6) / 1000
    to_file = lead + offset + Fraction(shift, OUTPUT_RATE)
    audio_file = to_file + audio_src
    start, end = speech.speech_span
    first, last = to_file + Fraction(start), to_file + Fraction(end)
    duration = Fraction(timeline.frame_count) / fps
    if first < 0 or last > duration:
        late = first < 0
        gap = -first if late else last - duration
        ms = math.ceil(math.ceil(gap * fps) * 1000 / fps)
        raise LipstimError(
            f"{pair.name}: the speech of {pair.audio} would {'start' if late else 'end'} "
            f"{float(gap) * 1000:.1f} ms {'before the first' if late else 'after the last'} "
            f"frame at this offset; add --lead-{'in' if late else 'out'}-ms {ms} (or more)"
        )
    return Placement(
        Audio(samples.astype(np.int16), OUTPUT_RATE), shift, exact, lead + video_utt,
        audio_file, float(speech.anchor(pair.align)), lead, fps, timeline.frame_count,
    )  # fmt: skip


def _visual_timing(speech, visual_timing: str) -> dict:
    if visual_timing == "default":
        return {"source": "default", "model": "visemes/data/durations.toml"}
    return speech.timing_record()


@dataclass(frozen=True)
class Prepared:
    """What rendering a list of pairs needs, made before the first render: each token's
    speech (by token), each visual token's tracks and timing record, and each pair's
    :class:`Placement` (in pair order)."""

    speech: dict
    tracks: dict
    timing: dict
    placements: list
    visual_timing: str


def prepare_mcgurk(
    pairs: Sequence[Pair], settings: Settings, source: AudioSource, visual_timing: str = "source"
) -> Prepared:
    """Make (or read) all the speech, the visual tracks and every placement; an unknown
    ``visual_timing``, a missing recording or an offset that would cut speech is an error
    here, before anything renders."""
    from coarticulation.blending import make_tracks
    from visemes.parse import segments_from_input

    if visual_timing not in VISUAL_TIMINGS:
        raise LipstimError(
            f"unknown --visual-timing '{visual_timing}'; valid: {', '.join(VISUAL_TIMINGS)}"
        )
    speech, tracks, timing = {}, {}, {}
    for p in pairs:
        for token in (p.visual, p.audio):
            if token not in speech:
                speech[token] = source.speech(token, rate=settings.rate)
        if p.visual not in tracks:
            if visual_timing == "source":
                segments = speech[p.visual].segments
            else:
                segments = segments_from_input(p.visual, rate=settings.rate)
            tracks[p.visual] = make_tracks(segments, fps=settings.fps, method=settings.method)
            timing[p.visual] = _visual_timing(speech[p.visual], visual_timing)
    placements = [_place(p, tracks[p.visual], settings, speech[p.audio]) for p in pairs]
    return Prepared(speech, tracks, timing, placements, visual_timing)


def render_pair(
    p: Pair, index: int, prepared: Prepared, settings: Settings, source: AudioSource, face,
    progress: Callable[[int, int], None] | None = None,
) -> dict:  # fmt: skip
    """Render pair ``p`` (the ``index``-th of ``prepared``, :func:`prepare_mcgurk`) to
    ``p.out``: the visual token's video with the audio token's speech placed anchor on anchor
    plus the offset, and the sidecar's ``design``, ``timing`` and ``audio`` records; returns
    the sidecar."""
    from stimuli.designs.pipeline.sidecar import update_sidecar

    speech, tracks, timing = prepared.speech, prepared.tracks, prepared.timing
    place = prepared.placements[index]
    s = replace(settings, audio=place.audio, audio_offset_ms=p.offset_ms)
    sidecar = render_stimulus(
        tracks[p.visual], p.out, s, face=face, progress=progress, input_label=p.label
    )
    trimmed = sidecar["audio"]["trimmed_at_start_samples"] + max(0, -place.shift_samples)
    design = {
        "set": "mcgurk",
        "token": p.name,
        "visual": token_name(p.visual),
        "audio": token_name(p.audio),
        "visual_consonant": p.visual_consonant,
        "audio_consonant": p.audio_consonant,
        "consonant": p.audio_consonant,
        "vowel": p.before if p.before == p.after else f"{p.before}_{p.after}",
        "context": f"{p.before}_{p.after}",
        "congruent": p.congruent,
        "offset_ms": p.offset_ms,
        "offset_sign": "positive: audio later than video; negative: audio first",
        "align": p.align,
        "visual_timing": prepared.visual_timing,
        "anchor": {
            **place.record(),
            "video_method": "end of the visual consonant in the tracks"
            if p.align == "release"
            else "start of the visual consonant in the tracks",
            "audio_method": speech[p.audio].record["anchors"]["method"],
        },
        "alignment": {
            "rate_hz": OUTPUT_RATE,
            "shift_samples": place.shift_samples,
            "shift_exact_samples": round(float(place.shift_exact), 6),
            "resampled_from_hz": speech[p.audio].audio.rate,
            "trimmed_silence_samples": int(trimmed),
            "trimmed_at_end_samples": sidecar["audio"]["trimmed_at_end_samples"],
            "policy": "silence outside the video is trimmed; speech never is (an error)",
        },
        "repetition": 1,
        "repetitions": 1,
    }
    return update_sidecar(
        p.out.with_suffix(".json"),
        {
            "design": design,
            "timing": timing[p.visual],
            "audio": {"source": source.name, "speech": speech[p.audio].record},
        },
    )
