"""The render level of detail (stimuli/render/detail.py): fewer triangles drawn, on the same
vertices, within the preset's bounds; the mouth drawn whole."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import trimesh

from conftest import lipstim, run_python
from stimuli.face.geometry import point_triangle_distance
from stimuli.render import detail
from stimuli.render.detail import DetailLimits, drawn_faces, load_detail, reduce_faces
from visemes.errors import LipstimError

LOOSE = DetailLimits(max_error_mm=0.05, max_normal_deg=20.0, max_colour=0.01, max_turn_deg=30.0)


def grid(n: int = 21, size: float = 20.0):
    """A flat n x n vertex grid in the z = 0 plane (mm), triangles facing +z."""
    x, y = np.meshgrid(np.linspace(0, size, n), np.linspace(0, size, n))
    v = np.stack([x.ravel(), y.ravel(), np.zeros(n * n)], 1)
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1))
    a = (j * n + i).ravel()
    faces = np.concatenate([np.stack([a, a + 1, a + n + 1], 1), np.stack([a, a + n + 1, a + n], 1)])
    return v, faces


def reduce(v, faces, poses=(), colours=None, materials=None, keep=None, limits=LOOSE):
    x = np.stack([v, *poses])
    n = len(v)
    colours = np.zeros((n, 1)) if colours is None else colours
    materials = np.zeros((n, 1)) if materials is None else materials
    keep = np.zeros(n, bool) if keep is None else keep
    return reduce_faces(faces, x, colours, materials, keep, limits)


def normals(v, faces):
    n = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def boundary_edges(faces):
    e = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    edges, counts = np.unique(e, axis=0, return_counts=True)
    return edges[counts == 1]


def test_flat_grid_collapses_keeping_its_outline_area_and_orientation():
    v, faces = grid()
    limits = DetailLimits(0.05, 20.0, 0.01, 30.0, max_rounds=200)
    out = reduce(v, faces, limits=limits)
    # 800 triangles; the fewest that keep the 80 outline vertices are 78.
    assert len(out) <= 100
    assert out.min() >= 0 and out.max() < len(v)
    # Same outline vertices: every boundary vertex is still used (the boundary never moves).
    border = np.unique(boundary_edges(faces))
    assert set(border) <= set(out.ravel())
    # Flat and bounded by the same outline: the same area (400 mm^2), all facing +z.
    area = 0.5 * np.linalg.norm(
        np.cross(v[out[:, 1]] - v[out[:, 0]], v[out[:, 2]] - v[out[:, 0]]), axis=1
    )
    assert area.sum() == pytest.approx(400.0, rel=1e-9)
    assert np.all(normals(v, out)[:, 2] > 0.999)


def test_error_bound_holds_on_a_sphere():
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=50.0)
    v, faces = np.asarray(sphere.vertices), np.asarray(sphere.faces)
    limits = DetailLimits(max_error_mm=0.5, max_normal_deg=30.0, max_colour=0.01, max_turn_deg=30)
    out = reduce(v, faces, limits=limits)
    assert len(out) < 0.7 * len(faces)  # 5120 -> 2856 when written
    reduced = trimesh.Trimesh(v, out, process=False)
    # Each original vertex lies within the bound of the surface drawn instead.
    assert point_triangle_distance(v, v, out).max() <= 0.5 + 1e-9
    assert reduced.is_watertight  # no holes opened
    assert np.all(np.einsum("ij,ij->i", normals(v, out), v[out].mean(axis=1)) > 0)  # outward


def test_colour_edges_materials_and_keep_are_honoured():
    v, faces = grid()
    colours = np.where(v[:, :1] < 9.9, 0.2, 0.8)  # a colour edge between columns 9 and 10
    out = reduce(v, faces, colours=colours)
    used = set(out.ravel())
    edge_columns = np.flatnonzero(np.isclose(v[:, 0], 9.0) | np.isclose(v[:, 0], 10.0))
    assert set(edge_columns) <= used
    # No triangle mixes the two colours except across the edge itself (no merged colour).
    spread = np.ptp(colours[out, 0], axis=1)
    assert np.all((spread == 0) | (np.sort(v[out, 0], axis=1)[:, [0, 2]] == [9.0, 10.0]).all(1))
    # Material changes stop merges the same way; kept vertices stay.
    materials = np.where(v[:, :1] < 4.9, 1.0, 2.0)
    keep = np.zeros(len(v), bool)
    keep[[220, 221, 242]] = True
    out = reduce(v, faces, materials=materials, keep=keep)
    used = set(out.ravel())
    assert {220, 221, 242} <= used
    assert set(np.flatnonzero(np.isclose(v[:, 0], 4.0) | np.isclose(v[:, 0], 5.0))) <= used


def test_reference_poses_keep_what_bends():
    v, faces = grid()
    bent = v.copy()
    bent[:, 2] = 3.0 * np.abs(v[:, 0] - 10.0)  # a crease along x = 10 in the second pose
    limits = DetailLimits(0.05, 20.0, 0.01, 30.0, max_rounds=200)
    flat_only = reduce(v, faces, limits=limits)
    both = reduce(v, faces, poses=[bent], limits=limits)
    # Reduced on the flat rest pose alone, the crease is cut across; with the bent pose as a
    # reference the bound holds there too.
    assert point_triangle_distance(bent, bent, flat_only).max() > 1.0
    assert point_triangle_distance(bent, bent, both).max() <= LOOSE.max_error_mm + 1e-9
    assert len(both) < len(faces) / 2


def test_deterministic():
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=40.0)
    v, faces = np.asarray(sphere.vertices), np.asarray(sphere.faces)
    a, b = reduce(v, faces), reduce(v, faces)
    assert np.array_equal(a, b)


class _Part:
    def __init__(self, v, faces, colours):
        self.vertices, self.faces, self.colours, self.lips = v, faces, colours, None


def test_cache_is_used_checked_and_optional(tmp_path, monkeypatch):
    v, faces = grid()
    parts = {"skin": _Part(v, faces, np.full((len(v), 3), 0.5))}
    mats = {"skin": np.zeros((len(v), 2), np.float32)}
    preset = load_detail("reduced")
    monkeypatch.setenv("LIPSTIM_CACHE", str(tmp_path))
    first = drawn_faces(parts, [], mats, {}, preset, 0.1)["skin"]
    files = list((tmp_path / "detail").glob("*.npy"))
    assert len(files) == 1
    assert np.array_equal(np.load(files[0]), first)
    files[0].write_bytes(b"not a numpy file")  # corrupted: recomputed, same answer
    assert np.array_equal(drawn_faces(parts, [], mats, {}, preset, 0.1)["skin"], first)
    np.save(files[0], np.array([[0, 1, 10**6]]))  # indices out of range: recomputed
    assert np.array_equal(drawn_faces(parts, [], mats, {}, preset, 0.1)["skin"], first)
    blocked = tmp_path / "file"
    blocked.write_text("")
    monkeypatch.setenv("LIPSTIM_CACHE", str(blocked))  # cannot be created: still works
    assert np.array_equal(drawn_faces(parts, [], mats, {}, preset, 0.1)["skin"], first)
    # A disk full while writing: the same answer, and no partial file left behind.
    monkeypatch.setenv("LIPSTIM_CACHE", str(tmp_path / "full-disk"))

    def no_space(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(detail.np, "save", no_space)
    assert np.array_equal(drawn_faces(parts, [], mats, {}, preset, 0.1)["skin"], first)
    assert list((tmp_path / "full-disk" / "detail").iterdir()) == []
    full = drawn_faces(parts, [], mats, {}, load_detail("full"), 0.1)["skin"]
    assert np.array_equal(full, faces)


def test_presets_and_reference_poses(tmp_path):
    with pytest.raises(LipstimError, match="unknown level of detail 'fine'.*valid: full, reduced"):
        load_detail("fine")
    bad = tmp_path / "d.toml"
    bad.write_text("[detail.x]\nreduce = true\nparts = []\nmax_eror_px = 1\n")
    with pytest.raises(LipstimError, match=r"d.toml: key 'detail.x.max_eror_px': unknown key"):
        load_detail("x", bad)
    channels = ("jaw_deg", "zygomatic_major_l", "zygomatic_major_r", "orbicularis_oris")
    poses = detail.reference_pose_values(channels)
    assert poses[0] == {}
    assert {"zygomatic_major_l": 1.0, "zygomatic_major_r": 1.0, "jaw_deg": 10.0} == poses[3]
    assert all("tongue_tip_raise" not in p for p in poses)  # a channel the face lacks


FACE = r"""
import json
import numpy as np
from stimuli.designs.pipeline.stimulus import reference_poses
from stimuli.designs.pipeline.outputs import coded_output as output
from stimuli.face.loader import load_face
from stimuli.render.renderer import FaceRenderer
from stimuli.render.scene import frame_camera, load_view
face = load_face("default")  # the generated face: its dense mesh and framing
refs = reference_poses(face)
poses = [face.pose(v) for v in ({}, {"jaw_deg": 15.0}, {"orbicularis_oris": 0.8},
                                {"jaw_deg": 8.0, "risorius_l": 0.7, "risorius_r": 0.7})]
images, record = {}, {}
for name in ("full", "reduced"):
    with FaceRenderer(face.parts, size=(320, 240), antialias="msaa4", landmarks=face.landmarks,
                      outputs=[output("v", "bt709", "uint8")], detail=name,
                      reference_poses=refs) as r:
        images[name] = np.stack([r.render(p) for p in poses]).astype(int)
        record[name] = r.describe()["detail"]
        vp = r._view_proj
# The mouth: pixels within 8 mm (in the image, at the face) of the lip contours and mouth
# corners at rest, well inside the 15 mm around them that is always drawn whole.
lm, skin = face.landmarks, face.parts["skin"].vertices
idx = np.concatenate([lm["upper_lip_contour_index"], lm["lower_lip_contour_index"],
                      [lm["mouth_corner_l_index"], lm["mouth_corner_r_index"]]])
clip = np.c_[skin[idx], np.ones(len(idx))] @ vp.T
ax = (clip[:, 0] / clip[:, 3] * 0.5 + 0.5) * 320
ay = (0.5 - clip[:, 1] / clip[:, 3] * 0.5) * 240
yy, xx = np.mgrid[0:240, 0:320] + 0.5
near = np.min(np.hypot(xx[..., None] - ax, yy[..., None] - ay), axis=-1)
mouth = near <= 8.0 / record["reduced"]["mm_per_px"]
d = np.abs(images["full"] - images["reduced"]).max(axis=-1)
print(json.dumps({
    "record": record,
    "mouth_diff": int(d[:, mouth].max()), "mouth_pixels": int(mouth.sum()),
    "mean": float(d.mean()), "over2": float((d > 2).mean()), "max": int(d.max()),
}))
"""


@pytest.mark.render
def test_default_face_reduced_looks_the_same_and_draws_the_mouth_whole(tmp_path):
    p = run_python(FACE, env={"LIPSTIM_CACHE": str(tmp_path)})
    assert p.returncode == 0, p.stderr[-3000:]
    got = json.loads(p.stdout.strip().splitlines()[-1])
    full, reduced = got["record"]["full"], got["record"]["reduced"]
    assert full["triangles_drawn"] == full["triangles"]
    total = sum(reduced["triangles"].values())
    drawn = sum(reduced["triangles_drawn"].values())
    assert drawn < 0.6 * total  # the point of it: well under two thirds as many triangles
    for part in ("teeth_upper", "teeth_lower", "tongue", "mouth"):  # never reduced: only
        # their back faces are left out (the teeth's and tongue's far sides), never their front
        assert 0.3 * reduced["triangles"][part] < reduced["triangles_drawn"][part]
        assert reduced["triangles_drawn"][part] < reduced["triangles"][part]
    assert reduced["algorithm"].startswith("lipstim qem-half-edge")
    assert reduced["max_error_px"] == 0.5
    # Around the lips the two renders are the same, byte for byte.
    assert got["mouth_pixels"] > 400
    assert got["mouth_diff"] == 0
    # Elsewhere: on average a small fraction of a code value, and few pixels over 2 codes
    # (anti-aliased silhouette pixels, where half a pixel of outline moves).
    assert got["mean"] < 0.3
    assert got["over2"] < 0.02
    assert os.listdir(tmp_path / "detail")  # cached


def test_cli_unknown_level_is_one_line_and_writes_nothing(tmp_path):
    p = lipstim("say", "a/b/a", "-o", tmp_path / "aba.mp4", "--detail", "fine")
    assert p.returncode == 1
    assert p.stderr.strip().splitlines() == [
        "lipstim: error: unknown level of detail 'fine' in stimuli.render:data/detail.toml; "
        "valid: full, reduced"
    ]
    assert list(tmp_path.iterdir()) == []


def test_facing_away_by_hand():
    # A triangle in z = 0 facing +z (counter-clockwise seen from +z), the eye on the z axis.
    x = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]], np.float64)
    f = np.array([[0, 1, 2], [0, 2, 1]])  # front, then the same turned round
    assert detail.facing_away(x, f, (0.3, 0.3, 100.0), 10.0).tolist() == [False, True]
    # Seen nearly edge on from behind: 5 degrees behind the plane is within a 10 degree
    # margin (kept), 15 degrees is not (dropped).
    for deg, away in ((5.0, False), (15.0, True)):
        eye = (100 * np.cos(np.radians(deg)), 0.3, 100 * np.sin(np.radians(deg)))
        assert detail.facing_away(x, f[1:], eye, 10.0).tolist() == [away]
    # Away at rest, but facing the eye in another pose (its corners 1 and 2 swap places,
    # turning it round): kept.
    both = np.stack([x[0], x[0][[0, 2, 1]]])
    assert detail.facing_away(both, f[1:], (0.3, 0.3, 100.0), 10.0).tolist() == [False]
    assert detail.facing_away(both[:1], f[1:], (0.3, 0.3, 100.0), 10.0).tolist() == [True]


CULL = r"""
import json, dataclasses
import numpy as np
from stimuli.designs.pipeline.stimulus import reference_poses
from stimuli.designs.pipeline.outputs import coded_output as output
from stimuli.face.expressions import expression_values
from stimuli.face.loader import load_face
from stimuli.face.params import load_face_table
from stimuli.render.detail import load_detail
from stimuli.render.renderer import FaceRenderer
from visemes.targets import load_targets
face = load_face("human")
refs = reference_poses(face)
t = load_targets()
values = [{}, {"jaw_deg": 25.0, "eyelid_close_l": 1.0, "eyelid_close_r": 1.0},
          expression_values("happiness", face.channels), expression_values("surprise", face.channels)]
values += [dict(t[ph].values) for ph in ("AA", "UW", "M", "F", "IY")]
poses = [face.pose(v) for v in values]
reduced = load_detail("reduced")
uncut = dataclasses.replace(reduced, back_face_margin_deg=None)
table = dict(load_face_table("human").data)
out = {}
for view in ("front", "three-quarter", "profile", "mouth"):
    got, drawn = [], []
    for d in (reduced, uncut):
        with FaceRenderer(face.parts, view=view, size=(320, 240), antialias="msaa4",
                          landmarks=face.landmarks, outputs=[output("v", "bt709", "uint8")],
                          detail=d, reference_poses=refs, face_table=table) as r:
            got.append(np.stack([r.render(p) for p in poses]))
            drawn.append(sum(len(f) for f in r._drawn.values()))
    out[view] = [bool(np.array_equal(*got)), drawn]
print(json.dumps(out))
"""


@pytest.mark.render
def test_back_faces_left_out_change_no_pixel(tmp_path):
    """The reduced level leaves out the triangles that face away from the camera in every
    reference pose; in each view, over speech, blinks and expressions, the frames are the
    same bytes as drawing them (the renderer culls back faces), with far fewer triangles."""
    p = run_python(CULL, env={"LIPSTIM_CACHE": str(tmp_path)})
    assert p.returncode == 0, p.stderr[-3000:]
    got = json.loads(p.stdout.strip().splitlines()[-1])
    for view, (same, (cut, whole)) in got.items():
        assert same, view
        assert cut < 0.85 * whole, (view, cut, whole)
