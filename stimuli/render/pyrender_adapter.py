"""The module that touches pyrender: headless OpenGL contexts, and small PyOpenGL helpers.

lipstim uses pyrender for what it does well, creating EGL device and OSMesa contexts
(:mod:`pyrender.platforms`), and draws with its own program (:mod:`stimuli.render.renderer`,
:mod:`stimuli.render.shaders`).  Workarounds owned here (tested in ``tests/stimuli/render/test_render.py``):

* ``PYOPENGL_PLATFORM`` is bound before OpenGL is imported (:mod:`stimuli.render.platform`).
* ``import pyrender`` imports its pyglet viewer, which needs X libraries: a stand-in module
  named ``pyrender.viewer`` is registered first, so the viewer is never imported.
* pyrender's ``delete_context`` for EGL calls ``eglTerminate``, which ends every other live
  context on the same device display; :func:`release_context` destroys only its own.
* pyrender's OSMesa platform says it "does not support framebuffers"; the core-profile
  context it creates does, and lipstim renders into its own framebuffer objects on both.
"""

from __future__ import annotations

import os
import sys
import types

import numpy as np

from stimuli.render.platform import choose_backend
from visemes.errors import LipstimError


class _NoViewer:
    """Stands in for pyrender.Viewer, which lipstim never uses (it needs a display)."""

    def __init__(self, *args, **kwargs):
        raise LipstimError("pyrender's interactive viewer is not available in lipstim (headless)")


def import_pyrender(backend: str | None = None):
    """Bind the OpenGL platform, keep the viewer out, import pyrender; returns
    ``(pyrender, backend)``."""
    chosen = choose_backend(backend)
    if "pyrender" not in sys.modules:
        stub = types.ModuleType("pyrender.viewer")
        stub.Viewer = _NoViewer
        sys.modules.setdefault("pyrender.viewer", stub)
    try:
        import pyrender
    except ImportError as exc:
        raise LipstimError(
            f"pyrender cannot be imported ({exc}); run ./run setup to install it"
        ) from None
    return pyrender, chosen


def make_context(backend: str, width: int, height: int):
    """A current headless OpenGL context (a pyrender platform object) on ``backend``."""
    if backend == "egl":
        from pyrender.platforms import egl

        platform = egl.EGLPlatform(
            width, height, device=egl.get_device_by_index(int(os.environ.get("EGL_DEVICE_ID", "0")))
        )
    else:
        from pyrender.platforms.osmesa import OSMesaPlatform

        platform = OSMesaPlatform(width, height)
    try:
        platform.init_context()
        platform.make_current()
    except Exception as exc:  # pyrender raises bare exceptions for context failures
        raise LipstimError(f"could not create an OpenGL context via {backend}: {exc}") from None
    return platform


def release_context(backend: str, platform) -> None:
    """Destroy a context made by :func:`make_context` (None: nothing to do).

    For EGL only the context is destroyed: pyrender's ``delete_context`` also calls
    ``eglTerminate``, which would tear down every other live context on the same EGL device
    display."""
    if platform is None:
        return
    if backend != "egl":
        platform.delete_context()
        return
    from OpenGL import EGL

    display, context = platform._egl_display, platform._egl_context
    EGL.eglMakeCurrent(display, EGL.EGL_NO_SURFACE, EGL.EGL_NO_SURFACE, EGL.EGL_NO_CONTEXT)
    EGL.eglDestroyContext(display, context)
    platform._egl_context = None
    platform._egl_display = None  # so pyrender's own __del__ terminates nothing


def compile_program(gl, vertex: str, fragment: str):
    """A linked GLSL program; a shader that does not compile is lipstim's bug (RuntimeError)."""
    from OpenGL.GL import shaders as glsl

    try:
        return glsl.compileProgram(
            glsl.compileShader(vertex, gl.GL_VERTEX_SHADER),
            glsl.compileShader(fragment, gl.GL_FRAGMENT_SHADER),
            validate=False,
        )
    except RuntimeError as exc:  # a shader that does not compile is lipstim's bug
        raise RuntimeError(f"lipstim shader failed to compile: {str(exc)[:2000]}") from None


# Uniform-block binding points of the transfer tables (the shaders' EncodeTable, DecodeTable).
ENCODE_BINDING, DECODE_BINDING = 0, 1


def table_buffer(gl, values: np.ndarray) -> int:
    """A uniform buffer holding ``values`` ``(N,)`` as a std140 ``vec4[ceil(N / 4)]`` (zero
    padded), read by the shaders as ``table[i >> 2][i & 3]``.  On llvmpipe a uniform read
    costs far less than a texel fetch, and a resolve does 18 table reads per pixel."""
    data = np.zeros(-(-len(values) // 4) * 4, dtype=np.float32)
    data[: len(values)] = np.asarray(values, dtype=np.float32)
    if data.nbytes > gl.glGetIntegerv(gl.GL_MAX_UNIFORM_BLOCK_SIZE):
        raise RuntimeError(f"a {len(values)}-entry table exceeds this GL's uniform block size")
    ubo = gl.glGenBuffers(1)
    gl.glBindBuffer(gl.GL_UNIFORM_BUFFER, ubo)
    gl.glBufferData(gl.GL_UNIFORM_BUFFER, data.nbytes, data, gl.GL_STATIC_DRAW)
    gl.glBindBuffer(gl.GL_UNIFORM_BUFFER, 0)
    return ubo


def bind_block(gl, program: int, block: str, binding: int) -> None:
    """Point ``program``'s uniform block ``block`` (if it has one) at ``binding``."""
    index = gl.glGetUniformBlockIndex(program, block)
    if index != gl.GL_INVALID_INDEX:
        gl.glUniformBlockBinding(program, index, binding)
