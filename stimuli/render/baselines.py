"""Reference renderers for the benchmark (``benchmarks/bench_render.py``); the pipeline never
uses them.  They live here because OpenGL and pyrender are touched only inside
``stimuli/render``.

* :class:`FloorRenderer` is the floor: the least a renderer of this mesh can do per frame on
  the same context -- a minimal Lambert program, one vertex buffer overwritten with
  ``glBufferSubData``, an RGBA8 multisampled framebuffer resolved with ``glBlitFramebuffer``,
  and an RGB8 ``glReadPixels``.  No materials, no linear-light resolve, no encoding, no
  luminance.
* :class:`NaiveRenderer` is the loop most first attempts write: a new ``pyrender.Mesh`` from a
  ``trimesh.Trimesh`` every frame, pyrender's default PBR shader, its 4x MSAA and its colour
  *and* depth readback.
"""

from __future__ import annotations

import ctypes

import numpy as np

from stimuli.render.pyrender_adapter import (
    compile_program,
    import_pyrender,
    make_context,
    release_context,
)
from stimuli.render.scene import Camera, Lighting
from stimuli.render.targets import framebuffer, renderbuffer

FLOOR_VS = """#version 330 core
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
uniform mat4 u_view_proj;
out vec3 v_normal;
void main() { v_normal = a_normal; gl_Position = u_view_proj * vec4(a_position, 1.0); }
"""
FLOOR_FS = """#version 330 core
in vec3 v_normal;
uniform vec3 u_light;
out vec4 o_colour;
void main() {
    float d = max(dot(normalize(v_normal), u_light), 0.0);
    o_colour = vec4(vec3(0.05 + 0.8 * d), 1.0);
}
"""


class FloorRenderer:
    """The floor: draw ``faces`` from an ``(N, 6)`` float32 positions+normals block."""

    def __init__(self, faces: np.ndarray, n_vertices: int, camera: Camera, size, backend=None,
                 samples: int = 4, light=(0.0, 0.0, 1.0)):  # fmt: skip
        _, self.backend = import_pyrender(backend)
        from OpenGL import GL as gl

        self._gl = gl
        self.size = w, h = size
        self._platform = make_context(self.backend, w, h)
        self._program = compile_program(gl, FLOOR_VS, FLOOR_FS)
        gl.glUseProgram(self._program)
        vp = camera.projection(w / h) @ camera.view_matrix()
        gl.glUniformMatrix4fv(gl.glGetUniformLocation(self._program, "u_view_proj"), 1,
                              gl.GL_TRUE, vp.astype(np.float32))  # fmt: skip
        light = np.asarray(light, np.float64)
        gl.glUniform3fv(gl.glGetUniformLocation(self._program, "u_light"), 1,
                        (light / np.linalg.norm(light)).astype(np.float32))  # fmt: skip
        indices = np.ascontiguousarray(faces, dtype=np.uint32).reshape(-1)
        self._count = len(indices)
        self._vao = gl.glGenVertexArrays(1)
        gl.glBindVertexArray(self._vao)
        self._vbo, ebo = gl.glGenBuffers(2)
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, self._vbo)
        gl.glBufferData(gl.GL_ARRAY_BUFFER, n_vertices * 24, None, gl.GL_DYNAMIC_DRAW)
        for loc, offset in ((0, 0), (1, 12)):
            gl.glEnableVertexAttribArray(loc)
            gl.glVertexAttribPointer(loc, 3, gl.GL_FLOAT, False, 24, ctypes.c_void_p(offset))
        gl.glBindBuffer(gl.GL_ELEMENT_ARRAY_BUFFER, ebo)
        gl.glBufferData(gl.GL_ELEMENT_ARRAY_BUFFER, indices.nbytes, indices, gl.GL_STATIC_DRAW)
        gl.glBindVertexArray(0)

        def target(samples, depth):
            colour = ("rb", None, renderbuffer(gl, gl.GL_RGBA8, samples, w, h))
            z = renderbuffer(gl, gl.GL_DEPTH_COMPONENT24, samples, w, h) if depth else None
            return framebuffer(gl, [colour], z, self.backend)

        self._ms = target(samples, depth=True)
        self._resolved = target(0, depth=False)
        gl.glEnable(gl.GL_CULL_FACE)
        gl.glPixelStorei(gl.GL_PACK_ALIGNMENT, 1)

    def render(self, block: np.ndarray) -> np.ndarray:
        """Upload positions+normals, draw, resolve, read RGB8 (bottom row first)."""
        gl = self._gl
        w, h = self.size
        self._platform.make_current()
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, self._vbo)
        gl.glBufferSubData(gl.GL_ARRAY_BUFFER, 0, block.nbytes, block)
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, self._ms)
        gl.glViewport(0, 0, w, h)
        gl.glClearColor(0.18, 0.18, 0.18, 1.0)
        gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)
        gl.glEnable(gl.GL_DEPTH_TEST)
        gl.glUseProgram(self._program)
        gl.glBindVertexArray(self._vao)
        gl.glDrawElements(gl.GL_TRIANGLES, self._count, gl.GL_UNSIGNED_INT, None)
        gl.glBindFramebuffer(gl.GL_READ_FRAMEBUFFER, self._ms)
        gl.glBindFramebuffer(gl.GL_DRAW_FRAMEBUFFER, self._resolved)
        gl.glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, gl.GL_COLOR_BUFFER_BIT, gl.GL_NEAREST)
        gl.glBindFramebuffer(gl.GL_READ_FRAMEBUFFER, self._resolved)
        image = np.empty((h, w, 3), np.uint8)
        gl.glReadPixels(0, 0, w, h, gl.GL_RGB, gl.GL_UNSIGNED_BYTE, image.ctypes.data)
        return image

    def close(self) -> None:
        release_context(self.backend, self._platform)
        self._platform = None


class NaiveRenderer:
    """pyrender used directly: every frame a new Mesh per part, default shader, MSAA 4."""

    def __init__(self, parts: dict, camera: Camera, lighting: Lighting, size, backend=None):
        pyrender, self.backend = import_pyrender(backend)
        import trimesh

        self._pyrender, self._trimesh = pyrender, trimesh

        class _Mesh(pyrender.Mesh):
            # pyrender's Mesh.bounds uses np.infty, which NumPy 2 removed.
            @property
            def bounds(self):
                if self._bounds is None:
                    lo = np.min([p.bounds[0] for p in self.primitives], axis=0)
                    hi = np.max([p.bounds[1] for p in self.primitives], axis=0)
                    self._bounds = np.array([lo, hi])
                return self._bounds

        self._mesh_class = _Mesh
        self._parts = parts
        w, h = size
        self.scene = pyrender.Scene(bg_color=[0.18, 0.18, 0.18, 1.0],
                                    ambient_light=lighting.ambient)  # fmt: skip
        cam = pyrender.PerspectiveCamera(yfov=np.radians(camera.yfov_deg), aspectRatio=w / h,
                                         znear=camera.znear, zfar=camera.zfar)  # fmt: skip
        self.scene.add(cam, pose=camera.pose())
        for li in lighting.lights:
            d = np.asarray(li.direction)
            pose = Camera(tuple(d * 100.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), 1.0, 1.0, 2.0)
            if abs(d[1]) > 0.999:
                pose = Camera(tuple(d * 100.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 1.0, 1.0, 2.0)
            self.scene.add(pyrender.DirectionalLight(color=np.ones(3), intensity=float(
                np.max(li.radiance)) * np.pi), pose=pose.pose())  # fmt: skip
        self._nodes = []
        self._renderer = pyrender.OffscreenRenderer(w, h)

    def render(self, positions: dict) -> np.ndarray:
        """Rebuild every part's mesh from ``positions`` and render (colour and depth)."""
        for node in self._nodes:
            self.scene.remove_node(node)
        self._nodes = []
        for name, part in self._parts.items():
            tm = self._trimesh.Trimesh(positions[name], part.faces, vertex_colors=part.colours,
                                       process=False)  # fmt: skip
            mesh = self._pyrender.Mesh.from_trimesh(tm)
            self._nodes.append(self.scene.add(self._mesh_class(primitives=mesh.primitives)))
        colour, _depth = self._renderer.render(self.scene)
        return colour

    def close(self) -> None:
        """Release pyrender's context (its EGL teardown ends every context on the device
        display, so close this one last)."""
        if self._renderer is not None:
            self._renderer.delete()
            self._renderer = None
