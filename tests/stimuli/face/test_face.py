"""The built-in faces: deterministic geometry, a mesh fit to render and pose, presets that
differ as their conformations say, and errors that cite the file and key."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

import stimuli.face
from stimuli.face.builtin import build_head
from stimuli.face.loader import load_face
from stimuli.face.params import list_presets, load_face_table
from visemes.datafiles import load_table
from visemes.errors import LipstimError

PRESETS = ("adult_female", "adult_male", "child")
DATA = Path(stimuli.face.__file__).parent / "data"
PART_NAMES = {"skin", "eyes", "mouth", "teeth_upper", "teeth_lower", "tongue"}


@pytest.fixture(scope="module")
def presets():
    return {name: load_face(name) for name in PRESETS}


def test_generation_is_deterministic():
    table = load_table("stimuli.face", "default")
    a, _, _ = build_head(table)
    b, _, _ = build_head(table)
    for name in a:
        assert np.array_equal(a[name].vertices, b[name].vertices), name
        assert np.array_equal(a[name].faces, b[name].faces), name


def test_an_edited_face_file_is_built_again(tmp_path):
    """The face cache keys a path by its size and modification time: the same file gives the
    same frozen face, an edited one a new face with the edit."""
    import os

    path = tmp_path / "mine.toml"
    text = resources_text("default")
    path.write_text(text)
    first = load_face(str(path))
    assert load_face(str(path)) is first
    path.write_text(text.replace("skin = [0.42, 0.22, 0.15]", "skin = [0.40, 0.22, 0.15]", 1))
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    second = load_face(str(path))
    assert second is not first
    assert not np.array_equal(second.parts["skin"].colours, first.parts["skin"].colours)


def resources_text(name: str) -> str:
    from importlib import resources

    return resources.files("stimuli.face").joinpath("data", f"{name}.toml").read_text()


def test_presets_are_listed_and_build_fast():
    names = [name for name, _ in list_presets()]
    assert set(PRESETS) <= set(names) and "default" in names
    from stimuli.face.assemble import assemble

    t = time.perf_counter()
    assemble("adult_male")  # not cached
    # The full build stays under 1 s (2 s here: the test machine is shared).
    assert time.perf_counter() - t < 2.0


def test_mesh_is_valid(face):
    assert PART_NAMES <= set(face.parts)
    skin = face.parts["skin"]
    assert 10_000 <= len(skin.vertices) <= 30_000
    for part in face.parts.values():
        assert part.faces.min() >= 0 and part.faces.max() < len(part.vertices), part.name
        assert np.all(np.isfinite(part.vertices))
        assert part.colours.shape == part.vertices.shape
        assert {"roughness", "metallic"} <= set(part.material)


def _edges(faces):
    e = np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return np.unique(np.sort(e, axis=1), axis=0)


def test_mesh_is_denser_around_the_lips(generated_face):
    face = generated_face
    v = face.parts["skin"].vertices
    e = _edges(face.parts["skin"].faces)
    mid = 0.5 * (v[e[:, 0]] + v[e[:, 1]])
    length = np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)
    corner = face.landmarks["mouth_corner_l"]
    centre = 0.5 * (face.landmarks["upper_lip_inner"] + face.landmarks["lower_lip_inner"])
    lips = (
        (np.abs(mid[:, 0]) < corner[0])
        & (np.abs(mid[:, 1] - centre[1]) < 8)
        & (mid[:, 2] > centre[2] - 6)
    )
    cheeks = (np.abs(mid[:, 0]) > 45) & (np.abs(mid[:, 1] - centre[1]) < 30) & (mid[:, 2] > 0)
    assert np.median(length[lips]) < 0.6 * np.median(length[cheeks])
    assert np.median(length[lips]) < 1.2


def test_skin_is_smooth_where_it_is_seen(face):
    # No faceting: over the front of the face (away from the lids' folds, the slit and the
    # lips' lining), neighbouring triangles' normals differ by under 25 degrees for 98 % of
    # edges, under 20 for 99 % away from the nose's base and the mouth corners (where the
    # alar creases, the columella's junction with the lip and the commissures are meant to
    # be sharp), and elsewhere nowhere by 60 (no folds).
    v = face.parts["skin"].vertices
    f = face.parts["skin"].faces
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    edges = np.vstack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    owner = np.tile(np.arange(len(f)), 3)
    key = np.sort(edges, axis=1)
    order = np.lexsort(key.T[::-1])
    k, o = key[order], owner[order]
    same = np.all(k[1:] == k[:-1], axis=1)
    a, b = o[:-1][same], o[1:][same]
    centre = v[f].mean(axis=1)
    lm = face.landmarks
    eye = np.minimum(
        np.linalg.norm(centre[:, :2] - lm["eye_centre_l"][:2], axis=1),
        np.linalg.norm(centre[:, :2] - lm["eye_centre_r"][:2], axis=1),
    )
    lining = np.zeros(len(v), dtype=bool)
    lining[lm["lining_rings_index"].ravel()] = True
    stomion = lm["upper_lip_inner"]
    seen = (
        (centre[:, 2] > 40)
        & (eye > 25)
        & (np.abs(centre[:, 1] - stomion[1]) > 1.5)
        & (np.abs(centre[:, 0]) < 50)
        & (centre[:, 1] > lm["chin"][1] - 5)
        & ~lining[f].any(axis=1)
    )
    pick = seen[a] & seen[b]
    dot = np.einsum("ij,ij->i", fn[a[pick]], fn[b[pick]])
    angle = np.degrees(np.arccos(np.clip(dot, -1, 1)))
    c = centre[a[pick]]
    nose_base = (np.abs(c[:, 0]) < lm["mouth_corner_l"][0]) & (c[:, 1] < lm["nose_tip"][1] + 5)
    nose_base &= c[:, 1] > lm["subnasale"][1] - 3
    corner = np.minimum(
        np.linalg.norm(c[:, :2] - lm["mouth_corner_l"][:2], axis=1),
        np.linalg.norm(c[:, :2] - lm["mouth_corner_r"][:2], axis=1),
    )
    plain = ~nose_base & (corner > 6)
    assert np.percentile(angle, 98) < 25.0
    assert np.percentile(angle[plain], 99) < 20.0
    assert angle[plain].max() < 60.0


def test_lips_closed_at_rest_and_jaw_opens_them(face):
    rest = face.parts["skin"].vertices
    assert face.lip_aperture(rest) == 0.0
    apertures = [face.lip_aperture(face.pose({"jaw_deg": a})["skin"]) for a in (0, 5, 10, 14, 20)]
    assert apertures[0] == 0.0
    assert all(b > a for a, b in zip(apertures, apertures[1:], strict=False))  # monotonic
    assert apertures[3] >= 8.0  # /a/'s 14 deg opens by at least 8 mm


def test_lower_teeth_ride_the_jaw_rigidly_and_upper_teeth_stay(face):
    rest = face.parts["teeth_lower"].vertices
    posed = face.pose({"jaw_deg": 20.0})
    moved = posed["teeth_lower"]
    i, j = np.arange(0, len(rest), 7), np.arange(3, len(rest), 7)[: len(np.arange(0, len(rest), 7))]
    n = min(len(i), len(j))
    d0 = np.linalg.norm(rest[i[:n]] - rest[j[:n]], axis=1)
    d1 = np.linalg.norm(moved[i[:n]] - moved[j[:n]], axis=1)
    assert np.allclose(d0, d1, atol=1e-9)
    # Hand-computed: a rotation by 20 deg about the condyle axis (x through the pivot).
    pivot = 0.5 * (face.landmarks["condyle_l"] + face.landmarks["condyle_r"])
    a = np.radians(20.0)
    rel = rest[0] - pivot
    expect = pivot + [
        rel[0],
        rel[1] * np.cos(a) - rel[2] * np.sin(a),
        rel[1] * np.sin(a) + rel[2] * np.cos(a),
    ]
    assert np.allclose(moved[0], expect, atol=1e-9)
    assert np.array_equal(posed["teeth_upper"], face.parts["teeth_upper"].vertices)


def test_muscles_change_lip_width(face):
    rest_w = face.lip_width(face.parts["skin"].vertices)
    spread = face.lip_width(face.pose({"risorius_l": 0.7, "risorius_r": 0.7})["skin"])
    rounded = face.lip_width(face.pose({"orbicularis_oris": 1.0})["skin"])
    assert spread > rest_w * 1.05
    assert rounded < rest_w * 0.97


def test_unknown_muscle_is_an_error(face):
    with pytest.raises(LipstimError, match="has no muscle zygomaticus_l; its rig has: "):
        face.pose({"zygomaticus_l": 0.5})
    with pytest.raises(LipstimError, match="tongue_tip_raise = 1.5; allowed: 0 to 1"):
        face.pose({"tongue_tip_raise": 1.5})


def test_landmarks_are_where_the_plan_puts_them(generated_face):
    face = generated_face
    lm = face.landmarks
    for key in (
        "mouth_corner_l", "mouth_corner_r", "upper_lip_inner", "lower_lip_inner",
        "upper_lip_outer", "lower_lip_outer", "upper_incisor_edge", "lower_incisor_edge",
        "condyle_l", "condyle_r", "eye_centre_l", "eye_centre_r", "nose_tip", "chin",
    ):  # fmt: skip
        assert np.asarray(lm[key]).shape == (3,), key
    # The upper incisors show 1-3 mm below the upper lip at rest; the condyles sit
    # in front of the ears at about the tragus' height; the nose tip is the most forward.
    show = lm["upper_lip_inner"][1] - lm["upper_incisor_edge"][1]
    assert 1.0 <= show <= 3.0
    for s in ("l", "r"):
        assert lm[f"condyle_{s}"][2] > lm[f"tragion_{s}"][2]
        assert abs(lm[f"condyle_{s}"][1] - lm[f"tragion_{s}"][1]) < 10
    assert lm["nose_tip"][2] == face.parts["skin"].vertices[:, 2].max()


def _measures(face) -> dict[str, float]:
    """Measured on the built skin (not read back from the TOML)."""
    v = face.parts["skin"].vertices
    lm = face.landmarks
    nose_band = (np.abs(v[:, 1] - (lm["nose_tip"][1] - 4)) < 3) & (v[:, 2] > lm["nose_tip"][2] - 25)
    alae = v[nose_band & (np.abs(v[:, 0]) < 25)]
    # The alae stand out from the cheek: the widest point where the surface is still forward.
    return {
        "head_width": float(v[:, 0].max() - v[:, 0].min()),
        "face_height": float(np.linalg.norm(lm["nasion"] - lm["gnathion"])),
        "mouth_width": face.lip_width(v),
        "interpupillary": float(np.linalg.norm(lm["eye_centre_l"] - lm["eye_centre_r"])),
        "nose_height": float(lm["nasion"][1] - lm["subnasale"][1]),
        # go-go: the lower face's width at the height of the jaw's angles (a fifth of the way
        # from gnathion to nasion), in front of the condyles (so the neck behind does not count).
        "jaw_width": float(
            np.ptp(
                v[
                    (
                        np.abs(
                            v[:, 1]
                            - (lm["gnathion"][1] + 0.2 * (lm["nasion"][1] - lm["gnathion"][1]))
                        )
                        < 1.5
                    )
                    & (v[:, 2] > lm["condyle_l"][2]),
                    0,
                ]
            )
        ),
        "alae_depth": float(alae[:, 2].max() - alae[:, 2].min()) if len(alae) else 0.0,
    }


def test_presets_measure_as_their_conformations_say(presets):
    for name, face in presets.items():
        table = load_face_table(name)
        c = table.data["conformation"]
        m = _measures(face)
        assert m["head_width"] == pytest.approx(c["head_width"], rel=0.10), name
        assert m["mouth_width"] == pytest.approx(c["mouth_width"], rel=0.10), name
        assert m["interpupillary"] == pytest.approx(c["interpupillary"], abs=0.01), name
        assert m["nose_height"] == pytest.approx(c["nose_height"], rel=0.10), name
        assert m["face_height"] == pytest.approx(c["face_height"], rel=0.10), name


def test_presets_differ_measurably(presets):
    m = {name: _measures(face) for name, face in presets.items()}
    # (the mouth corners fall on grid columns about 1 mm apart: 1.5 mm is two of them)
    for key in ("head_width", "face_height", "mouth_width", "interpupillary", "jaw_width"):
        assert m["child"][key] < m["adult_female"][key] < m["adult_male"][key], key
        assert m["adult_male"][key] - m["adult_female"][key] >= 1.5, key
        assert m["adult_female"][key] - m["child"][key] >= 3.0, key


def test_face_table_errors_cite_file_and_key(tmp_path):
    text = (DATA / "default.toml").read_text()
    bad = tmp_path / "typo.toml"
    bad.write_text(text.replace("tip_round = ", "tip_rund = 0.2\ntip_round = "))
    with pytest.raises(LipstimError, match=r"typo\.toml.*key 'nose\.tip_rund'.*unknown"):
        load_face(bad)
    bad2 = tmp_path / "range.toml"
    bad2.write_text(text.replace("mouth_width = 51.0", "mouth_width = 500.0"))
    with pytest.raises(LipstimError, match=r"range\.toml: key 'conformation\.mouth_width'"):
        load_face(bad2)
    child = tmp_path / "mine.toml"
    child.write_text('extends = "child"\n[conformation]\nchin = 99.0\n')
    with pytest.raises(
        LipstimError, match=r"mine\.toml \(over .*child\.toml.*'conformation\.chin'"
    ):
        load_face(child)
