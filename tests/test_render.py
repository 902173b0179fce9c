"""The render adapter on both real OpenGL backends, and the workarounds it owns.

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
from stimuli.face.face import load_face
from stimuli.render.pyrender_adapter import FaceRenderer
face = load_face()
size = (320, 240)
r = FaceRenderer(face.parts, view="mouth", size=size, backend=sys.argv[1] if len(sys.argv) > 1 else None)
rest = r.render(face.pose({"jaw_deg": 0.0})).copy()
open_ = r.render(face.pose({"jaw_deg": 20.0})).copy()
again = r.render(face.pose({"jaw_deg": 20.0})).copy()
r.close()
# A renderer built directly on the deformed mesh, never updated: the reference.  (One live
# context at a time: two live llvmpipe contexts can differ in a few edge pixels.)
from stimuli.face.mesh import Part
posed = face.pose({"jaw_deg": 20.0})
parts = {k: Part(p.name, posed[k], p.faces, p.colours, p.material) for k, p in face.parts.items()}
ref = FaceRenderer(parts, view="mouth", size=size, backend=sys.argv[1] if len(sys.argv) > 1 else None).render()
import OpenGL, OpenGL.platform, pyrender
dark = lambda img: int(np.sum(img[60:200, 100:220].max(axis=2) < 40))
print(json.dumps({
    "backend": r.backend,
    "renderer": r.gl_renderer,
    "platform": type(OpenGL.platform.PLATFORM).__name__,
    "pyopengl": OpenGL.__version__,
    "pyglet_imported": "pyglet" in sys.modules,
    "viewer_is_stub": pyrender.Viewer.__module__ == "stimuli.render.pyrender_adapter",
    "numpy_has_infty": hasattr(np, "infty"),
    "shape": list(rest.shape), "dtype": str(rest.dtype),
    "dark_rest": dark(rest), "dark_open": dark(open_),
    "update_equals_reference": bool(np.array_equal(open_, ref)),
    "update_changes_image": bool(np.any(open_ != rest)),
    "repeatable": bool(np.array_equal(open_, again)),
    "msaa": r.msaa_samples,
}))
"""


@pytest.fixture(scope="module", params=["egl", "osmesa"])
def report(request):
    proc = run_python(
        PROBE.replace("sys.argv[1] if len(sys.argv) > 1 else None", repr(request.param))
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_real_context_on_the_requested_backend(report):
    assert report["renderer"]  # e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
    expected = {"egl": "EGLPlatform", "osmesa": "OSMesaPlatform"}[report["backend"]]
    assert report["platform"] == expected
    assert report["shape"] == [240, 320, 3] and report["dtype"] == "uint8"


def test_workarounds_still_needed_and_working(report):
    assert report["pyopengl"] == "3.1.10"  # pyrender's pin (3.1.0) cannot use OSMesa
    assert not report["pyglet_imported"] and report["viewer_is_stub"]
    assert not report["numpy_has_infty"]  # so pyrender's Mesh.bounds needs our subclass
    # Default anti-aliasing is supersampling; pyrender's MSAA is routed to 0 samples.
    assert report["msaa"] == 0


def test_vertex_update_reaches_the_gpu(report):
    # Updating the buffers in place draws exactly what a freshly built mesh draws.
    assert report["update_changes_image"]
    assert report["update_equals_reference"]
    assert report["repeatable"]


def test_jaw_opens_the_rendered_mouth(report):
    # The mouth view: the dark inner mouth appears when the jaw opens.
    assert report["dark_rest"] < 50
    assert report["dark_open"] > report["dark_rest"] + 500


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
        "from stimuli.face.face import load_face\n"
        "from stimuli.render.pyrender_adapter import FaceRenderer\n"
        "f = load_face()\n"
        "r = FaceRenderer(f.parts, view='mouth', size=(320, 240))\n"
        "print(hashlib.sha256(r.render(f.pose({'jaw_deg': 20.0})).tobytes()).hexdigest())\n"
    )
    digests = {run_python(code).stdout.strip() for _ in range(3)}
    assert len(digests) == 1 and len(digests.pop()) == 64
