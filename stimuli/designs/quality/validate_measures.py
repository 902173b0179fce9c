"""Per-frame articulatory measures of a rendered stimulus, taken again on its posed face.

The sidecar records only the lip aperture.  For the validation report (:mod:`.validate`),
:func:`measure_stimulus` reads the stimulus's tracks (``NAME.tracks.csv``, one row per video
frame) and loads the face its sidecar names (``settings.face``, else ``model.face``), poses
the face at every frame as the renderer did (the tracks row; the rest pose on lead-in and
lead-out frames) and measures each pose with :mod:`stimuli.face.measures`:

=====================  ====  ==========================================================
measure                unit  what
=====================  ====  ==========================================================
``lip_aperture_mm``    mm    inner-lip gap at the midline (0: lips touch)
``lip_width_mm``       mm    corner-to-corner distance
``lip_protrusion_mm``  mm    forward move of the lip midpoints from rest
``jaw_deg``            deg   rotation of the lower teeth about the jaw axis (opening > 0)
``incisor_gap_mm``     mm    upper incisor edge height minus lower incisor edge height
``lip_to_incisor_mm``  mm    lower lip to the upper teeth's surface (/f v/ contact: ~0)
``tongue_tip_mm``      mm    tongue tip in front of the upper incisor edge (>= 0: shows)
=====================  ====  ==========================================================

:func:`measures_csv` writes them as ``review/NAME.measures.csv``.  A measure the face cannot
give (a rig without teeth or tongue) is left out, with the reason.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import numpy as np

from stimuli.designs.quality.validate_rules import MEASURES
from visemes.errors import LipstimError


@dataclass
class StimulusMeasures:
    """What :func:`measure_stimulus` found.

    Attributes
    ----------
    face : the face's name; ``face_ref`` what the sidecar named (a built-in or a path).
    fps : exact frame rate; frame n is at n / fps s.
    values : measure -> (frame_count,) float64 in the unit of :data:`MEASURES`.
    rest : measure -> its value on the rest pose.
    tracks : channel -> (frame_count,) float64, the tracks the face was posed with (0 on
        lead-in and lead-out frames, where the renderer shows the rest pose).
    unavailable : measure -> why it could not be measured on this face.
    """

    face: str
    face_ref: str
    fps: Fraction
    values: dict[str, np.ndarray]
    rest: dict[str, float]
    tracks: dict[str, np.ndarray]
    unavailable: dict[str, str] = field(default_factory=dict)

    @property
    def frame_count(self) -> int:
        return len(next(iter(self.tracks.values()))) if self.tracks else 0


def _functions() -> dict:
    from stimuli.face import measures as m

    return {
        "lip_aperture_mm": m.lip_aperture_mm,
        "lip_width_mm": m.lip_width_mm,
        "lip_protrusion_mm": m.lip_protrusion_mm,
        "jaw_deg": m.jaw_deg,
        "incisor_gap_mm": m.incisor_gap_mm,
        "lip_to_incisor_mm": m.lip_to_incisor_mm,
        "tongue_tip_mm": m.tongue_tip_mm,
    }


def face_reference(sidecar: dict) -> str | None:
    """The face a sidecar says its stimulus was rendered with (``settings.face``, else
    ``model.face``), or None when it names none (a hand-made or older sidecar)."""
    ref = sidecar.get("settings", {}).get("face") or sidecar.get("model", {}).get("face")
    return str(ref) if ref else None


def measure_stimulus(sidecar: dict, folder: Path, face=None) -> StimulusMeasures:
    """Pose the stimulus's face at every frame of its tracks and measure it.

    ``face`` (a :class:`~stimuli.face.face.Face`) replaces the one the sidecar names.  Raises
    :class:`LipstimError` (one line, why) when the sidecar names no face, the face cannot be
    loaded, the tracks file is missing or unreadable, or its rows are not the frame count.
    """
    from coarticulation.tracks import Tracks
    from stimuli.face.loader import load_face

    ref = face_reference(sidecar)
    if face is None:
        if ref is None:
            raise LipstimError("the sidecar names no face (settings.face)")
        face = load_face(ref)
    name = sidecar.get("files", {}).get("tracks")
    if not name or not (folder / name).is_file():
        raise LipstimError("no tracks file beside the sidecar (files.tracks)")
    fps = Fraction(sidecar["fps"])
    tracks = Tracks.from_csv(folder / name, fps=fps)
    n = int(sidecar["frame_count"])
    if tracks.n_frames != n:
        raise LipstimError(f"{name} has {tracks.n_frames} rows for {n} frames")
    n_in, n_out = int(sidecar.get("lead_in_frames", 0)), int(sidecar.get("lead_out_frames", 0))
    functions = _functions()
    rest_pose = face.pose({})
    rest, unavailable = {}, {}
    for key, fn in functions.items():
        try:
            rest[key] = fn(face, rest_pose)
        except (KeyError, IndexError, ValueError) as exc:
            unavailable[key] = f"face '{face.name}' lacks {exc} for {key}"
    values = {k: np.empty(n, dtype=np.float64) for k in rest}
    seen: dict[bytes, int] = {}  # a frame whose tracks row repeats an earlier one's is copied
    for k in range(n):
        body = n_in <= k < n - n_out
        row = tracks.values[k].tobytes() if body else b"rest"
        if row in seen:
            for key in rest:
                values[key][k] = values[key][seen[row]]
            continue
        seen[row] = k
        posed = face.pose(tracks.frame(k)) if body else rest_pose
        for key in rest:
            values[key][k] = functions[key](face, posed)
    shown = {c: tracks.channel(c).astype(np.float64).copy() for c in tracks.channels}
    for c in shown.values():
        c[:n_in] = 0.0
        c[n - n_out :] = 0.0
    return StimulusMeasures(face.name, ref or face.name, fps, values, rest, shown, unavailable)


def frames_in(start: float, end: float, fps: Fraction, n_frames: int) -> np.ndarray:
    """Indices of the frames shown during [start, end): frame n at n / fps."""
    n = np.arange(n_frames)
    t = n * fps.denominator / fps.numerator
    return n[(t >= start - 1e-9) & (t < end - 1e-9)]


def nearest_midpoint(frames: np.ndarray, start: float, end: float, fps: Fraction) -> int:
    """The frame of ``frames`` nearest the segment's midpoint (the earlier on a tie)."""
    t = frames * fps.denominator / fps.numerator
    return int(frames[int(np.argmin(np.abs(t - (start + end) / 2)))])


def frame_labels(phonemes: list[dict], fps: Fraction, n_frames: int) -> list[str]:
    """The phoneme shown at each frame (``""`` where none covers it)."""
    labels = [""] * n_frames
    for seg in phonemes:
        for k in frames_in(seg["start"], seg["end"], fps, n_frames):
            labels[int(k)] = seg["symbol"]
    return labels


def measures_csv(m: StimulusMeasures, phonemes: list[dict]) -> str:
    """``review/NAME.measures.csv``: ``frame, time_s, phoneme``, then every measure (six
    decimals: 1 nm, 1 microdegree), one row per video frame."""
    keys = [k for k in MEASURES if k in m.values]
    labels = frame_labels(phonemes, m.fps, m.frame_count)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["frame", "time_s", "phoneme", *keys])
    for k in range(m.frame_count):
        t = float(Fraction(k) / m.fps)
        row = [k, f"{t:.6f}", labels[k]]
        row += [_fixed(m.values[key][k]) for key in keys]
        w.writerow(row)
    return buf.getvalue()


def _fixed(v: float) -> str:
    text = f"{v:.6f}"
    return "0.000000" if text == "-0.000000" else text
