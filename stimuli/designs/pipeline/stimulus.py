"""One stimulus, end to end: input -> segments -> tracks -> posed face -> frames -> files.

For ``out/aba.mp4`` it writes, each atomically:

* ``out/aba.mp4``: H.264, yuv420p, constant frame rate, BT.709 (with AAC audio if given);
* ``out/aba.webm`` (``webm``): VP9 + Opus;
* ``out/aba_frames/aba_00000.png`` ... (``frames``: png8, png16, tiff16, exr-half, exr-float);
* ``out/aba.tracks.csv``: the tracks, one row per video frame (``time`` = n / fps);
* ``out/aba.TextGrid``: phones and events tiers, and with natural blinks a ``blinks`` tier;
* ``out/aba.json``: the sidecar (:mod:`stimuli.designs.pipeline.sidecar`).

Timeline: frame n is shown at n / fps.  ``lead_in_ms`` / ``lead_out_ms`` add neutral (rest
pose) frames before and after the utterance, and the phoneme times move with them; audio is
placed against the same frames (:func:`stimuli.encode.audio.place_audio`).

Blinks (``Settings.blinks``, :mod:`coarticulation.blinks`): with ``"natural"`` (the default)
:func:`plan_timeline` schedules blinks over the whole video, lead-in and lead-out included,
and puts them into the padded tracks' eyelid channels; neutral lead frames are posed with
their eyelids only.  The sidecar's ``blinks`` record and the TextGrid's ``blinks`` tier list
them.  With ``"none"`` the tracks, and so the frames, are exactly those without the feature.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from fractions import Fraction
from pathlib import Path

import numpy as np

from coarticulation import blinks as blink_model
from coarticulation.blending import DEFAULT_METHOD, make_tracks
from coarticulation.events import events_of
from coarticulation.timebase import DEFAULT_FPS, fps_string, parse_fps
from coarticulation.tracks import Tracks
from stimuli.designs.pipeline.outputs import coded_output
from stimuli.designs.pipeline.sidecar import (
    FORMAT,
    settings_record,
    software_versions,
    write_sidecar,
)
from stimuli.designs.video.luminance import Equalisation, solve_exposure
from stimuli.encode import colour
from stimuli.encode.audio import Audio, place_audio, read_wav
from stimuli.encode.background import Background
from stimuli.encode.ffmpeg import X264_PRESET, VideoWriter
from stimuli.encode.files import sha256, write_atomic
from stimuli.encode.frames import frame_format, write_frame
from stimuli.face.face import DEFAULT_FACE, Face
from stimuli.face.loader import face_data, load_face
from stimuli.render.detail import load_detail, reference_pose_values
from stimuli.render.outputs import RenderedFrame
from stimuli.render.renderer import ANTIALIASING, FaceRenderer, check_size
from stimuli.render.scene import load_background, load_lighting, load_view
from visemes.datafiles import load_table
from visemes.errors import LipstimError
from visemes.parse import segments_from_input
from visemes.segments import SILENCE, Segment
from visemes.textgrid import write_textgrid

VIDEO = "video"
FRAMES = "frames"


@dataclass(frozen=True)
class Settings:
    """Everything that determines a stimulus besides its input text; built, never changed
    (frozen: use :func:`dataclasses.replace` for a variant).

    ``frames`` is a frame format (``png8``, ``png16``, ``tiff16``, ``exr-half``,
    ``exr-float``) or None; ``audio`` a WAV path or :class:`~stimuli.encode.audio.Audio`;
    ``audio_offset_ms`` > 0 delays the audio, < 0 advances it.  ``luminance_target`` (0..1)
    replaces ``exposure`` by the exposure that gives that mean luminance
    (:mod:`stimuli.designs.video.luminance`).  ``blinks`` is ``"natural"`` or ``"none"``;
    ``blink_guard_ms`` (None: the table's, 150) is the protected half-window around each
    consonant's start and end, ``blink_seed`` the schedule's seed and ``blink_table`` the
    blink table by name or path (:mod:`coarticulation.blinks`).  ``expression``
    (``"NAME[:WEIGHT]"``, an emotion or action unit of ``stimuli/face/data/expressions.toml``)
    is held over the whole stimulus, lead frames included; ``"NAME[:WEIGHT]@START-END"`` is
    timed (s, on the video's clock), and layers join with ``+``: their channel values are
    added to the tracks (:func:`hold_expression`).
    """

    fps: str = DEFAULT_FPS
    size: tuple[int, int] = (640, 480)
    view: str = "front"
    face: str = DEFAULT_FACE
    method: str = DEFAULT_METHOD
    rate: float = 1.0
    crf: int = 18
    preset: str = X264_PRESET
    gl: str | None = None
    antialias: str = "ssaa2"
    detail: str = "reduced"
    lighting: str = "studio"
    background: str = "grey18"
    exposure: float = 1.0
    frames: str | None = None
    webm: bool = False
    webm_crf: int = 31
    audio: str | Path | Audio | None = None
    audio_offset_ms: float = 0.0
    audio_codec: str = "aac"
    lead_in_ms: float = 0.0
    lead_out_ms: float = 0.0
    luminance_target: float | None = None
    blinks: str = "natural"
    blink_guard_ms: float | None = None
    blink_seed: int = 0
    blink_table: str = "blinks"
    expression: str | None = None

    def __post_init__(self):
        if self.frames is True:  # the older flag form: --frames meant 8-bit PNGs
            object.__setattr__(self, "frames", "png8")
        elif self.frames is False:
            object.__setattr__(self, "frames", None)


@dataclass
class Timeline:
    """The frames of one stimulus: the tracks padded with neutral frames at both ends."""

    fps: Fraction
    tracks: Tracks  # padded, one row per video frame
    lead_in_frames: int
    lead_out_frames: int
    events: list[tuple[float, str]]
    blinks: blink_model.Schedule | None = None  # None: Settings.blinks is "none"
    held: tuple[str, ...] = ()  # channels an expression sets, lead frames included

    @property
    def frame_count(self) -> int:
        return self.tracks.n_frames

    @property
    def duration(self) -> Fraction:
        return Fraction(self.frame_count) / self.fps


def _lead_frames(ms: float, fps: Fraction, what: str) -> int:
    if not math.isfinite(ms) or not 0 <= ms <= 60_000:
        raise LipstimError(f"{what} {ms} ms must be between 0 and 60000")
    return math.floor(Fraction(ms).limit_denominator(10**6) / 1000 * fps + Fraction(1, 2))


def _shift(segments: list[Segment], lead_in: float, end: float) -> list[Segment]:
    """Segments moved later by ``lead_in`` s, with the leading and trailing silences (added
    if absent) stretched to cover the lead-in, and to end at ``end``."""
    out = [replace(s, start=round(s.start + lead_in, 6), end=round(s.end + lead_in, 6))
           for s in segments]  # fmt: skip
    if not out:  # tracks without phonemes (a tracks CSV) stay without
        return out
    if lead_in > 0:
        if out[0].symbol == SILENCE:
            out[0] = replace(out[0], start=0.0)
        else:
            out.insert(0, Segment(SILENCE, 0.0, out[0].start))
    if end > out[-1].end + 1e-9:
        if out[-1].symbol == SILENCE:
            out[-1] = replace(out[-1], end=round(end, 6))
        else:
            out.append(Segment(SILENCE, out[-1].end, round(end, 6)))
    return out


def plan_timeline(source: str | Tracks, s: Settings, blink_set: str | None = None) -> Timeline:
    """Segments, tracks, lead frames and blinks for ``source`` (no rendering).

    ``source`` is an input text (shorthand, ARPAbet) whose tracks are computed with
    ``s.method`` and ``s.rate``, or ready-made :class:`~coarticulation.tracks.Tracks` (a
    continuum step, a tracks file), used as they are; their frame rate must be ``s.fps``.
    ``blink_set`` names a set whose stimuli share one blink schedule (a continuum's steps;
    :func:`coarticulation.blinks.schedule_blinks`).
    """
    fps = parse_fps(s.fps)
    if isinstance(source, Tracks):
        if source.fps != fps:
            raise LipstimError(
                f"the tracks are at {fps_string(source.fps)} fps but the settings ask for "
                f"{fps_string(fps)}; give --fps {fps_string(source.fps)} or recompute the tracks"
            )
        tracks = source
    else:
        tracks = make_tracks(segments_from_input(source, rate=s.rate), fps=fps, method=s.method)
    n_in = _lead_frames(s.lead_in_ms, fps, "lead-in")
    n_out = _lead_frames(s.lead_out_ms, fps, "lead-out")
    lead_in = float(Fraction(n_in) / fps)
    events = [(round(t + lead_in, 6), label) for t, label in events_of(tracks)]
    if n_in or n_out:
        rest = np.zeros((1, len(tracks.channels)))
        values = np.vstack([np.repeat(rest, n_in, 0), tracks.values, np.repeat(rest, n_out, 0)])
        total = tracks.n_frames + n_in + n_out
        segments = _shift(tracks.segments, lead_in, float(Fraction(total) / fps))
        tracks = Tracks(fps, tracks.channels, values, segments, tracks.method, tracks.params)
    held = ()
    if s.expression is not None:
        tracks, held = hold_expression(tracks, s)
    schedule = None
    params = blink_params(s)
    if params is not None:
        schedule = blink_model.schedule_blinks(
            tracks.segments, tracks.n_frames, fps, params, s.blink_seed, shared=blink_set
        )
        tracks = blink_model.apply_blinks(tracks, schedule)
    return Timeline(fps, tracks, n_in, n_out, events, schedule, held)


def hold_expression(tracks: Tracks, s: Settings) -> tuple[Tracks, tuple[str, ...]]:
    """``tracks`` with ``s.expression`` added frame by frame, and the channels it sets.

    A held layer adds its channel values on every frame, a timed one the values times its
    envelope (:func:`stimuli.face.expressions.expression_track`, bilateral names expanded
    for ``s.face``).  They add to the tracks' own as
    :func:`~stimuli.face.expressions.combine` adds an expression to a phoneme's target: the
    muscle activations and fractions add and are clamped to 0..1, the jaw angles add.  This
    additive layering of expression and speech is lipstim's reading of Waters (1987), whose
    muscles add their displacements."""
    from stimuli.face.expressions import clamp_sum, expression_track, parse_expression

    expression = parse_expression(s.expression)
    face_channels = load_face(s.face).channels
    values = expression_track(expression, face_channels, tracks.n_frames, tracks.fps)
    channels = list(tracks.channels) + [c for c in values if c not in tracks.channels]
    out = np.zeros((tracks.n_frames, len(channels)))
    out[:, : len(tracks.channels)] = tracks.values
    for c, v in values.items():
        k = channels.index(c)
        out[:, k] = clamp_sum(c, out[:, k] + v)
    held = tuple(c for c in values)
    return Tracks(tracks.fps, tuple(channels), out, tracks.segments, tracks.method,
                  tracks.params), held  # fmt: skip


def blink_params(s: Settings):
    """The checked blink table of ``s`` (:class:`~coarticulation.blinks.BlinkParams`), or
    None when ``s.blinks`` is ``"none"``; a bad mode, guard, seed or table is a one-line
    LipstimError."""
    blink_model.check_mode(s.blinks)
    blink_model.check_seed(s.blink_seed)
    params = blink_model.load_blink_params(s.blink_table, s.blink_guard_ms)
    return None if s.blinks == "none" else params


def blink_record(timeline: Timeline) -> dict:
    """The sidecar's ``blinks`` record (:meth:`~coarticulation.blinks.Schedule.record`)."""
    if timeline.blinks is None:
        return {"mode": "none", "count": 0, "blinks": []}
    return timeline.blinks.record()


def check_settings(s: Settings) -> None:
    """Reject bad render settings before any work is done (one-line LipstimErrors)."""
    check_size(s.size)
    if s.antialias not in ANTIALIASING:
        raise LipstimError(
            f"unknown anti-aliasing '{s.antialias}'; valid: {', '.join(ANTIALIASING)}"
        )
    load_view(s.view)
    load_detail(s.detail)
    load_lighting(s.lighting)
    load_background(s.background)
    blink_params(s)


def face_table(s: Settings) -> dict:
    """The face's TOML data (its colours and materials, for the renderer): a talker's made
    table (:func:`stimuli.face.loader.face_data`), any other face's own file as written."""
    from stimuli.face.talker import is_talker

    if is_talker(s.face):
        return dict(face_data(s.face).data)
    return dict(load_table("stimuli.face", s.face).data)


def make_renderer(face: Face, s: Settings, outputs, exposure: float | None = None) -> FaceRenderer:
    """The renderer for ``face`` with ``s``'s view, size, lights and anti-aliasing."""
    return FaceRenderer(
        face.parts,
        view=s.view,
        size=s.size,
        backend=s.gl,
        antialias=s.antialias,
        outputs=outputs,
        landmarks=face.landmarks,
        lighting=s.lighting,
        background=s.background,
        exposure=s.exposure if exposure is None else exposure,
        face_table=face_table(s),
        detail=s.detail,
        reference_poses=reference_poses(face) if load_detail(s.detail).reduce else (),
    )


def reference_poses(face: Face) -> list[dict[str, np.ndarray]]:
    """The face posed in the level-of-detail reference poses
    (``stimuli/render/data/detail.toml``): the extremes the reduced mesh must hold in."""
    return [face.pose(values) for values in reference_pose_values(face.channels)]


def render_frames(
    timeline: Timeline, face: Face, renderer: FaceRenderer, measure: list | None = None
) -> Iterator[RenderedFrame]:
    """Each frame of ``timeline`` rendered, in order (pipelined: frame n + 1 is posed while
    frame n rasterises); lip apertures appended to ``measure``.  A neutral lead frame is the
    rest pose, or, during a blink, the rest pose with its eyelid channels."""
    rest = face.pose({})
    n_in, n_body = timeline.lead_in_frames, timeline.frame_count - timeline.lead_out_frames
    tracks = timeline.tracks
    lids = [c for c in blink_model.CHANNELS if c in tracks.channels]
    lids += [c for c in timeline.held if c not in lids]  # an expression held throughout

    def lead(n):
        values = {c: v for c in lids if (v := float(tracks.channel(c)[n])) != 0.0}
        return face.pose(values) if values else rest

    def poses():
        for n in range(timeline.frame_count):
            posed = face.pose(tracks.frame(n)) if n_in <= n < n_body else lead(n)
            if measure is not None:
                measure.append(round(face.lip_aperture(posed["skin"]), 4))
            yield posed

    return renderer.render_sequence(poses())


def equalise(timeline: Timeline, face: Face, s: Settings, outputs) -> Equalisation:
    """The exposure that brings ``timeline``'s mean luminance to ``s.luminance_target``
    (rendering its frames, with the same ``outputs`` and so the same working buffer as the
    final render, without writing anything)."""

    def measure(exposure: float) -> float:
        with make_renderer(face, s, outputs, exposure=exposure) as renderer:
            values = [f.mean_luminance for f in render_frames(timeline, face, renderer)]
        return float(np.mean(values))

    return solve_exposure(measure, float(s.luminance_target), start=s.exposure)


def _frame_writer(directory: Path, stem: str, fmt, fps: Fraction, digests: dict) -> Background:
    def work(item):
        n, image = item
        path = directory / f"{stem}_{n:05d}{fmt.suffix}"
        meta = {
            "lipstim:stimulus": stem,
            "lipstim:frame": n,
            "lipstim:time": Fraction(n) / fps,
            "lipstim:time_s": float(Fraction(n) / fps),
            "lipstim:fps": fps_string(fps),
            "lipstim:encoding": colour.TRANSFERS[fmt.transfer],
        }
        if fmt.suffix == ".exr":
            meta["FramesPerSecond"] = fps
        write_frame(path, image, fmt, meta)
        digests[f"{directory.name}/{path.name}"] = sha256(path)

    return Background(work, depth=4, name="lipstim-frames")


def _audio(s: Settings) -> Audio | None:
    if s.audio is None:
        return None
    return s.audio if isinstance(s.audio, Audio) else read_wav(s.audio)


def check_stimulus(text: str | Tracks, s: Settings, blink_set: str | None = None) -> Timeline:
    """Every check :func:`render_stimulus` makes before drawing (settings, frame format,
    luminance target, the input and its timeline, the audio file, the face's table), as
    one-line errors; returns the planned :class:`Timeline`.  Nothing is written."""
    if s.frames:
        frame_format(s.frames)
    check_settings(s)
    if s.luminance_target is not None and not 0.0 < s.luminance_target < 1.0:
        raise LipstimError(
            f"luminance target {s.luminance_target} must be between 0 and 1 (e.g. 0.15)"
        )
    timeline = plan_timeline(text, s, blink_set)
    if s.audio is not None and not isinstance(s.audio, Audio):
        read_wav(s.audio)
    face_data(s.face)
    return timeline


def render_stimulus(
    text: str | Tracks,
    out_path: str | Path,
    settings: Settings | None = None,
    face: Face | None = None,
    progress: Callable[[int, int], None] | None = None,
    input_label: str | None = None,
    blink_set: str | None = None,
) -> dict:
    """Render one stimulus and write its files; returns the sidecar dict.

    Parameters
    ----------
    text : the input (``"a/b/a"`` shorthand or an ARPAbet string), or ready-made
        :class:`~coarticulation.tracks.Tracks` at ``settings.fps`` (see :func:`plan_timeline`).
    input_label : what the sidecar's ``input`` says (default: the text; for tracks, "tracks").
    out_path : the video path; must end in ``.mp4``.  Its folder is created.
    settings : rendering and encoding settings.
    face : an already loaded face (else ``settings.face`` is loaded).
    progress : called as ``progress(frames_done, frames_total)``.
    blink_set : the name of a set whose stimuli share one blink schedule (see
        :func:`plan_timeline`).
    """
    s = settings or Settings()
    out_path = Path(out_path)
    if out_path.suffix.lower() != ".mp4":
        raise LipstimError(f"output '{out_path}' must end in .mp4")
    fmt = frame_format(s.frames) if s.frames else None
    timeline = check_stimulus(text, s, blink_set)
    fps = timeline.fps
    audio = _audio(s)
    face = face or load_face(s.face)
    outputs = [coded_output(VIDEO, "bt709", "uint8")]
    if fmt is not None:
        outputs.append(coded_output(FRAMES, fmt.transfer, fmt.dtype))
    placed, audio_record = None, None
    if audio is not None:
        placed, audio_record = place_audio(
            audio, timeline.frame_count, fps, s.audio_offset_ms, timeline.lead_in_frames
        )
    equalised = None
    if s.luminance_target is not None:
        equalised = equalise(timeline, face, s, outputs)
    exposure = equalised.exposure if equalised else s.exposure
    out_path.parent.mkdir(parents=True, exist_ok=True)
    stem = out_path.with_suffix("")
    webm_path = stem.with_name(stem.name + ".webm") if s.webm else None
    frames_dir = stem.parent / f"{stem.name}_frames"
    frame_digests: dict[str, str] = {}

    luminance, lip_aperture = [], []
    with make_renderer(face, s, outputs, exposure=exposure) as renderer:
        frame_files = None
        if fmt is not None:
            frames_dir.mkdir(exist_ok=True)
            frame_files = _frame_writer(frames_dir, stem.name, fmt, fps, frame_digests)
        video = VideoWriter(
            out_path, s.size, fps, crf=s.crf, preset=s.preset, webm=webm_path,
            webm_crf=s.webm_crf, audio=(placed, audio_record["rate_hz"]) if audio else None,
            audio_codec=s.audio_codec,
        )  # fmt: skip
        try:
            for n, frame in enumerate(render_frames(timeline, face, renderer, lip_aperture)):
                luminance.append(round(frame.mean_luminance, 6))
                video.write(frame.images[VIDEO])
                if frame_files is not None:
                    frame_files.put((n, frame.images[FRAMES]))
                if progress:
                    progress(n + 1, timeline.frame_count)
            if frame_files is not None:
                frame_files.close()
            video_paths = video.close()
        except BaseException:
            video.abort()
            if frame_files is not None:
                frame_files.abandon()
            raise
        render_info = renderer.describe()

    tracks = timeline.tracks
    tracks_path = write_atomic(stem.with_name(stem.name + ".tracks.csv"), tracks.to_csv())
    grid_path = write_textgrid(
        stem.with_name(stem.name + ".TextGrid"),
        tracks.segments,
        timeline.events,
        end=float(timeline.duration),
        intervals=None
        if timeline.blinks is None
        else {blink_model.TIER: timeline.blinks.intervals()},
    )
    outputs_written = [*video_paths, tracks_path, grid_path]
    digests = {p.name: sha256(p) for p in outputs_written}
    digests.update(dict(sorted(frame_digests.items())))
    files = {"video": out_path.name, "tracks": tracks_path.name, "textgrid": grid_path.name}
    encoding = {
        "video": {**colour.describe("bt709", "8-bit"), **video.targets[0].describe()},
    }
    if webm_path is not None:
        files["webm"] = webm_path.name
        encoding["webm"] = {**colour.describe("bt709", "8-bit"), **video.targets[1].describe()}
    frames_record = None
    if fmt is not None:
        frames_record = {
            "folder": frames_dir.name,
            "pattern": f"{stem.name}_%05d{fmt.suffix}",
            "count": timeline.frame_count,
            "format": fmt.name,
        }
        encoding["frames"] = {"format": fmt.name, **colour.describe(fmt.transfer, fmt.bits)}
    sidecar = {
        "format": FORMAT,
        "input": input_label or (text if isinstance(text, str) else "tracks"),
        "fps": fps_string(fps),
        "frame_count": timeline.frame_count,
        "duration_s": round(float(timeline.duration), 9),
        "frame_time": "frame n is shown at n / fps seconds",
        "lead_in_frames": timeline.lead_in_frames,
        "lead_out_frames": timeline.lead_out_frames,
        "phonemes": [seg.as_dict() for seg in tracks.segments],
        "events": [{"time": t, "label": lab} for t, lab in timeline.events],
        "blinks": blink_record(timeline),
        "model": {
            "muscle_model": "waters1987",
            "blending": tracks.method,
            "blending_params": tracks.params,
            "face": face.name,
            "face_source": face.origin,
            "rig": face.rig,
            "speaking_rate": s.rate,
        },
        "settings": settings_record(s),
        "render": render_info,
        "encoding": encoding,
        "measures": {
            "lip_aperture_mm": lip_aperture,
            "mean_luminance": luminance,
            "mean_luminance_overall": round(float(np.mean(luminance)), 6),
            "luminance_definition": "relative luminance Y (BT.709 weights) of linear light "
            "clipped to [0, 1], mean over the frame",
        },
        "software": software_versions(),
        "files": files,
        "sha256": digests,
    }
    if frames_record is not None:
        sidecar["frames"] = frames_record  # "files" stays a flat name -> file map
    if equalised is not None:
        sidecar["measures"]["luminance_equalisation"] = equalised.as_dict()
    if audio_record is not None:
        sidecar["audio_offset_ms"] = audio_record["audio_offset_ms"]
        sidecar["audio"] = {
            **audio_record,
            "codec_mp4": s.audio_codec,
            "codec_webm": "opus" if s.webm else None,
            "source": str(s.audio) if isinstance(s.audio, str | Path) else "samples",
            "source_sha256": hashlib.sha256(audio.samples.tobytes()).hexdigest(),
        }
    write_sidecar(stem.with_name(stem.name + ".json"), sidecar)
    return sidecar
