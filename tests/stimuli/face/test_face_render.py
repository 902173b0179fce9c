"""The rendered faces read as faces: OpenCV's Haar face detectors find them, the eyes
have highlights, and skin, lips, teeth, tongue and eyes have distinct colours on screen.

Renders are 640x480 (the detectors' check) through the project's renderer in this process.
"""

from __future__ import annotations

import numpy as np
import pytest

from stimuli.face.loader import load_face

cv2 = pytest.importorskip("cv2")
pytestmark = pytest.mark.render

PRESETS = ("default", "adult_female", "adult_male", "child")
OPEN = {"jaw_deg": 14.0, "risorius_l": 0.1, "risorius_r": 0.1}  # /AA/


def renders(face, view, poses, size=(640, 480), parts=None, antialias="none",
            background="grey18"):  # fmt: skip
    """sRGB uint8 images of the poses in a view through lipstim's renderer (no supersampling:
    the detectors do not need it), and the camera it framed."""
    from stimuli.designs.pipeline.outputs import coded_output as output
    from stimuli.face.params import load_face_table
    from stimuli.render.renderer import FaceRenderer

    with FaceRenderer(
        parts or face.parts,
        view=view,
        size=size,
        antialias=antialias,
        outputs=[output("srgb", "srgb", "uint8")],
        landmarks=face.landmarks,
        face_table=None if parts else dict(load_face_table(face.name).data),
        background=background,
    ) as r:
        return [r.render(face.pose(p)) for p in poses], r.camera


def flat(face, colours: dict):
    """The face's parts with flat colours per part (to find each part's pixels)."""
    from stimuli.face.mesh import Part

    out = {}
    for name, p in face.parts.items():
        c = np.broadcast_to(np.asarray(colours.get(name, (0.0, 0.0, 0.0))), p.colours.shape)
        out[name] = Part(name, p.vertices, p.faces, c.copy(), {"roughness": 1.0, "metallic": 0.0})
    if "skin" in colours and "lips" in colours:
        # Lip vertices: the skin's own paint says which (nearer the lips' colour, taken at the
        # lower lip's outer midpoint, than the cheek's).
        col = face.parts["skin"].colours
        lip_c = col[int(face.landmarks["lower_lip_outer_index"])]
        v = face.parts["skin"].vertices
        cheek = np.argmin(
            np.linalg.norm(v - (face.landmarks["mouth_corner_l"] + [10.0, 15.0, 0.0]), axis=1)
        )
        lip = np.linalg.norm(col - lip_c, axis=1) < np.linalg.norm(col - col[cheek], axis=1)
        out["skin"].colours[lip] = colours["lips"]
    return out


def project(view, points, size):
    """Pixel (column, row) of world points in a view (pinhole, as the renderer's camera)."""
    pose = view.pose()
    rel = (np.asarray(points) - pose[:3, 3]) @ pose[:3, :3]  # camera frame (-z ahead)
    f = 0.5 * size[1] / np.tan(np.radians(view.yfov_deg) / 2)
    col = size[0] / 2 + f * rel[:, 0] / -rel[:, 2]
    row = size[1] / 2 - f * rel[:, 1] / -rel[:, 2]
    return np.stack([col, row], -1)


def detect(cascade_name, image, neighbours=3):
    """OpenCV's stock Haar cascade on the grey image: boxes with at least ``neighbours``
    overlapping detections, scanning scales 5% apart (1.1, the usual default, skips scales at
    which the weak profile cascade fires on these renders)."""
    cascade = cv2.CascadeClassifier(cv2.data.haarcascades + cascade_name)
    grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    return cascade.detectMultiScale(
        grey, scaleFactor=1.05, minNeighbors=neighbours, minSize=(80, 80)
    )


@pytest.mark.parametrize(
    "name, view",
    [(name, "front") for name in PRESETS]
    + [("default", "three-quarter"), ("child", "three-quarter")],
)
def test_frontal_detector_finds_the_face_open_and_closed(name, view):
    face = load_face(name)
    images, cam = renders(face, view, [{}, OPEN])
    for image, label in zip(images, ("closed", "open"), strict=True):
        found = detect("haarcascade_frontalface_default.xml", image)
        assert len(found) >= 1, (name, view, label)
        # ... around the face: the box holds both eyes and the mouth.
        x, y, w, h = max(found, key=lambda b: b[2] * b[3])
        pts = project(
            cam,
            [
                face.landmarks["eye_centre_l"],
                face.landmarks["eye_centre_r"],
                face.landmarks["upper_lip_inner"],
            ],
            (640, 480),
        )
        assert np.all(
            (pts[:, 0] > x) & (pts[:, 0] < x + w) & (pts[:, 1] > y) & (pts[:, 1] < y + h)
        ), (name, view, label)


@pytest.mark.parametrize("name", PRESETS)
def test_profile_detector_finds_the_face_open_and_closed(name):
    # OpenCV's profile cascade is the weaker of the two: on these renders (scale step 1.05) it
    # fires with 5-12 neighbouring detections; 3 is asked for here.
    face = load_face(name)
    images, _ = renders(face, "profile", [{}, OPEN])
    for image, label in zip(images, ("closed", "open"), strict=True):
        assert len(detect("haarcascade_profileface.xml", image, neighbours=3)) >= 1, (name, label)


def test_eyes_have_highlights_and_faces_have_distinct_colours():
    face = load_face("default")
    (image,), cam = renders(face, "front", [{}])
    lum = image.astype(float) @ [0.2126, 0.7152, 0.0722]
    for side in ("l", "r"):
        c = face.landmarks[f"eye_centre_{side}"]
        col, row = project(cam, [c + [0, 0, 12.0]], (640, 480))[0]
        patch = lum[int(row) - 8 : int(row) + 9, int(col) - 12 : int(col) + 13]
        # A specular highlight: the brightest eye pixel outshines the sclera (its 75th
        # percentile) and is near white.
        assert patch.max() > np.percentile(patch, 75) + 25 and patch.max() > 200, side
    # Distinct colours on screen: skin, lips, teeth and tongue in an open mouth, each measured
    # over its own pixels (found by rendering the parts in flat, unlit key colours).
    keys = {
        "skin": (0, 1, 0),
        "lips": (0, 0, 1),
        "teeth_upper": (1, 1, 0),
        "teeth_lower": (1, 1, 0),
        "tongue": (1, 0, 1),
    }
    (open_img,), _ = renders(face, "mouth", [OPEN])
    (key_img,), _ = renders(face, "mouth", [OPEN], parts=flat(face, keys))
    rgb = {}
    for name, k in (
        ("skin", (0, 1, 0)),
        ("lips", (0, 0, 1)),
        ("teeth", (1, 1, 0)),
        ("tongue", (1, 0, 1)),
    ):
        want = np.asarray(k) > 0
        mask = np.all((key_img > 20) == want, axis=-1) & (key_img.max(axis=-1) > 20)
        assert mask.sum() > 200, name
        rgb[name] = open_img[mask].mean(axis=0)

    def sat(c):
        c = c / 255.0
        return (c.max() - c.min()) / max(c.max(), 1e-6)

    assert sat(rgb["teeth"]) < 0.3 and rgb["teeth"].max() > 150  # off-white
    assert sat(rgb["lips"]) > sat(rgb["skin"]) + 0.05  # redder than the skin
    assert rgb["tongue"].max() < rgb["teeth"].max()  # in the mouth, darker than the teeth
    for a in rgb:
        for b in rgb:
            if a < b:
                assert np.linalg.norm(rgb[a] - rgb[b]) > 20, (a, b, rgb[a], rgb[b])
