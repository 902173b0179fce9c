"""The one module that touches pyrender and OpenGL.

It owns every workaround this stack needs (each is tested in ``tests/test_render.py``):

* ``PYOPENGL_PLATFORM`` is bound before OpenGL is imported (:mod:`stimuli.render.platform`).
* ``import pyrender`` imports its pyglet viewer, which needs X libraries: a stand-in module
  named ``pyrender.viewer`` is placed first, so the viewer is never imported.
* NumPy 2 removed ``np.infty``, which ``pyrender.Mesh.bounds`` uses: meshes here are a
  subclass whose bounds use ``np.inf``.
* pyrender does not re-upload vertices changed after the first draw: :meth:`FaceRenderer.render`
  writes new positions and normals straight into the existing vertex buffer with
  ``glBufferSubData`` (no mesh is rebuilt per frame).
* MSAA is hard-coded at 4 samples by pyrender; OSMesa ignores it.  Worse, on Mesa's llvmpipe
  4x MSAA is not deterministic: the same draw in two processes differed in single edge pixels.
  The adapter routes pyrender's sample count through :func:`_msaa_control`, and the default
  anti-aliasing is supersampling (``"ssaa2"``: draw at twice the size without MSAA, average
  2x2 blocks in linear light), which is deterministic on every backend.  ``"msaa4"`` and
  ``"none"`` are available; the sidecar records which was used.

Output encoding: pyrender's default shader writes ``pow(linear, 1/2.2)`` to an 8-bit
framebuffer.  :attr:`FaceRenderer.encoding` says so (``"gamma-2.2"``), and the encode stage
converts it to the file's transfer function; it is never written unlabelled.
"""

from __future__ import annotations

import sys
import types
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stimuli.face.mesh import Part, vertex_normals, vertex_normals_operator
from stimuli.render.platform import choose_backend
from visemes.datafiles import load_table
from visemes.errors import LipstimError

OUTPUT_ENCODING = "gamma-2.2"
ANTIALIASING = {"ssaa2": (2, 0), "msaa4": (1, 4), "none": (1, 0)}  # name -> (scale, samples)


def _msaa_control(renderer_module):
    """Make pyrender's hard-coded MSAA sample count settable; returns the control function,
    whose ``samples`` attribute is used for every multisample buffer created after."""
    current = renderer_module.glRenderbufferStorageMultisample
    if getattr(current, "lipstim_control", False):
        return current

    def storage(target, samples, internal_format, width, height):
        return current(target, storage.samples, internal_format, width, height)

    storage.samples = 4
    storage.lipstim_control = True
    renderer_module.glRenderbufferStorageMultisample = storage
    return storage


class _NoViewer:
    """Stands in for pyrender.Viewer, which lipstim never uses (it needs a display)."""

    def __init__(self, *args, **kwargs):
        raise LipstimError("pyrender's interactive viewer is not available in lipstim (headless)")


def import_pyrender(backend: str | None = None):
    """Bind the OpenGL platform, keep the viewer out, import pyrender; returns the module."""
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


@dataclass(frozen=True)
class View:
    """A camera preset: ``eye`` and ``target`` (3,) mm, ``up`` (3,), ``yfov_deg``."""

    name: str
    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    yfov_deg: float
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)

    def pose(self) -> np.ndarray:
        """4x4 camera-to-world matrix (OpenGL convention: the camera looks down -z)."""
        eye, target, up = (
            np.asarray(v, dtype=np.float64) for v in (self.eye, self.target, self.up)
        )
        back = eye - target
        back /= np.linalg.norm(back)
        right = np.cross(up, back)
        right /= np.linalg.norm(right)
        true_up = np.cross(back, right)
        m = np.eye(4)
        m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, true_up, back, eye
        return m


def _light_pose(direction_from) -> np.ndarray:
    """Pose of a directional light shining from ``direction_from`` toward the origin."""
    d = np.asarray(direction_from, dtype=np.float64)
    return View("light", tuple(d * 100.0), (0.0, 0.0, 0.0), 1.0).pose()


def load_view(name: str, presets: str | Path = "views") -> tuple[View, dict]:
    """A view preset by name, plus the lights/background section of the preset file."""
    table = load_table("stimuli.render", presets)
    views = table.section("views")
    if name not in views:
        raise LipstimError(f"unknown view '{name}'; valid: {', '.join(views)}")
    v = views[name]
    view = View(
        name,
        tuple(v["eye"]),
        tuple(v["target"]),
        table.number(v, "yfov_deg", f"views.{name}", lo=1.0, hi=120.0),
    )
    return view, {k: table.data[k] for k in ("background", "ambient", "lights")}


class FaceRenderer:
    """Offscreen renderer for a face's parts, reused frame after frame.

    Parameters
    ----------
    parts : dict name -> Part
        The meshes at rest (positions are replaced per frame by :meth:`render`).
    view : str
        A view preset (``front``, ``three-quarter``, ``profile``, ``mouth``).
    size : (width, height)
        Even pixel dimensions, 16..4096.
    backend : ``"egl"``, ``"osmesa"`` or None (auto / ``$LIPSTIM_GL``).
    antialias : ``"ssaa2"`` (default, deterministic), ``"msaa4"`` or ``"none"``.
    """

    def __init__(
        self,
        parts: dict[str, Part],
        view: str = "front",
        size=(640, 480),
        backend=None,
        antialias: str = "ssaa2",
    ):
        width, height = (int(s) for s in size)
        if width % 2 or height % 2 or not (16 <= width <= 4096 and 16 <= height <= 4096):
            raise LipstimError(
                f"size {width}x{height}: width and height must be even, 16..4096 (e.g. 640x480)"
            )
        if antialias not in ANTIALIASING:
            raise LipstimError(
                f"unknown anti-aliasing '{antialias}'; valid: {', '.join(ANTIALIASING)}"
            )
        pyrender, self.backend = import_pyrender(backend)
        from OpenGL import GL

        self._gl = GL
        self.size = (width, height)
        self.view, scene_cfg = load_view(view)
        self.encoding = OUTPUT_ENCODING
        self.antialias = antialias
        self._scale, samples = ANTIALIASING[antialias]
        self.msaa_samples = samples if self.backend == "egl" else 0  # OSMesa has no MSAA
        self._to_linear = ((np.arange(256) / 255.0) ** 2.2).astype(np.float32)

        class _Mesh(pyrender.Mesh):
            # pyrender's Mesh.bounds uses np.infty, removed in NumPy 2.
            @property
            def bounds(self):
                if self._bounds is None:
                    lo = np.min([p.bounds[0] for p in self.primitives], axis=0)
                    hi = np.max([p.bounds[1] for p in self.primitives], axis=0)
                    self._bounds = np.array([lo, hi])
                return self._bounds

        bg = [*scene_cfg["background"]["colour"], 1.0]
        self.scene = pyrender.Scene(bg_color=bg, ambient_light=scene_cfg["ambient"]["colour"])
        self._parts = parts
        self._prims = {}
        self._colours = {}
        self._normal_ops = {}
        for name, part in parts.items():
            op = vertex_normals_operator(len(part.vertices), part.faces)
            colours = np.hstack([part.colours, np.ones((len(part.colours), 1))]).astype(np.float32)
            material = pyrender.MetallicRoughnessMaterial(
                baseColorFactor=[1.0, 1.0, 1.0, 1.0],
                metallicFactor=float(part.material.get("metallic", 0.0)),
                roughnessFactor=float(part.material.get("roughness", 0.6)),
            )
            prim = pyrender.Primitive(
                positions=part.vertices.astype(np.float32),
                normals=vertex_normals(part.vertices, part.faces, op),
                indices=part.faces.astype(np.uint32),
                color_0=colours,
                material=material,
            )
            self.scene.add(_Mesh(primitives=[prim]), name=name)
            self._prims[name] = prim
            self._colours[name] = colours
            self._normal_ops[name] = op
        camera = pyrender.PerspectiveCamera(
            yfov=np.radians(self.view.yfov_deg), aspectRatio=width / height, znear=50.0, zfar=2000.0
        )
        self.scene.add(camera, pose=self.view.pose())
        for light in scene_cfg["lights"].values():
            self.scene.add(
                pyrender.DirectionalLight(color=light["colour"], intensity=light["intensity"]),
                pose=_light_pose(light["direction_from"]),
            )
        try:
            self._renderer = pyrender.OffscreenRenderer(width * self._scale, height * self._scale)
        except Exception as exc:  # pyrender raises bare exceptions for context failures
            raise LipstimError(
                f"could not create an OpenGL context via {self.backend}: {exc}"
            ) from None
        self._flags = pyrender.RenderFlags.NONE
        _msaa_control(sys.modules["pyrender.renderer"]).samples = self.msaa_samples
        self.render()  # the first draw uploads every buffer and creates the framebuffers
        self.gl_renderer = GL.glGetString(GL.GL_RENDERER).decode()
        self.gl_version = GL.glGetString(GL.GL_VERSION).decode()

    def _upload(self, name: str, positions: np.ndarray) -> None:
        """Overwrite one part's vertex buffer (positions, normals, colours interleaved)."""
        part, prim = self._parts[name], self._prims[name]
        if positions.shape != part.vertices.shape:
            raise ValueError(f"{name}: positions {positions.shape} != {part.vertices.shape}")
        if not prim._buffers:
            raise RuntimeError("pyrender has not uploaded this mesh yet")
        normals = vertex_normals(positions, part.faces, self._normal_ops[name])
        data = np.ascontiguousarray(
            np.hstack([positions.astype(np.float32), normals, self._colours[name]]),
            dtype=np.float32,
        )
        gl = self._gl
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, prim._buffers[0])
        gl.glBufferSubData(gl.GL_ARRAY_BUFFER, 0, data.nbytes, data)
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, 0)

    def render(self, positions: dict[str, np.ndarray] | None = None) -> np.ndarray:
        """Draw one frame.

        Parameters
        ----------
        positions : dict part name -> (N, 3) float mm, optional
            New vertex positions for some or all parts (others keep their last positions).

        Returns
        -------
        (height, width, 3) uint8, encoded as :attr:`encoding` (gamma 2.2).
        """
        if positions:
            self._renderer._platform.make_current()
            for name, pos in positions.items():
                self._upload(name, np.asarray(pos))
        colour, _ = self._renderer.render(self.scene, flags=self._flags)
        if self._scale == 1:
            return colour
        return self._downsample(colour)

    def _downsample(self, image: np.ndarray) -> np.ndarray:
        """Average k x k blocks in linear light, re-encode as gamma 2.2 uint8."""
        k = self._scale
        w, h = self.size
        lin = self._to_linear[image].reshape(h, k, w, k, 3).mean(axis=(1, 3))
        return np.round(255.0 * lin ** (1 / 2.2)).astype(np.uint8)

    def close(self) -> None:
        """Release the OpenGL context."""
        if getattr(self, "_renderer", None) is not None:
            self._renderer.delete()
            self._renderer = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
