"""One stimulus, end to end: input -> segments -> tracks -> posed face -> frames -> files.

For ``out/aba.mp4`` it writes, each atomically:

* ``out/aba.mp4``: H.264, yuv420p, constant frame rate, BT.709;
* ``out/aba.tracks.csv``: the tracks, one row per frame (``time`` = n / fps);
* ``out/aba.TextGrid``: phones and events tiers;
* ``out/aba.json``: the sidecar (inputs, phonemes with times, model and parameters, frame
  count, fps, encoding, renderer, software versions and the sha256 of every output).
"""

from __future__ import annotations

import json
import platform
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

import numpy as np

from coarticulation.blending import make_tracks
from coarticulation.timebase import fps_string, parse_fps
from coarticulation.tracks import Tracks
from stimuli.encode.colour import Encoding, encode_frame, mean_luminance, transfer_lut
from stimuli.encode.ffmpeg import VideoWriter, ffmpeg_version
from stimuli.encode.files import sha256, write_atomic
from stimuli.encode.frames import write_png
from stimuli.face.face import Face, load_face
from stimuli.render.pyrender_adapter import FaceRenderer
from visemes.errors import LipstimError
from visemes.inventory import load_inventory
from visemes.parse import segments_from_input
from visemes.segments import SILENCE
from visemes.textgrid import write_textgrid

PACKAGES = (
    "lipstim",
    "numpy",
    "scipy",
    "trimesh",
    "pyrender",
    "PyOpenGL",
    "OpenImageIO",
    "colour-science",
    "imageio-ffmpeg",
    "praatio",
)


@dataclass
class Settings:
    """Everything that determines a stimulus besides its input text."""

    fps: str = "30"
    size: tuple[int, int] = (640, 480)
    view: str = "front"
    face: str = "default"
    method: str = "waters-parke"
    rate: float = 1.0
    crf: int = 18
    preset: str = "medium"
    gl: str | None = None
    frames: bool = False
    extra: dict = field(default_factory=dict)


def software_versions() -> dict[str, str]:
    """Versions of lipstim and its key dependencies, plus Python and ffmpeg."""
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    out["ffmpeg"] = ffmpeg_version()
    return out


def events_of(tracks: Tracks) -> list[tuple[float, str]]:
    """Closure onset and release of each bilabial, peak opening of each vowel (seconds)."""
    inventory = load_inventory()
    events = []
    jaw = tracks.channel("jaw_deg")
    times = tracks.times
    for seg in tracks.segments:
        if seg.symbol in ("B", "P", "M"):
            events += [
                (seg.start, f"closure_onset:{seg.symbol}"),
                (seg.end, f"release:{seg.symbol}"),
            ]
        elif seg.symbol != SILENCE and inventory[seg.symbol].is_vowel:
            inside = (times >= seg.start) & (times < seg.end)
            if inside.any():
                k = np.flatnonzero(inside)[np.argmax(jaw[inside])]
                events.append((float(times[k]), f"peak_opening:{seg.symbol}"))
    return sorted(events)


def render_stimulus(
    text: str,
    out_path: str | Path,
    settings: Settings | None = None,
    face: Face | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict:
    """Render one stimulus and write its files; returns the sidecar dict.

    Parameters
    ----------
    text : the input (``"a/b/a"`` shorthand or an ARPAbet string).
    out_path : the video path; must end in ``.mp4``.  Its folder is created.
    settings : rendering and encoding settings.
    face : an already loaded face (else ``settings.face`` is loaded).
    progress : called as ``progress(frames_done, frames_total)``.
    """
    s = settings or Settings()
    out_path = Path(out_path)
    if out_path.suffix.lower() != ".mp4":
        raise LipstimError(f"output '{out_path}' must end in .mp4")
    out_path.parent.mkdir(parents=True, exist_ok=True)
    stem = out_path.with_suffix("")
    fps = parse_fps(s.fps)
    segments = segments_from_input(text, rate=s.rate)
    tracks = make_tracks(segments, fps=fps, method=s.method)
    segments = tracks.segments  # the lead-out silence now ends with the last frame
    face = face or load_face(s.face)
    encoding = Encoding("gamma-2.2", "bt709")
    lut = transfer_lut(encoding.source, encoding.transfer)
    png_lut = transfer_lut(encoding.source, "srgb") if s.frames else None
    frames_dir = stem.parent / f"{stem.name}_frames"
    if s.frames:
        frames_dir.mkdir(exist_ok=True)

    luminance = []
    lip_aperture = []
    with FaceRenderer(face.parts, view=s.view, size=s.size, backend=s.gl) as renderer:
        with VideoWriter(out_path, s.size, fps, crf=s.crf, preset=s.preset) as video:
            for n in range(tracks.n_frames):
                posed = face.pose(tracks.frame(n))
                lip_aperture.append(round(face.lip_aperture(posed["skin"]), 4))
                frame = renderer.render(posed)
                luminance.append(round(mean_luminance(frame), 6))
                video.write(encode_frame(frame, lut))
                if s.frames:
                    write_png(
                        frames_dir / f"{stem.name}_{n:05d}.png",
                        encode_frame(frame, png_lut),
                        {
                            "lipstim:stimulus": stem.name,
                            "lipstim:frame": str(n),
                            "lipstim:time": repr(float(n / fps)),
                            "lipstim:fps": fps_string(fps),
                        },
                    )
                if progress:
                    progress(n + 1, tracks.n_frames)
        render_info = {
            "backend": renderer.backend,
            "gl_renderer": renderer.gl_renderer,
            "gl_version": renderer.gl_version,
            "antialias": renderer.antialias,
            "msaa_samples": renderer.msaa_samples,
            "view": s.view,
            "width": s.size[0],
            "height": s.size[1],
        }

    tracks_path = write_atomic(stem.with_name(stem.name + ".tracks.csv"), tracks.to_csv())
    grid_path = write_textgrid(
        stem.with_name(stem.name + ".TextGrid"),
        segments,
        events_of(tracks),
        end=float(tracks.n_frames / fps),
    )
    outputs = {p.name: sha256(p) for p in (out_path, tracks_path, grid_path)}
    sidecar = {
        "format": "lipstim-stimulus/1",
        "input": text,
        "fps": fps_string(fps),
        "frame_count": tracks.n_frames,
        "duration_s": round(float(tracks.n_frames / fps), 9),
        "phonemes": [seg.as_dict() for seg in segments],
        "events": [{"time": round(t, 6), "label": lab} for t, lab in events_of(tracks)],
        "model": {
            "muscle_model": "waters1987",
            "blending": tracks.method,
            "blending_params": tracks.params,
            "face": face.name,
            "face_source": face.origin,
            "rig": face.rig,
            "speaking_rate": s.rate,
        },
        "render": render_info,
        "encoding": {
            **encoding.describe(),
            "video": "h264 yuv420p bt709 tv-range cfr",
            "crf": s.crf,
            "preset": s.preset,
        },
        "measures": {"lip_aperture_mm": lip_aperture, "mean_luminance": luminance},
        "software": software_versions(),
        "files": {"video": out_path.name, "tracks": tracks_path.name, "textgrid": grid_path.name},
        "sha256": outputs,
    }
    write_atomic(
        stem.with_name(stem.name + ".json"), json.dumps(sidecar, indent=2, sort_keys=True) + "\n"
    )
    return sidecar
