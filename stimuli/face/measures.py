"""Articulatory measurements on a deformed face, from its landmarks (millimetres, degrees).

These are what the coarticulation tests assert on and what ``lipstim tracks --measures``
writes: every number is read off the posed geometry that :meth:`Face.pose` returns, never off
the tracks that produced it.

* ``lip_aperture_mm``: vertical inner-lip gap at the midline (upper minus lower inner-lip
  point); 0 when the lips touch, negative if they interpenetrate.
* ``lip_width_mm``: corner-to-corner distance.
* ``lip_protrusion_mm``: forward (+z) displacement of the lip midpoints (the upper and lower
  vermilion points at the midline), averaged, relative to the rest pose.
* ``jaw_deg``: the rotation actually applied to the lower teeth, recovered from their posed
  vertices about the jaw axis (positive opens).
* ``incisor_gap_mm``: vertical distance from the upper incisor edge down to the lower incisor
  edge; negative while the lower incisors are behind and above the upper edge (overbite).
  The lower edge is the rest landmark rotated by the measured jaw angle, as the lower teeth
  ride the jaw rigidly.
* ``lip_to_incisor_mm``: distance from the upper incisor edge to the nearest point of the
  lower lip's inner contour (labiodental contact at about 0).
* ``tongue_tip_mm``: how far the tongue's most anterior point lies in front of the upper
  incisor edge (>= 0: the tip shows between the teeth).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping

import numpy as np

from coarticulation.tracks import Tracks
from stimuli.face.face import Face
from stimuli.muscles.hinge import rotate_about_axis
from visemes.segments import Segment

COLUMNS = (
    "time",
    "phoneme",
    "lip_aperture_mm",
    "lip_width_mm",
    "lip_protrusion_mm",
    "jaw_deg",
    "incisor_gap_mm",
)


def _point(face: Face, skin: np.ndarray, name: str) -> np.ndarray:
    return skin[int(face.landmarks[name])]


def lip_aperture_mm(face: Face, posed: Mapping[str, np.ndarray]) -> float:
    """Inner-lip gap at the midline, mm (negative means the lips interpenetrate)."""
    skin = posed["skin"]
    up = _point(face, skin, "upper_lip_inner_index")
    lo = _point(face, skin, "lower_lip_inner_index")
    return float(up[1] - lo[1])


def min_lip_gap_mm(face: Face, posed: Mapping[str, np.ndarray]) -> float:
    """Smallest vertical gap between paired upper and lower inner-lip contour points, mm,
    along the whole mouth (negative anywhere means the lips pass through each other)."""
    skin = posed["skin"]
    up = skin[np.asarray(face.landmarks["upper_lip_contour_index"], dtype=int)]
    lo = skin[np.asarray(face.landmarks["lower_lip_contour_index"], dtype=int)]
    return float(np.min(up[:, 1] - lo[:, 1]))


def lip_width_mm(face: Face, posed: Mapping[str, np.ndarray]) -> float:
    """Corner-to-corner distance, mm."""
    skin = posed["skin"]
    left = _point(face, skin, "mouth_corner_l_index")
    right = _point(face, skin, "mouth_corner_r_index")
    return float(np.linalg.norm(left - right))


def lip_protrusion_mm(face: Face, posed: Mapping[str, np.ndarray]) -> float:
    """Mean forward (+z) displacement of the upper and lower lip midpoints from rest, mm."""
    rest, skin = face.parts["skin"].vertices, posed["skin"]
    idx = [int(face.landmarks[k]) for k in ("upper_lip_outer_index", "lower_lip_outer_index")]
    return float(np.mean(skin[idx, 2] - rest[idx, 2]))


def _jaw(face: Face):
    return face.jaws["teeth_lower"]


def jaw_deg(face: Face, posed: Mapping[str, np.ndarray]) -> float:
    """The jaw rotation applied to the lower teeth, degrees (positive opens).

    Recovered as the rotation about the jaw axis that best maps the rest lower-teeth
    vertices onto the posed ones (exact for a rigid rotation).
    """
    jaw = _jaw(face)
    axis, pivot = jaw.axis, jaw.pivot
    v0 = face.parts["teeth_lower"].vertices - pivot
    v1 = np.asarray(posed["teeth_lower"]) - pivot
    v0 = v0 - np.outer(v0 @ axis, axis)
    v1 = v1 - np.outer(v1 @ axis, axis)
    sin = float(np.sum(np.cross(v0, v1) @ axis))
    cos = float(np.sum(v0 * v1))
    return float(np.degrees(np.arctan2(sin, cos)))


def lower_incisor_edge(face: Face, posed: Mapping[str, np.ndarray]) -> np.ndarray:
    """(3,) mm: the lower incisor edge landmark carried by the measured jaw rotation."""
    jaw = _jaw(face)
    rest = np.asarray(face.landmarks["lower_incisor_edge"], dtype=np.float64)[None, :]
    angle = np.radians(jaw_deg(face, posed))
    return rotate_about_axis(rest, jaw.pivot, jaw.axis, angle)[0]


def incisor_gap_mm(face: Face, posed: Mapping[str, np.ndarray]) -> float:
    """Upper incisor edge height minus lower incisor edge height, mm (negative: overbite)."""
    upper = np.asarray(face.landmarks["upper_incisor_edge"], dtype=np.float64)
    return float(upper[1] - lower_incisor_edge(face, posed)[1])


def lip_to_incisor_mm(face: Face, posed: Mapping[str, np.ndarray]) -> float:
    """How close the lower lip comes to the upper incisors, mm (the /f v/ contact).

    The smallest distance from the lower lip's vertices (the ``lower_lip_region_index``
    landmark where the face has it, else its inner contour) to the surface of the posed
    ``teeth_upper`` mesh (exact; :func:`~stimuli.face.geometry.min_point_triangle_distance`
    measures only the pairs that can be nearest, about 50 ms a frame on the default face).  A
    face without upper teeth measures to the ``upper_incisor_edge`` point instead.
    """
    key = (
        "lower_lip_region_index"
        if "lower_lip_region_index" in face.landmarks
        else ("lower_lip_contour_index")
    )
    lower = posed["skin"][np.asarray(face.landmarks[key], dtype=int)]
    teeth = face.parts.get("teeth_upper")
    if teeth is None:
        upper = np.asarray(face.landmarks["upper_incisor_edge"], dtype=np.float64)
        return float(np.min(np.linalg.norm(lower - upper, axis=1)))
    from stimuli.face.geometry import min_point_triangle_distance

    vertices = posed.get("teeth_upper", teeth.vertices)
    return min_point_triangle_distance(lower, vertices, teeth.faces)


def tongue_tip_mm(face: Face, posed: Mapping[str, np.ndarray]) -> float:
    """Most anterior tongue point's z minus the upper incisor edge's z, mm."""
    upper = np.asarray(face.landmarks["upper_incisor_edge"], dtype=np.float64)
    return float(np.max(np.asarray(posed["tongue"])[:, 2]) - upper[2])


def measure(face: Face, posed: Mapping[str, np.ndarray]) -> dict[str, float]:
    """The ``--measures`` quantities of one posed frame (no time or phoneme)."""
    return {
        "lip_aperture_mm": lip_aperture_mm(face, posed),
        "lip_width_mm": lip_width_mm(face, posed),
        "lip_protrusion_mm": lip_protrusion_mm(face, posed),
        "jaw_deg": jaw_deg(face, posed),
        "incisor_gap_mm": incisor_gap_mm(face, posed),
    }


def segment_at(segments: list[Segment], t: float) -> Segment:
    """The segment with start <= t < end (the last one also owns its end time)."""
    for seg in segments:
        if seg.start <= t < seg.end:
            return seg
    return segments[-1] if t >= segments[-1].start else segments[0]


def measure_tracks(tracks: Tracks, face: Face) -> list[dict]:
    """Pose ``face`` at every frame of ``tracks`` and measure it: one dict per frame with
    ``time``, ``phoneme`` (ARPAbet label of the segment shown) and the measures."""
    rows = []
    for n, t in enumerate(tracks.times.tolist()):
        posed = face.pose(tracks.frame(n))
        label = segment_at(tracks.segments, t).label if tracks.segments else ""
        rows.append({"time": t, "phoneme": label, **measure(face, posed)})
    return rows


def measures_csv(rows: list[dict]) -> str:
    """CSV text of :func:`measure_tracks` rows (columns :data:`COLUMNS`, floats round-trip)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for row in rows:
        w.writerow([row[c] if c == "phoneme" else repr(float(row[c])) for c in COLUMNS])
    return buf.getvalue()
