"""The renderer on both real OpenGL backends, and the workarounds it owns.

Each case runs in its own process: PyOpenGL binds one platform per process.
"""

from __future__ import annotations

import json

import pytest

from conftest import run_python
from visemes.errors import LipstimError

pytestmark = pytest.mark.render

PROBE = r"""
import json, sys
import numpy as np
from stimuli.designs.pipeline.outputs import coded_output as output
from stimuli.face.loader import load_face
from stimuli.face.mesh import Part
from stimuli.render.renderer import FaceRenderer
backend = BACKEND
face = load_face()
size = (320, 240)
outs = [output("video", "bt709", "uint8")]
r = FaceRenderer(face.parts, view="mouth", size=size, backend=backend, outputs=outs,
                 landmarks=face.landmarks)
rest = r.render(face.pose({"jaw_deg": 0.0}))
open_ = r.render(face.pose({"jaw_deg": 20.0}))
again = r.render(face.pose({"jaw_deg": 20.0}))
seq = [f.images["video"] for f in r.render_sequence(
    face.pose({"jaw_deg": j}) for j in (0.0, 20.0, 20.0, 0.0))]
camera, working = r.camera, r.working
r.close()
# A renderer built directly on the deformed mesh, never updated: the reference.
posed = face.pose({"jaw_deg": 20.0})
parts = {k: Part(p.name, posed[k], p.faces, p.colours, p.material, p.lips)
         for k, p in face.parts.items()}
ref_r = FaceRenderer(parts, view="mouth", size=size, backend=backend, outputs=outs, camera=camera)
ref = ref_r.render()
ref_r.close()
ms = FaceRenderer(face.parts, view="mouth", size=size, backend=backend, outputs=outs,
                  landmarks=face.landmarks, antialias="msaa4")
ms_open = ms.render(face.pose({"jaw_deg": 20.0}))
ms.close()
from stimuli.render.baselines import FloorRenderer, NaiveRenderer
from stimuli.render.scene import load_lighting
floor = FloorRenderer(np.vstack([p.faces for p in face.parts.values()][:1]),
                      len(face.parts["skin"].vertices), camera, (64, 48), backend)
block = np.hstack([face.parts["skin"].vertices, np.tile([0.0, 0.0, 1.0], (len(face.parts["skin"].vertices), 1))])
floor_img = floor.render(np.ascontiguousarray(block, np.float32))
floor.close()
naive = NaiveRenderer(face.parts, camera, load_lighting(), (64, 48), backend)
naive_img = naive.render(face.pose({"jaw_deg": 20.0}))
naive.close()
import OpenGL, OpenGL.platform, pyrender
dark = lambda img: int(np.sum(img[60:200, 100:220].max(axis=2) < 40))
print(json.dumps({
    "backend": backend,
    "renderer": r.gl_renderer,
    "platform": type(OpenGL.platform.PLATFORM).__name__,
    "pyopengl": OpenGL.__version__,
    "pyglet_imported": "pyglet" in sys.modules,
    "viewer_is_stub": pyrender.Viewer.__module__ == "stimuli.render.pyrender_adapter",
    "numpy_has_infty": hasattr(np, "infty"),
    "shape": list(rest.shape), "dtype": str(rest.dtype), "working": working,
    "dark_rest": dark(rest), "dark_open": dark(open_), "dark_msaa_open": dark(ms_open),
    "update_equals_reference": bool(np.array_equal(open_, ref)),
    "update_changes_image": bool(np.any(open_ != rest)),
    "repeatable": bool(np.array_equal(open_, again)),
    "pipelined_same": [bool(np.array_equal(a, b)) for a, b in zip(seq, [rest, open_, again, rest])],
    "msaa_big_differences": int(np.sum(np.abs(ms_open.astype(int) - open_).max(axis=2) > 8)),
    "msaa_any_difference": int(np.sum(np.any(ms_open != open_, axis=2))),
    "floor_shape": list(floor_img.shape), "floor_lit": int((floor_img > 60).sum()),
    "naive_shape": list(naive_img.shape), "naive_lit": int((naive_img > 60).sum()),
}))
"""


@pytest.fixture(scope="module", params=["egl", "osmesa"])
def report(request):
    proc = run_python(PROBE.replace("BACKEND", repr(request.param)))
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_real_context_on_the_requested_backend(report):
    assert report["renderer"]  # e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
    expected = {"egl": "EGLPlatform", "osmesa": "OSMesaPlatform"}[report["backend"]]
    assert report["platform"] == expected
    assert report["shape"] == [240, 320, 3] and report["dtype"] == "uint8"
    # Every output 8-bit BT.709: the fast path shades straight into BT.709 code values.
    assert report["working"] == "rgba8 bt709-coded"


def test_workarounds_still_needed_and_working(report):
    assert report["pyopengl"] == "3.1.10"  # pyrender's pin (3.1.0) cannot use OSMesa
    assert not report["pyglet_imported"] and report["viewer_is_stub"]
    assert not report["numpy_has_infty"]  # so the naive baseline's Mesh.bounds needs its fix


def test_vertex_update_reaches_the_gpu(report):
    # Updating the buffers in place draws exactly what a freshly built mesh draws.
    assert report["update_changes_image"]
    assert report["update_equals_reference"]
    assert report["repeatable"]
    # The pipelined sequence draws exactly the frames one-at-a-time rendering draws.
    assert report["pipelined_same"] == [True] * 4


def test_jaw_opens_the_rendered_mouth(report):
    # The mouth view: the dark inner mouth appears when the jaw opens.
    assert report["dark_rest"] < 50
    assert report["dark_open"] > report["dark_rest"] + 500


def test_msaa_works_on_both_backends(report):
    # lipstim renders into its own framebuffers, so OSMesa gets MSAA too.  It shades once per
    # pixel where supersampling shades four times, so the two differ a little everywhere and
    # by more than a few code values only along edges; they draw the same thing.
    assert abs(report["dark_msaa_open"] - report["dark_open"]) < 0.1 * report["dark_open"]
    assert report["msaa_any_difference"] > 0
    assert report["msaa_big_differences"] < 0.02 * 320 * 240


def test_benchmark_baselines_draw_the_face(report):
    assert report["floor_shape"] == [48, 64, 3] and report["floor_lit"] > 100
    assert report["naive_shape"] == [48, 64, 3] and report["naive_lit"] > 100


def test_auto_backend_and_override(monkeypatch):
    proc = run_python("from stimuli.render.platform import choose_backend; print(choose_backend())")
    assert proc.returncode == 0 and proc.stdout.strip() in ("egl", "osmesa")
    proc = run_python(
        "from stimuli.render.platform import choose_backend; print(choose_backend())",
        env={"LIPSTIM_GL": "osmesa"},
    )
    assert proc.stdout.strip() == "osmesa"


def test_bad_backend_name_lists_valid_ones():
    from stimuli.render.platform import choose_backend

    with pytest.raises(
        LipstimError, match="unknown OpenGL backend 'vulkan'; valid: auto, egl, osmesa"
    ):
        choose_backend("vulkan")


def test_default_rendering_is_byte_identical_across_processes():
    code = (
        "import hashlib\n"
        "from stimuli.designs.pipeline.outputs import coded_output as output\n"
        "from stimuli.face.loader import load_face\n"
        "from stimuli.render.renderer import FaceRenderer\n"
        "f = load_face()\n"
        "outs = [output('video', 'bt709', 'uint8'), output('lin', 'linear', 'float16')]\n"
        "r = FaceRenderer(f.parts, view='mouth', size=(320, 240), outputs=outs,"
        " landmarks=f.landmarks)\n"
        "fr = r.render_frame(f.pose({'jaw_deg': 20.0}))\n"
        "h = hashlib.sha256(fr.images['video'].tobytes() + fr.images['lin'].tobytes())\n"
        "print(h.hexdigest(), repr(fr.mean_luminance))\n"
    )
    outputs = {run_python(code).stdout.strip() for _ in range(3)}
    assert len(outputs) == 1 and len(outputs.pop().split()[0]) == 64
