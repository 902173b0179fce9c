"""The resolve pass runs only over the tiles the drawn triangles can reach; elsewhere the
outputs are cleared to what resolving the background gives.  The result must be the same, byte for
byte (and the mean luminance to the last bit), as resolving every pixel."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import run_python
from stimuli.render.scene import Camera
from stimuli.render.vertices import cover_quads, tile_clusters, tile_cover


def test_tile_cover_by_hand():
    # A camera 100 mm in front of the origin looking down -z, 90 degree field of view: a
    # point at depth 100 and height y lands at ndc y / 100, pixel (y / 100 + 1) * 50 of 100.
    cam = Camera((0.0, 0.0, 100.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), 90.0, 1.0, 1000.0)
    vp = cam.projection(1.0) @ cam.view_matrix()
    v = np.array([[-12.5, -12.5, 0], [12.5, 12.5, 0], [12.5, -12.5, 0],  # ndc +-0.125
                  [70, 70, 0], [80, 70, 0], [80, 80, 0]], np.float64)  # fmt: skip
    faces = np.array([[0, 2, 1], [3, 4, 5]])
    clusters = tile_clusters(vp, v, faces, (100, 100), 10)
    # The first triangle spans pixels 43.75..56.25: with a pixel of margin, pixels 42..57,
    # tiles 4 and 5 on both axes; the second 85..90 -> 84..90, tiles 8 and 9.
    cover = tile_cover(vp, v, clusters, (100, 100), 10)
    expected = np.zeros((10, 10), bool)
    expected[4:6, 4:6] = True
    expected[8:10, 8:10] = True
    assert np.array_equal(cover, expected)
    # Moved by 30 mm in x (pixels 58.75..71.25 -> 57..72): tiles 5 to 7.
    moved = v + [30.0, 0.0, 0.0]
    expected = np.zeros((10, 10), bool)
    expected[4:6, 5:8] = True
    assert np.array_equal(tile_cover(vp, moved, clusters, (100, 100), 10)[:6], expected[:6])
    # A point behind the camera: every tile may be touched.
    assert tile_cover(vp, [*v[:5], [0.0, 0.0, 150.0]], clusters, (100, 100), 10) is None
    # No triangles: nothing to resolve.
    empty = tile_clusters(vp, v, np.zeros((0, 3), int), (100, 100), 10)
    assert not tile_cover(vp, v, empty, (100, 100), 10).any()


def test_cover_quads_by_hand():
    # Tiles of 10 in a 25 x 20 image: source row 0 (bottom) covers tiles 0-1, row 1 tile 2.
    cover = np.array([[True, True, False], [False, False, True]])
    quads = cover_quads(cover, 10, (25, 20)).reshape(-1, 6, 2)
    assert quads.dtype == np.float32 and len(quads) == 2
    # Row 0: x 0..20 px, source rows 0..10 -> output rows 10..20 (the resolve flips).
    assert quads[0].min(axis=0) == pytest.approx([-1.0, 0.0])
    assert quads[0].max(axis=0) == pytest.approx([0.6, 1.0])
    # Row 1: x 20..25 (clipped to the image), output rows 0..10.
    assert quads[1].min(axis=0) == pytest.approx([0.6, -1.0])
    assert quads[1].max(axis=0) == pytest.approx([1.0, 0.0])
    # None: the whole image, one run per row.
    whole = cover_quads(None, 10, (25, 20)).reshape(-1, 6, 2)
    assert len(whole) == 2
    assert whole.min(axis=(0, 1)) == pytest.approx([-1, -1])
    assert whole.max(axis=(0, 1)) == pytest.approx([1, 1])


def test_vertex_block_normals_by_hand():
    # A unit square folded along its diagonal (0, 2): triangle (0, 1, 2) lies in z = 0
    # (normal +z, area 1/2), triangle (0, 2, 3) is tilted up to vertex 3 at z = 1 (edges
    # (1, 1, 0) x (0, 1, 1) = (1, -1, 1): area sqrt(3) / 2).  Vertices 0 and 2 sum both
    # area-weighted normals, (0, 0, 1/2) + (1, -1, 1) / 2 = (1/2, -1/2, 1), normalised by
    # sqrt(3/2); a lone vertex (4, in no triangle) gets a zero normal, not NaN.
    from scipy.sparse import csr_matrix

    from stimuli.render.vertices import vertex_block

    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 1], [5, 5, 5]], np.float64)
    f = np.array([[0, 1, 2], [0, 2, 3]])
    op = csr_matrix((np.ones(6, np.float32), (f.reshape(-1), np.repeat(np.arange(2), 3))),
                    shape=(5, 2))  # fmt: skip
    block = vertex_block(v, tuple(f[:, k].copy() for k in range(3)), op)
    assert block.dtype == np.float32 and block.shape == (5, 6)
    assert np.array_equal(block[:, :3], v.astype(np.float32))
    shared = np.array([0.5, -0.5, 1.0]) / np.sqrt(1.5)
    expected = [shared, [0, 0, 1], shared, np.array([1, -1, 1]) / np.sqrt(3), [0, 0, 0]]
    assert block[:, 3:] == pytest.approx(np.array(expected), abs=1e-6)


CASE = r"""
import hashlib, json
import numpy as np
import stimuli.render.renderer as R
from stimuli.designs.pipeline.outputs import coded_output as output
from stimuli.face.loader import load_face
from stimuli.render.outputs import LINEAR_FLOAT
from visemes.datafiles import load_table
out = {}
for name in ("default", "human"):  # the generated face, and the head and shoulders
    face = load_face(name)
    table = dict(load_table("stimuli.face", name).data)
    if FULL:
        R.tile_cover = lambda *a: None
    for aa in ("msaa4", "ssaa2"):
        for outs in ([output("v", "bt709", "uint8")],
                     [output("a", "srgb", "uint16"), LINEAR_FLOAT]):
            with R.FaceRenderer(face.parts, size=(320, 240), antialias=aa, outputs=outs,
                                landmarks=face.landmarks, face_table=table) as r:
                h, lums, covered = hashlib.sha256(), [], []
                frames = r.render_sequence(face.pose({"jaw_deg": j}) for j in (0.0, 18.0))
                for f in frames:
                    for k in sorted(f.images):
                        h.update(f.images[k].tobytes())
                    lums.append(f.mean_luminance.hex())
                    c = r._covered()
                    covered.append(1.0 if c is None else float(c.mean()))
                out[name + aa + str(len(outs))] = [h.hexdigest(), lums, max(covered)]
print(json.dumps(out))
"""


@pytest.mark.render
def test_tile_resolve_equals_full_resolve():
    got = {}
    for full in (False, True):
        p = run_python(CASE.replace("FULL", str(full)))
        assert p.returncode == 0, p.stderr[-2000:]
        got[full] = json.loads(p.stdout.strip().splitlines()[-1])
    for key, (digest, lums, fraction) in got[False].items():
        assert digest == got[True][key][0], key
        assert lums == got[True][key][1], key
        # The optimisation engages: in the front view the head covers well under half of
        # the image, its tiles about a third (the shoulders reach both sides of the frame).
        assert 0.2 < fraction < 0.5, (key, fraction)
        assert got[True][key][2] == 1.0


HELD = r"""
import json
import numpy as np
from stimuli.designs.pipeline.outputs import coded_output as output
from stimuli.face.loader import load_face
from stimuli.render.renderer import FaceRenderer
from visemes.datafiles import load_table
face = load_face("default")  # the generated face: its dense mesh and framing
table = dict(load_table("stimuli.face", "default").data)
kw = dict(size=(160, 120), antialias="msaa4", outputs=[output("v", "bt709", "uint8")],
          landmarks=face.landmarks, face_table=table)
jaws = [0.0, 0.0, 12.0, 12.0, 12.0, 5.0, 0.0, 0.0]
with FaceRenderer(face.parts, **kw) as one:
    ref = [one.render_frame(face.pose({"jaw_deg": j})) for j in jaws]
with FaceRenderer(face.parts, **kw) as r:
    draws = []
    draw = r._draw
    r._draw = lambda: (draws.append(1), draw())[1]
    got = []
    for n, f in enumerate(r.render_sequence(face.pose({"jaw_deg": j}) for j in jaws)):
        got.append((f.images["v"].copy(), f.mean_luminance))
        f.images["v"][:] = 0  # the caller may reuse what it is given
print(json.dumps({
    "draws": len(draws),
    "same": [bool(np.array_equal(g, f.images["v"])) and lum == f.mean_luminance
             for (g, lum), f in zip(got, ref)],
    "distinct": len({g.tobytes() for g, _ in got}),
}))
"""


@pytest.mark.render
def test_a_held_pose_is_not_drawn_again():
    # Neutral lead-in and lead-out frames and held poses repeat the previous frame's
    # positions: the sequence copies that frame instead of drawing it, and the bytes and
    # the luminance are those a fresh render of each frame gives.
    p = run_python(HELD)
    assert p.returncode == 0, p.stderr[-2000:]
    got = json.loads(p.stdout.strip().splitlines()[-1])
    assert got["draws"] == 4  # 0, 12, 5, 0: every change, and only the changes
    assert got["same"] == [True] * 8
    assert got["distinct"] == 3  # jaw 0, 12 and 5 differ on screen
