"""The resolve pass runs only over the rectangle the parts can reach; outside it the outputs
are cleared to what resolving the background gives.  The result must be the same, byte for
byte (and the mean luminance to the last bit), as resolving every pixel."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import run_python
from stimuli.render.scene import Camera
from stimuli.render.vertices import ndc_bounds, pixel_rect


def test_rectangle_by_hand():
    # A camera 100 mm in front of the origin looking down -z, 90 degree field of view: a
    # point at depth 100 and height y lands at ndc y / 100.
    cam = Camera((0.0, 0.0, 100.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), 90.0, 1.0, 1000.0)
    vp = cam.projection(1.0) @ cam.view_matrix()
    square = [[-12.5, -12.5, 0.0], [12.5, 12.5, 0.0], [12.5, -12.5, 0.0]]
    assert ndc_bounds(vp, square) == pytest.approx((-0.125, 0.125, -0.125, 0.125))
    # ndc -0.125..0.125 -> pixels 43.75..56.25 of 100, so pixels 43..56, and one of margin
    # each side: 42..57.
    assert pixel_rect((-0.125, 0.125, -0.125, 0.125), (100, 100)) == (42, 42, 16, 16)
    # A point behind the camera: no bound, the whole image.
    assert ndc_bounds(vp, [*square, [0.0, 0.0, 150.0]]) is None
    assert pixel_rect(None, (100, 80)) == (0, 0, 100, 80)
    # Clipped to the image; nothing in view: an empty rectangle.
    assert pixel_rect((0.0, 9.0, 0.0, 9.0), (100, 100)) == (49, 49, 51, 51)
    assert pixel_rect((2.0, 3.0, 0.0, 0.5), (100, 100)) == (0, 0, 0, 0)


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
from stimuli.encode.colour import output
from stimuli.face.face import load_face
from stimuli.render.outputs import LINEAR_FLOAT
from visemes.datafiles import load_table
face = load_face("default")  # the generated face: its dense mesh and framing
table = dict(load_table("stimuli.face", "default").data)
if FULL:
    R.pixel_rect = lambda bounds, size: (0, 0, size[0], size[1])
out = {}
for aa in ("msaa4", "ssaa2"):
    for outs in ([output("v", "bt709", "uint8")],
                 [output("a", "srgb", "uint16"), LINEAR_FLOAT]):
        with R.FaceRenderer(face.parts, size=(160, 120), antialias=aa, outputs=outs,
                            landmarks=face.landmarks, face_table=table) as r:
            h, lums = hashlib.sha256(), []
            frames = r.render_sequence(face.pose({"jaw_deg": j}) for j in (0.0, 18.0))
            for f in frames:
                for k in sorted(f.images):
                    h.update(f.images[k].tobytes())
                lums.append(f.mean_luminance.hex())
            x, y, w, hh = r._rect()
            out[aa + str(len(outs))] = [h.hexdigest(), lums, w * hh / (160 * 120)]
print(json.dumps(out))
"""


@pytest.mark.render
def test_rect_resolve_equals_full_resolve():
    got = {}
    for full in (False, True):
        p = run_python(CASE.replace("FULL", str(full)))
        assert p.returncode == 0, p.stderr[-2000:]
        got[full] = json.loads(p.stdout.strip().splitlines()[-1])
    for key, (digest, lums, fraction) in got[False].items():
        assert digest == got[True][key][0], key
        assert lums == got[True][key][1], key
        # The optimisation engages: the front view's rectangle is about a third of the image.
        assert 0.2 < fraction < 0.5, (key, fraction)
        assert np.isclose(got[True][key][2], 1.0)


HELD = r"""
import json
import numpy as np
from stimuli.encode.colour import output
from stimuli.face.face import load_face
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
