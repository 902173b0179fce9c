"""A researcher's own mesh: a built-in face exported to PLY, and a trimesh sphere with
a mouth cut in it, each round-trip through ``rig`` and ``check-rig``, pose and render; check-rig
says what is wrong with broken rigs; expressions drive any rigged face, alone and with speech.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from conftest import lipstim
from stimuli.face.checkrig import check_rig
from stimuli.face.export import export_landmarks, export_mesh
from stimuli.face.expressions import combine, expression_values, names
from stimuli.face.loader import load_face
from stimuli.face.rigfile import make_rig


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """The default face as a user would bring it: PLY (in metres, turned) + landmarks."""
    import trimesh

    tmp = tmp_path_factory.mktemp("user")
    face = load_face("default")
    export_mesh(face, tmp / "mm.ply")
    export_landmarks(face, tmp / "mm.landmarks.toml")
    # Make it foreign: metres, and turned 90 degrees about x (+z up), as some tools export.
    mesh = trimesh.load(tmp / "mm.ply", process=False)
    rot = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    mesh.vertices = (mesh.vertices @ rot.T) / 1000.0
    mesh.export(tmp / "head.ply")
    lm = tomllib.loads((tmp / "mm.landmarks.toml").read_text())
    lm["meta"]["units"] = "m"
    lm["landmarks"] = {
        k: (np.asarray(v) @ rot.T / 1000.0).tolist() for k, v in lm["landmarks"].items()
    }
    (tmp / "head.landmarks.toml").write_bytes(tomli_w.dumps(lm).encode())
    make_rig(tmp / "head.ply", tmp / "head.landmarks.toml", tmp / "head.rig.toml")
    return tmp, face


def test_exported_face_round_trips_through_rig_and_check_rig(exported):
    tmp, builtin = exported
    assert check_rig(tmp / "head.rig.toml", tmp / "head.ply") == []
    user = load_face(tmp / "head.rig.toml")
    rig = tomllib.loads((tmp / "head.rig.toml").read_text())
    assert rig["mesh"]["units"] == "m" and rig["mesh"]["scale_to_mm"] == 1000.0
    # Units and orientation were normalised: the landmarks land where the built-in has them.
    for key in ("eye_centre_l", "nose_tip", "mouth_corner_r", "chin"):
        np.testing.assert_allclose(user.landmarks[key], builtin.landmarks[key], atol=0.05)
    assert set(user.muscle_names) == set(builtin.muscle_names)
    # The same tracks drive it the same way.
    for values, lo, hi in (
        ({"jaw_deg": 14.0}, 8.0, 40.0),
        ({"lip_closure": 1.0, "jaw_deg": 3.0}, 0.0, 0.5),
    ):
        assert lo <= user.lip_aperture(user.pose(values)["skin"]) <= hi
    smile = {"zygomatic_major_l": 1.0, "zygomatic_major_r": 1.0}
    assert user.lip_width(user.pose(smile)["skin"]) > 1.1 * user.lip_width(
        user.parts["skin"].vertices
    )


def cut_sphere(tmp: Path) -> tuple[Path, Path]:
    """A trimesh UV sphere made head-sized, with a mouth slit cut along one ring, and its
    landmarks (mm)."""
    import trimesh

    sphere = trimesh.creation.uv_sphere(radius=1.0, count=[96, 96])  # poles on z
    u = np.asarray(sphere.vertices)
    v = np.stack([u[:, 0], u[:, 2], -u[:, 1]], -1) * [72.0, 105.0, 92.0]  # poles on y
    # A nose: a bump pushed out of the front (the landmark fit needs a face-like profile).
    bump = (
        20.0
        * np.exp(-0.5 * ((v[:, 0] / 8.0) ** 2 + ((v[:, 1] + 14.0) / 12.0) ** 2))
        * (v[:, 2] > 0)
    )
    v[:, 2] += bump
    f = np.asarray(sphere.faces).copy()
    # The ring of vertices nearest 48 mm below the centre, within 25 mm of the midline in front.
    heights = np.unique(np.round(v[:, 1], 6))
    y_ring = heights[np.argmin(np.abs(heights + 48.0))]
    ring = np.flatnonzero((np.abs(v[:, 1] - y_ring) < 1e-6) & (v[:, 2] > 0))
    cut = ring[np.abs(v[ring, 0]) < 25.0]
    dup = {int(i): len(v) + k for k, i in enumerate(cut)}
    v = np.vstack([v, v[cut]])
    below = np.array([v[face, 1].min() < y_ring - 1e-6 for face in f])
    for k in np.flatnonzero(below):
        f[k] = [dup.get(int(i), int(i)) for i in f[k]]
    mesh = trimesh.Trimesh(v, f, process=False)
    mesh_path = tmp / "sphere.obj"
    mesh.export(mesh_path)
    xs = v[cut, 0]
    order = np.argsort(xs)
    mid = cut[order[len(order) // 2]]
    out = ring[np.abs(v[ring, 0]) >= 25.0]
    left = out[v[out, 0] > 0][np.argmin(v[out[v[out, 0] > 0], 0])]
    right = out[v[out, 0] < 0][np.argmax(v[out[v[out, 0] < 0], 0])]

    def on_surface(x, y):
        z = 92.0 * np.sqrt(max(1 - (x / 72.0) ** 2 - (y / 105.0) ** 2, 0))
        return [float(x), float(y), float(z)]

    lm = {
        "mouth_corner_l": v[left].tolist(),
        "mouth_corner_r": v[right].tolist(),
        "upper_lip_inner": v[mid].tolist(),
        "lower_lip_inner": v[mid].tolist(),
        "upper_lip_outer": on_surface(0.0, y_ring + 8.0),
        "lower_lip_outer": on_surface(0.0, y_ring - 9.0),
        "eye_centre_l": [31.0, 12.0, 68.0],
        "eye_centre_r": [-31.0, 12.0, 68.0],
        "nose_tip": v[np.argmax(v[:, 2])].tolist(),
        "chin": on_surface(0.0, -85.0),
    }
    lm_path = tmp / "sphere.landmarks.toml"
    lm_path.write_bytes(tomli_w.dumps({"meta": {"units": "mm"}, "landmarks": lm}).encode())
    return mesh_path, lm_path


def test_a_primitive_with_a_cut_mouth_is_rigged_and_renders(tmp_path):
    mesh, lm = cut_sphere(tmp_path)
    rig = tmp_path / "sphere.rig.toml"
    make_rig(mesh, lm, rig)
    findings = check_rig(rig, mesh)
    assert not [f for f in findings if f.startswith("error")], findings
    face = load_face(rig)
    assert face.lip_aperture(face.parts["skin"].vertices) == pytest.approx(0.0, abs=1e-9)
    open_ = face.pose({"jaw_deg": 14.0})
    assert face.lip_aperture(open_["skin"]) > 5.0
    assert face.lip_aperture(face.pose({"jaw_deg": 4.0, "lip_closure": 1.0})["skin"]) <= 0.5
    from stimuli.designs.pipeline.outputs import coded_output as output
    from stimuli.render.renderer import FaceRenderer

    srgb = [output("srgb", "srgb", "uint8")]
    with FaceRenderer(
        face.parts, size=(160, 120), antialias="none", outputs=srgb, landmarks=face.landmarks
    ) as r:
        shut, wide = r.render(face.pose({})), r.render(open_)
    lum = [im.astype(float).mean(axis=-1) for im in (shut, wide)]
    assert lum[0].std() > 10  # a head on the background, not an empty frame
    assert (np.abs(lum[1] - lum[0]) > 20).sum() > 50  # the mouth opens on screen


def _edit(src: Path, dst: Path, change) -> Path:
    doc = tomllib.loads(src.read_text())
    change(doc)
    dst.write_bytes(tomli_w.dumps(doc).encode())
    return dst


def test_check_rig_says_what_is_wrong(exported, tmp_path):
    tmp, _ = exported
    rig, mesh = tmp / "head.rig.toml", tmp / "head.ply"

    def swap_condyles(d):
        lm = d["landmarks"]
        lm["condyle_l"], lm["condyle_r"] = lm["condyle_r"], lm["condyle_l"]

    def drop_chin(d):
        del d["landmarks"]["chin"]

    def odd_muscle(d):
        d["muscles"]["zygomaticus"] = d["muscles"].pop("zygomatic_major")

    def far_muscle(d):
        d["landmarks"]["mentalis_origin"] = [0.0, 400.0, 0.0]
        d["landmarks"]["mentalis_insertion"] = [0.0, 420.0, 0.0]

    def word_scale(d):
        d["mesh"]["scale_to_mm"] = "big"

    def nan_landmark(d):
        d["landmarks"]["chin"] = [float("nan"), 0.0, 0.0]

    def short_landmark(d):
        d["landmarks"]["nose_tip"] = [1.0, 2.0]

    cases = {
        "scale": (word_scale, "error", "key 'mesh.scale_to_mm': must be a number, got 'big'"),
        "nan": (nan_landmark, "error", "key 'landmarks.chin': must be 3 numbers"),
        "short": (short_landmark, "error", "key 'landmarks.nose_tip': must be 3 numbers"),
        "condyles": (swap_condyles, "error", "jaw"),
        "chin": (drop_chin, "error", "chin is missing"),
        "name": (odd_muscle, "warning", "not a standard muscle name"),
        "far": (far_muscle, "error", "muscle mentalis moves no skin vertex"),
    }
    for key, (change, level, text) in cases.items():
        bad = _edit(rig, tmp / f"bad_{key}.rig.toml", change)
        findings = check_rig(bad, mesh)
        assert any(f.startswith(level) and text in f for f in findings), (key, findings)
    # A mesh without a mouth opening is refused when rigging, with advice.
    import trimesh

    closed = tmp_path / "closed.ply"
    trimesh.creation.icosphere(subdivisions=4, radius=90.0).export(closed)
    from visemes.errors import LipstimError

    with pytest.raises(LipstimError, match="no opening between the lips.*cut the mouth open"):
        make_rig(closed, tmp / "mm.landmarks.toml", tmp_path / "closed.rig.toml")


def test_expressions_are_action_units_on_standard_muscles():
    face = load_face("default")
    assert names()[:6] == ["happiness", "sadness", "surprise", "fear", "anger", "disgust"]
    rest = face.parts["skin"].vertices
    lm = face.landmarks
    corner = int(lm["mouth_corner_l_index"])
    brow = np.flatnonzero(
        (np.abs(rest[:, 0] - lm["eye_centre_l"][0]) < 4)
        & (np.abs(rest[:, 1] - 18) < 3)
        & (rest[:, 2] > 60)
    )
    inner = np.flatnonzero(
        (np.abs(rest[:, 0] - 18) < 3) & (np.abs(rest[:, 1] - 16) < 3) & (rest[:, 2] > 60)
    )
    posed = {n: face.pose(expression_values(n, face.channels))["skin"] for n in names()}
    for n, skin in posed.items():
        assert np.linalg.norm(skin - rest, axis=1).max() > 2.0, n
    assert posed["happiness"][corner, 1] > rest[corner, 1] + 3.0  # corners up
    assert posed["sadness"][corner, 1] < rest[corner, 1] - 1.0  # corners down
    assert posed["sadness"][inner, 1].mean() > rest[inner, 1].mean() + 1.5  # inner brows up
    assert posed["surprise"][brow, 1].mean() > rest[brow, 1].mean() + 3.0  # brows up ...
    assert face.lip_aperture(posed["surprise"]) > 8.0  # ... jaw dropped
    assert posed["anger"][inner, 1].mean() < rest[inner, 1].mean() - 1.0  # brows down
    up = lm["upper_lip_contour_index"]
    lls = up[np.argmin(np.abs(rest[up, 0] - 10.0))]  # the upper lip beside the philtrum
    assert posed["disgust"][lls, 1] > rest[lls, 1] + 1.5  # upper lip raised
    # Combined with speech: /AA/ while smiling opens as /AA/ does, with the corners higher.
    aa = {"jaw_deg": 14.0, "risorius_l": 0.1, "risorius_r": 0.1}
    both = face.pose(combine(aa, expression_values("happiness", face.channels)))["skin"]
    alone = face.pose(aa)["skin"]
    assert face.lip_aperture(both) >= 8.0
    assert both[corner, 1] > alone[corner, 1] + 2.0


def test_cli_face_rig_check_rig_and_still(tmp_path):
    listed = lipstim("face", "--list")
    assert listed.returncode == 0
    first = [line.split()[0] for line in listed.stdout.splitlines()]
    assert {"adult_female", "adult_male", "child", "default"} <= set(first)
    described = lipstim("face", "adult_male")
    assert described.returncode == 0 and "zygomatic_major_l" in described.stdout, described.stderr
    ply, lm, rig = tmp_path / "c.ply", tmp_path / "c.landmarks.toml", tmp_path / "c.rig.toml"
    assert lipstim("face", "child", "--export", ply, "--landmarks", lm).returncode == 0
    made = lipstim("rig", ply, "--landmarks", lm, "-o", rig)
    assert made.returncode == 0, made.stderr
    checked = lipstim("check-rig", ply, rig)
    assert checked.returncode == 0 and "rig OK" in checked.stdout, checked.stdout + checked.stderr
    png = tmp_path / "th.png"
    still = lipstim(
        "still",
        "--rig",
        rig,
        "--view",
        "mouth",
        "--phoneme",
        "TH",
        "--expression",
        "happiness",
        "--size",
        "160x120",
        "-o",
        png,
    )
    assert still.returncode == 0, still.stderr
    import OpenImageIO as oiio

    spec = oiio.ImageInput.open(str(png)).spec()
    assert (spec.width, spec.height, spec.nchannels, spec.format) == (160, 120, 3, oiio.UINT8)
    assert spec.get_string_attribute("oiio:ColorSpace").lower().startswith("srgb")
    bad = lipstim("still", "--phoneme", "XX", "-o", tmp_path / "x.png")
    assert (
        bad.returncode == 1 and bad.stderr.count("\n") == 1 and "unknown phoneme 'XX'" in bad.stderr
    )


def test_a_landmark_that_is_not_finite_is_refused_by_name(tmp_path):
    """NaN or inf in a landmarks file is a one-line error citing the key (it once reached the
    rig's SVD, which failed to converge)."""
    from stimuli.face.usermesh import read_landmarks
    from visemes.errors import LipstimError

    for bad in ("nan", "inf", "true"):
        path = tmp_path / f"{bad}.landmarks.toml"
        path.write_text(f'[meta]\nunits = "mm"\n[landmarks]\nnose_tip = [{bad}, 0.0, 1.0]\n')
        with pytest.raises(LipstimError, match=r"key 'landmarks.nose_tip': must be \[x, y, z\]"):
            read_landmarks(path)
