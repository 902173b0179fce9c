"""Where the face and the mouth are in a stimulus's frames, in pixels.

Degradations in cycles per face need the face's width in pixels, and mouth-only masks need
the mouth's centre and size.  Both follow from the face (its rest landmarks) and the camera
(the view preset and the frame size) by the same pinhole projection the renderer uses
(pyrender's ``PerspectiveCamera``: vertical field of view ``yfov``, aspect width / height),
so nothing has to be measured in the images.

* ``face_px``: the horizontal extent, in pixels, of the skin between 5 mm above and below the
  cheekbone (zygoma) landmarks, i.e. the head's silhouette width at cheek height in this
  view.  Studies define "face width" differently; pass ``face_px`` yourself to use another.
* ``mouth``: the projected rest mouth centre, and the rest corner-to-corner width (mm) times
  the pixels per mm at the mouth's distance from the camera (so that a profile view, where
  the corners overlap, still gets a box that holds the lips); :meth:`mouth_box` widens that
  into a box that also holds the open jaw.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from visemes.errors import LipstimError


@dataclass(frozen=True)
class Framing:
    """The face's scale and the mouth's place in a ``width`` x ``height`` frame (pixels,
    origin at the top-left corner, rows down)."""

    view: str
    width: int
    height: int
    face_px: float
    mouth_cx: float
    mouth_cy: float
    mouth_width_px: float

    def mouth_box(
        self, width_scale: float = 2.0, height_scale: float = 1.5, down_shift: float = 0.15
    ) -> tuple[float, float, float, float]:
        """``(cx, cy, w, h)``: a box ``width_scale`` mouth widths wide and ``height_scale``
        high, its centre ``down_shift`` mouth widths below the rest mouth centre (the jaw
        opens downwards)."""
        mw = self.mouth_width_px
        return (
            self.mouth_cx,
            self.mouth_cy + down_shift * mw,
            width_scale * mw,
            height_scale * mw,
        )

    def as_dict(self) -> dict:
        return {k: (round(v, 3) if isinstance(v, float) else v) for k, v in asdict(self).items()}


def project(points: np.ndarray, view, size: tuple[int, int]) -> np.ndarray:
    """``(N, 3)`` world points (mm) -> ``(N, 2)`` pixel coordinates ``(x, y)`` for a view
    (``stimuli.render`` ``View``: eye, target, up, yfov) and frame ``size = (W, H)``."""
    width, height = size
    pose = view.pose()
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    cam = (pts - pose[:3, 3]) @ pose[:3, :3]  # world -> camera (columns are the axes)
    depth = -cam[:, 2]
    if np.any(depth <= 0):
        raise LipstimError(f"view '{view.name}': some face points are behind the camera")
    f = 1.0 / math.tan(math.radians(view.yfov_deg) / 2.0)
    aspect = width / height
    x_ndc = f / aspect * cam[:, 0] / depth
    y_ndc = f * cam[:, 1] / depth
    return np.column_stack([(x_ndc + 1.0) / 2.0 * width, (1.0 - y_ndc) / 2.0 * height])


def framing_for(face, view_name: str, size: tuple[int, int]) -> Framing:
    """The framing of ``face`` (a :class:`stimuli.face.face.Face`) seen through a view."""
    from stimuli.render.scene import frame_camera, load_view

    # The same camera the renderer frames for this face (stimuli.render.scene).
    view = frame_camera(load_view(view_name), face.parts, face.landmarks, size[0] / size[1])
    skin = face.parts["skin"].vertices
    lm = face.landmarks
    cheek_y = 0.5 * (lm["zygoma_l"][1] + lm["zygoma_r"][1])
    band = skin[np.abs(skin[:, 1] - cheek_y) <= 5.0]
    xs = project(band, view, size)[:, 0]
    centre = project(lm["mouth_center"], view, size)[0]
    depth = float(np.dot(view.pose()[:3, 2], view.pose()[:3, 3] - lm["mouth_center"]))
    px_per_mm = (size[1] / 2.0) / math.tan(math.radians(view.yfov_deg) / 2.0) / depth
    mouth_mm = float(np.linalg.norm(lm["mouth_corner_l"] - lm["mouth_corner_r"]))
    return Framing(
        view=view_name,
        width=int(size[0]),
        height=int(size[1]),
        face_px=float(xs.max() - xs.min()),
        mouth_cx=float(centre[0]),
        mouth_cy=float(centre[1]),
        mouth_width_px=mouth_mm * px_per_mm,
    )


def framing_from_sidecar(sidecar: dict) -> Framing:
    """The framing of a rendered stimulus, from its sidecar (face name, view and size)."""
    from stimuli.face.loader import load_face

    try:
        render = sidecar["render"]
        face_name = sidecar["model"]["face"]
        size = (int(render["width"]), int(render["height"]))
        view = render["view"]
    except (KeyError, TypeError, ValueError):
        raise LipstimError(
            "the sidecar has no render.view/width/height or model.face, so the face's size in "
            "pixels is unknown; give face_px= (and the mouth box) explicitly"
        ) from None
    return framing_for(load_face(face_name), view, size)
