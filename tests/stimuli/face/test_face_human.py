"""The MakeHuman talker ("human", the default face): its asset, its head, its articulation.

Everything is measured on the posed mesh or on real renders through lipstim's renderer;
renders with flat colours per part stand in for part-ID images (:func:`flat`).
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from test_face_render import detect, flat, project, renders

from stimuli.face import measures as M
from stimuli.face.face import DEFAULT_FACE
from stimuli.face.geometry import boundary_loops, intersecting_pairs
from stimuli.face.loader import load_face
from stimuli.face.makehuman import asset, head, obj, target
from stimuli.face.subdivide import catmull_clark
from visemes.errors import LipstimError
from visemes.targets import load_targets

BODY_VERTICES = 13380  # hm08's body group (vertices 0..13379), MakeHuman's documented count


@pytest.fixture(scope="module")
def face():
    return load_face("human")


@pytest.fixture(scope="module")
def held(face):
    """The face holding each phoneme's target."""
    t = load_targets()
    return {ph: face.pose(dict(t[ph].values)) for ph in ("AA", "IY", "UW", "W", "M", "B", "F")}


def inner_opening_width(face, posed, gap=0.5):
    """Width (mm) of the inner-lip opening: the span in x over which the paired inner contours
    stand more than ``gap`` apart."""
    s = posed["skin"]
    up = s[face.landmarks["upper_lip_contour_index"]]
    lo = s[face.landmarks["lower_lip_contour_index"]]
    x = 0.5 * (up[:, 0] + lo[:, 0])[(up[:, 1] - lo[:, 1]) > gap]
    return float(np.ptp(x)) if x.size else 0.0


# --- the asset ----------------------------------------------------------------------------


def test_human_is_the_default_face():
    assert DEFAULT_FACE == "human"
    assert load_face().name == "human"


def test_assets_are_found_by_metadata_and_checked_against_the_record(tmp_path, monkeypatch):
    path = asset.asset_path(asset.BASE_MESH)
    assert path.name == "base.obj" and path.is_file()
    with pytest.raises(LipstimError, match="anny/data/nothing.obj"):
        asset.asset_path("anny/data/nothing.obj")

    # A changed file: a stand-in distribution whose RECORD hash is another file's.
    import importlib.metadata as md

    fake = tmp_path / "anny" / "x.obj"
    fake.parent.mkdir()
    fake.write_text("v 0 0 0\n")

    class Dist:
        version = asset.VERSION

        def __init__(self):
            entry = md.PackagePath("anny/x.obj")
            entry.hash = md.FileHash("sha256=" + "A" * 43)
            entry.dist = self
            self.files = [entry]

        def locate_file(self, p):
            return tmp_path / p

    monkeypatch.setattr(asset, "_distribution", lambda: Dist())
    with pytest.raises(LipstimError, match=r"x\.obj: changed"):
        asset.asset_path("anny/x.obj")


def test_loading_the_talker_never_imports_anny_or_torch():
    code = (
        "import sys; from stimuli.face.loader import load_face; load_face('human'); "
        "print('anny' in sys.modules, 'torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_obj_groups_and_joints():
    mesh = obj.read_obj(asset.asset_path(asset.BASE_MESH))
    assert len(mesh.group_vertices("body")) == BODY_VERTICES
    assert mesh.groups["body"][0].shape[1] == 4
    left, right = mesh.joint("l-eye"), mesh.joint("r-eye")
    # The eye joints mirror each other; their distance is an adult interpupillary distance.
    assert np.allclose(left * [-1, 1, 1], right, atol=1e-4)
    assert 55 < np.linalg.norm(left - right) * obj.MM_PER_UNIT < 70


def test_target_files_are_read_and_applied_by_hand(tmp_path):
    f = tmp_path / "t.target"
    f.write_text("# a comment\n3 0.1 -0.2 0.3\n\n1 1 0 0  # trailing\n")
    idx, off = target.read_target(f, 5)
    assert idx.tolist() == [3, 1] and off.tolist() == [[0.1, -0.2, 0.3], [1.0, 0.0, 0.0]]
    v = target.apply_targets(np.zeros((5, 3)), [(idx, off, 0.5)])
    assert v[3].tolist() == [0.05, -0.1, 0.15] and v[1].tolist() == [0.5, 0.0, 0.0]
    (tmp_path / "bad.target").write_text("3 0.1 -0.2\n")
    with pytest.raises(LipstimError, match=r"bad\.target:1: not 'index dx dy dz'"):
        target.read_target(tmp_path / "bad.target", 5)
    (tmp_path / "far.target").write_text("9 0 0 0\n")
    with pytest.raises(LipstimError, match=r"far\.target:1: vertex 9"):
        target.read_target(tmp_path / "far.target", 5)
    # A shipped target (gzip) moves the mouth (and the helper teeth inside it).
    real = asset.asset_path("anny/data/mpfb2/targets/mouth/mouth-scale-horiz-incr.target.gz")
    idx, off = target.read_target(real, 19158)
    mesh = obj.read_obj(asset.asset_path(asset.BASE_MESH))
    moved = mesh.vertices[idx] * obj.MM_PER_UNIT
    assert idx.max() < len(mesh.vertices) and np.abs(off).max() > 0
    assert 640 < np.median(moved[:, 1]) < 690  # around the mouth (y of the stomion: 660 mm)
    assert np.all(np.abs(moved[:, 0]) < 60)


# --- the head -----------------------------------------------------------------------------


def test_cut_head_opens_the_mouth_at_the_inner_lip_loop():
    mesh = obj.read_obj(asset.asset_path(asset.BASE_MESH))
    h = head.cut_head(mesh, 474, 493, 622, 5225, 150.0, obj.MM_PER_UNIT)
    assert len(h.mouth_loop) == 38
    assert {474, 493} <= set(h.source[h.mouth_loop].tolist())
    loops = boundary_loops(np.concatenate([h.quads[:, [0, 1, 2]], h.quads[:, [0, 2, 3]]]))
    lengths = sorted(len(lp) for lp in loops)
    assert len(loops) == 2 and 38 in lengths  # the mouth and the cut, nothing else
    cut = max(loops, key=len)
    chin_y = mesh.vertices[5225, 1] * obj.MM_PER_UNIT
    assert np.all(h.vertices[cut, 1] >= chin_y - 150.0)
    assert np.all(h.vertices[cut, 1] < chin_y - 120.0)


def test_catmull_clark_by_hand():
    # A cube: a corner goes to (Q + 2R + (n - 3)P) / n = (1/3 + 2/6) / 3 = 2/9 of the way.
    q = np.array(
        [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    )
    v = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    s, new = catmull_clark(q, 8)
    assert s.shape == (8 + 12 + 6, 8) and new.shape == (24, 4)
    assert np.allclose((s @ v)[0], [2 / 9] * 3)
    assert np.allclose(s.sum(axis=1), 1.0)
    # An open strip of two quads: boundary vertices 3/4 P + 1/8 (b0 + b1), edge midpoints.
    q = np.array([[0, 1, 4, 3], [1, 2, 5, 4]])
    v = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [1, 1, 0], [2, 1, 0]], float)
    s, _ = catmull_clark(q, 6)
    out = s @ v
    assert np.allclose(out[0], [0.125, 0.125, 0]) and np.allclose(out[1], [1, 0, 0])
    # Boundary edge points are midpoints; the inner edge (1-4) averages ends and face points.
    edge_points = {tuple(np.round(p, 6)) for p in out[6:13]}
    assert (0.5, 0.0, 0.0) in edge_points and (1.0, 0.5, 0.0) in edge_points


def test_rig_is_the_same_on_every_mix_of_targets(face):
    """The rig is defined by hm08 vertex index: the landmarks are those vertices."""
    mesh = obj.read_obj(asset.asset_path(asset.BASE_MESH))
    assert face.rig["makehuman"]["distribution"] == "anny==0.6.2"
    up, lo = face.landmarks["upper_lip_inner"], face.landmarks["lower_lip_inner"]
    assert abs(up[0]) < 1e-6 and abs(lo[0]) < 1e-6  # hm08's midline vertices
    # The condyles sit in front of the tragions, at about their height (the jaw joint).
    for side in ("l", "r"):
        c, t = face.landmarks[f"condyle_{side}"], face.landmarks[f"tragion_{side}"]
        assert 0 < c[2] - t[2] < 20 and abs(c[0]) < abs(t[0]) and abs(c[1] - t[1]) < 8
    assert mesh.vertices.shape[0] == 19158


# --- at rest ------------------------------------------------------------------------------


def is_colour(image, rgb):
    """Pixels of a flat-coloured part: its lit colour keeps the hue (dominant channels over
    120, the others under 60)."""
    im = image.astype(int)
    on = np.asarray(rgb) > 0
    return np.all(np.where(on, im > 120, im < 60), axis=-1)


def test_lips_meet_at_rest_without_a_visible_seam(face):
    rest = face.pose({})
    assert 0.0 <= M.lip_aperture_mm(face, rest) < 0.01
    assert M.min_lip_gap_mm(face, rest) >= 0.0
    colours = {"skin": (0.5, 0.5, 0.5), "teeth_upper": (0, 1, 0), "teeth_lower": (0, 1, 0)}
    colours |= {"mouth": (1, 0, 1), "tongue": (1, 0, 1)}
    (image,), _ = renders(face, "front", [{}], size=(1280, 720), parts=flat(face, colours))
    assert int((is_colour(image, (0, 1, 0)) | is_colour(image, (1, 0, 1))).sum()) == 0


def test_no_self_intersection_at_rest_closure_and_wide_jaw(face):
    skin = face.parts["skin"]
    near = np.linalg.norm(skin.vertices - face.landmarks["mouth_center"], axis=1) < 40
    tris = skin.faces[near[skin.faces].all(axis=1)]
    for pose in ({}, {"lip_closure": 1.0, "orbicularis_oris": 0.3}, {"jaw_deg": 25.0}):
        posed = face.pose(pose)["skin"]
        assert intersecting_pairs(posed, tris).shape[0] == 0, pose


@pytest.mark.render
@pytest.mark.parametrize("view", ["front", "three-quarter", "profile", "mouth"])
def test_no_cut_edge_in_any_view(face, view):
    """The chest cut's boundary projects outside every view's frame (at 4:3 and 16:9)."""
    skin = face.parts["skin"]
    loops = boundary_loops(skin.faces)
    cut = max(loops, key=len)
    for size in ((640, 480), (1280, 720)):
        _, cam = renders(face, view, [], size=size)
        px = project(cam, skin.vertices[cut], size)
        inside = (px[:, 0] >= 0) & (px[:, 0] < size[0]) & (px[:, 1] >= 0) & (px[:, 1] < size[1])
        assert not inside.any(), (view, size)


@pytest.mark.render
def test_scalp_under_the_haircut_is_hidden_in_every_view(face):
    """The skin faces marked ``covered`` (the scalp under the haircut) are never drawn by the
    reduced level of detail; drawing them or not gives the same bytes in every view, at rest
    and with the brows raised (the forehead and the hair on it move)."""
    from stimuli.designs.pipeline.outputs import coded_output as output
    from stimuli.face.params import load_face_table
    from stimuli.render.detail import Detail
    from stimuli.render.renderer import FaceRenderer

    skin = face.parts["skin"]
    covered = skin.covered
    assert covered is not None and 1000 < covered.sum() < 0.2 * len(covered)
    # No collapse is allowed at zero limits: the only faces left out are the covered ones.
    only = Detail("covered only", True, ("skin",), 0.0, 0.0, 0.0, 0.0, 0.0)
    table = dict(load_face_table(face.name).data)
    raised = {f"frontalis_{m}_{s}": 1.0 for m in ("inner", "major", "outer") for s in "lr"}
    poses = [{}, {**raised, "jaw_deg": 12.0}]
    for view in ("front", "three-quarter", "profile", "mouth"):
        got = []
        for detail in ("full", only):
            with FaceRenderer(face.parts, view=view, size=(640, 480), detail=detail,
                              outputs=[output("v", "bt709", "uint8")], landmarks=face.landmarks,
                              face_table=table) as r:  # fmt: skip
                if detail is only:
                    assert len(r._drawn["skin"]) == len(skin.faces) - covered.sum()
                got.append([r.render(face.pose(p)).copy() for p in poses])
        for a, b in zip(*got, strict=True):
            assert np.array_equal(a, b), view


# --- articulation (held targets, measured on the posed mesh) --------------------------------


def test_u_and_w_are_rounded_and_protruded(face, held):
    width_i = inner_opening_width(face, held["IY"])
    for ph in ("UW", "W"):
        w = inner_opening_width(face, held[ph])
        assert 0 < w <= 0.5 * width_i, ph
        gain = M.lip_protrusion_mm(face, held[ph]) - M.lip_protrusion_mm(face, held["IY"])
        assert gain >= 5.0, (ph, gain)
        # The opening is round: at least 0.45 as high as it is wide.
        h = M.lip_aperture_mm(face, held[ph])
        assert h >= 0.45 * w, (ph, h, w)


def test_a_is_open_i_is_spread_m_closes_f_meets_the_incisors(face, held):
    rest = face.pose({})
    assert M.lip_aperture_mm(face, held["AA"]) >= 15.0
    assert M.lip_width_mm(face, held["IY"]) >= 1.10 * M.lip_width_mm(face, rest)
    for ph in ("M", "B"):
        assert M.min_lip_gap_mm(face, held[ph]) >= 0.0
        assert M.lip_aperture_mm(face, held[ph]) <= 0.5
    assert M.lip_to_incisor_mm(face, held["F"]) <= 1.0


@pytest.mark.render
def test_visible_teeth_tongue_and_closed_seam_in_renders(face):
    """Front view, flat colours: upper incisors (green), lower teeth (blue), tongue (red),
    cavity (magenta); everything else grey or black."""
    t = load_targets()
    colours = {
        "skin": (0.5, 0.5, 0.5),
        "teeth_upper": (0, 1, 0),
        "teeth_lower": (0, 0, 1),
        "tongue": (1, 0, 0),
        "mouth": (1, 0, 1),
    }
    poses = [dict(t[ph].values) for ph in ("AA", "IY", "UW", "M", "W")]
    images, _ = renders(face, "front", poses, size=(1280, 720), parts=flat(face, colours))

    def count(img, rgb):
        return int(is_colour(img, rgb).sum())

    aa, iy, uw, m, w = images
    assert count(aa, (0, 1, 0)) > 150 and count(aa, (1, 0, 0)) > 150  # /a/: incisors, tongue
    assert count(uw, (0, 1, 0)) <= 0.25 * count(iy, (0, 1, 0))  # /u/ hides the incisors
    assert count(w, (0, 1, 0)) <= 0.25 * count(iy, (0, 1, 0))  # and so does /w/
    gap = sum(count(m, c) for c in ((0, 1, 0), (0, 0, 1), (1, 0, 0), (1, 0, 1)))
    assert gap == 0  # /m/: no pixel through the closed lips


# --- lids and blinks ----------------------------------------------------------------------


@pytest.mark.render
@pytest.mark.parametrize("view", ["front", "three-quarter"])
def test_skin_lids_close_over_the_eyes(face, view):
    colours = {"skin": (0.5, 0.5, 0.5), "eyes": (0, 1, 0)}
    shut = {"eyelid_close_l": 1.0, "eyelid_close_r": 1.0}
    half = {"eyelid_close_l": 0.5, "eyelid_close_r": 0.5}
    images, _ = renders(face, view, [{}, half, shut], parts=flat(face, colours))
    eye = [int(is_colour(im, (0, 1, 0)).sum()) for im in images]
    assert eye[0] > 200 and 0 < eye[1] < eye[0] and eye[2] == 0, eye
    assert "eyelids" not in face.parts  # the lids are the skin's own: no shell


def test_upper_lashes_turn_with_the_lid(face):
    rest = face.parts["lashes"].vertices
    shut = face.pose({"eyelid_close_l": 1.0, "eyelid_close_r": 1.0})["lashes"]
    moved = np.linalg.norm(shut - rest, axis=1) > 1.0
    assert 0.4 < moved.mean() < 0.9  # the upper rows move, the lower rows stay
    assert shut[moved, 1].mean() < rest[moved, 1].mean()


# --- a face detector finds it -------------------------------------------------------------


PROFILE_MISSED = pytest.mark.xfail(
    strict=True,
    reason="On the default grey18 background OpenCV's profile cascade does not find this "
    "head's profile: the skin's luminance is close to the background's and hm08's eye is "
    "nearly hidden in profile (23 eye pixels at 1280x720, the generated face 145). Known gap.",
)


@pytest.mark.render
@pytest.mark.parametrize(
    "view, cascade, background",
    [
        ("front", "haarcascade_frontalface_default.xml", "grey18"),
        ("three-quarter", "haarcascade_frontalface_default.xml", "grey18"),
        ("profile", "haarcascade_profileface.xml", "white"),
        pytest.param("profile", "haarcascade_profileface.xml", "grey18", marks=PROFILE_MISSED),
    ],
)
def test_opencv_detector_finds_the_talker(face, view, cascade, background):
    """OpenCV's stock Haar cascades, asked for three neighbouring detections as on the
    generated faces, at rest and with the mouth open (the profile on the ``white``
    background preset, where the silhouette has contrast)."""
    t = load_targets()
    images, _ = renders(face, view, [{}, dict(t["AA"].values)], background=background)
    for image, label in zip(images, ("rest", "open"), strict=True):
        assert len(detect(cascade, image, neighbours=3)) >= 1, (view, label)


# --- speech on it, under both coarticulation methods ----------------------------------------


@pytest.mark.render
@pytest.mark.slow
@pytest.mark.parametrize("method", ["waters-parke", "cohen-massaro-1993"])
def test_vcv_tokens_pass_every_validation_rule_under_both_methods(face, method, tmp_path):
    """Rendered tokens (160x120, no blinks) checked by lipstim's validation: closure on /b m/,
    labiodental contact on /f/, rounding on /w/, open vowels, the jaw following its track."""
    from stimuli.designs.pipeline.stimulus import Settings, render_stimulus
    from stimuli.designs.quality.validate import validate_stimulus

    settings = Settings(size=(160, 120), method=method, blinks="none")
    for text in ("a/b/a", "u/f/u", "i/w/i", "u/m/u"):
        out = tmp_path / f"{text.replace('/', '')}.mp4"
        render_stimulus(text, out, settings, face=face)
        report = validate_stimulus(out.with_suffix(".json"), face=face)
        failed = [c for c in report["checks"] if c.get("status") not in ("ok", "pass", None)]
        assert report["status"] == "pass", (text, method, failed)
