"""lipstim's draw path: :class:`FaceRenderer` draws a face's parts with its own OpenGL program.

Why its own draw path: pyrender's forward renderer shades with a PBR shader that ends in
``pow(colour, 1/2.2)``, hard-codes 4x MSAA, always reads the depth buffer back and rebuilds
nothing when vertices change.  lipstim keeps pyrender for what it does well (creating EGL
device and OSMesa contexts, :mod:`pyrender.platforms`) and draws with a small program of its
own (:mod:`stimuli.render.shaders`): Blinn-Phong in linear light, every part in one vertex
buffer that is overwritten in place each frame (``glBufferSubData``), anti-aliasing resolved
in linear light, and each output encoded once, by a table, on the GPU.  Only the colour
attachments are read back.

Contexts come from :mod:`stimuli.render.pyrender_adapter`, which owns the pyrender
workarounds.  Anti-aliasing: ``ssaa2`` (default) draws at twice the size without multisampling and
  averages 2x2 blocks; ``msaa4`` uses 4 multisample samples, averaged by lipstim's resolve
  shader (never ``glBlitFramebuffer``); ``none``.  All three average in linear light.

Working buffer and outputs (:class:`Output`): when every output is 8-bit in one transfer
function the shading pass writes that encoding straight into an RGBA8 buffer (the fast
path; resolving decodes each sample exactly before averaging); otherwise it writes linear
light into RGBA16F, or RGBA32F when a float32 output is asked for.  The sidecar records which.

Per frame only what must be done is done: the index buffer may be reduced where the surface is
flat (``detail``, :mod:`stimuli.render.detail`; positions and normals stay the full mesh's), and
the resolve pass covers only the tiles the projected triangles can reach, the rest cleared to
the values the resolve gives for bare background (measured once, so the bytes are the same;
:mod:`stimuli.render.resolve`), and in a sequence a frame that repeats the previous frame's
positions is copied, not drawn.
"""

from __future__ import annotations

import ctypes
from collections.abc import Iterable, Iterator, Mapping, Sequence

import numpy as np

from stimuli.render import shaders
from stimuli.render.detail import ALGORITHM, Detail, drawn_faces, load_detail
from stimuli.render.materials import vertex_materials
from stimuli.render.outputs import (
    LINEAR_FLOAT,
    Output,
    RenderedFrame,
    working_buffer,
)
from stimuli.render.pyrender_adapter import (
    ENCODE_BINDING,
    bind_block,
    compile_program,
    import_pyrender,
    make_context,
    release_context,
)
from stimuli.render.resolve import TILE, Resolve
from stimuli.render.scene import (
    Camera,
    Lighting,
    frame_camera,
    load_background,
    load_lighting,
    load_view,
)
from stimuli.render.targets import colour_texture, framebuffer, renderbuffer
from stimuli.render.vertices import normal_topology, tile_clusters, tile_cover, vertex_block
from visemes.errors import LipstimError

ANTIALIASING = {"ssaa2": (2, 0), "msaa4": (1, 4), "none": (1, 0)}  # name -> (scale, samples)
# Relative luminance of linear BT.709 RGB (D65): the Y row of the RGB->XYZ matrix, as
# colour-science derives it from the primaries (a test checks they agree).
BT709_LUMINANCE = (0.21263901, 0.71516868, 0.07219232)
MAX_SIDE, MAX_PIXELS = 1920, 1920 * 1080


def check_size(size) -> tuple[int, int]:
    """``(width, height)`` validated: even, 16..1920 a side, at most 1920x1080 pixels."""
    width, height = (int(s) for s in size)
    if (
        width % 2
        or height % 2
        or not (16 <= width <= MAX_SIDE and 16 <= height <= MAX_SIDE)
        or width * height > MAX_PIXELS
    ):
        raise LipstimError(
            f"size {width}x{height}: width and height must be even, 16..1920, at most "
            "1920x1080 pixels in all (e.g. 640x480, 1280x720)"
        )
    return width, height


class FaceRenderer:
    """Offscreen renderer for a face's parts, reused frame after frame.

    Parameters
    ----------
    parts : dict name -> Part
        The meshes at rest.  Their order is the draw order (the skin first lets the depth
        test reject hidden fragments early).  :meth:`render_frame` replaces positions.
    view : a view preset name (``front``, ``three-quarter``, ``profile``, ``mouth``).
    size : (width, height), even, 16..1920 a side.
    backend : ``"egl"``, ``"osmesa"`` or None (auto / ``$LIPSTIM_GL``).
    antialias : ``"ssaa2"`` (default), ``"msaa4"`` or ``"none"``.
    outputs : the images to produce per frame (default: linear float32).
    landmarks : the face's landmarks (views that frame landmarks need them).
    camera : a fixed :class:`Camera`; default: framed from ``parts`` at rest and ``view``.
    lighting, background : preset names (``stimuli/render/data/lights.toml``,
        ``backgrounds.toml``), or a :class:`Lighting` / an RGB triple.
    exposure : linear gain on everything drawn, background included.
    face_table : the face's TOML data, for its skin/lips colours and material overrides.
    detail : a level-of-detail preset name (``"full"``, ``"reduced"``;
        ``stimuli/render/data/detail.toml``) or a :class:`Detail`: how many triangles are
        drawn (:mod:`stimuli.render.detail`).  The positions, normals and measures are
        always the full mesh's.
    reference_poses : the poses the reduction must hold in (part name -> (N, 3) mm each;
        the rest pose is always included); give the extremes the stimulus can reach.
    """

    def __init__(
        self,
        parts: Mapping,
        view: str = "front",
        size=(640, 480),
        backend: str | None = None,
        antialias: str = "ssaa2",
        outputs: Sequence[Output] = (LINEAR_FLOAT,),
        landmarks: Mapping | None = None,
        camera: Camera | None = None,
        lighting: str | Lighting = "studio",
        background: str | Sequence[float] = "grey18",
        exposure: float = 1.0,
        face_table: Mapping | None = None,
        detail: str | Detail = "full",
        reference_poses: Sequence[Mapping[str, np.ndarray]] = (),
    ):
        width, height = check_size(size)
        if antialias not in ANTIALIASING:
            raise LipstimError(
                f"unknown anti-aliasing '{antialias}'; valid: {', '.join(ANTIALIASING)}"
            )
        outputs = tuple(outputs)
        names = [o.name for o in outputs]
        if not outputs or len(set(names)) != len(names):
            raise LipstimError(f"outputs must be one or more, with distinct names: {names}")
        if not np.isfinite(exposure) or exposure <= 0:
            raise LipstimError(f"exposure {exposure} must be a positive number")
        self.size = (width, height)
        self.view = view
        self.antialias = antialias
        self.outputs = outputs
        self.exposure = float(exposure)
        self._scale, self.msaa_samples = ANTIALIASING[antialias]
        self.lighting = lighting if isinstance(lighting, Lighting) else load_lighting(lighting)
        bg = load_background(background) if isinstance(background, str) else background
        self.background = tuple(float(c) for c in bg)
        self.background_name = background if isinstance(background, str) else "custom"
        self.camera = camera or frame_camera(
            load_view(view), parts, landmarks or {}, width / height
        )
        self._view_proj = self.camera.projection(width / height) @ self.camera.view_matrix()
        self.working, self._coded = working_buffer(outputs)
        self._parts = dict(parts)
        self._materials, self._per_pixel, self.materials_record = vertex_materials(
            parts, face_table
        )
        self.detail = detail if isinstance(detail, Detail) else load_detail(detail)
        target = np.asarray(self.camera.target) - np.asarray(self.camera.eye)
        self.mm_per_px = float(
            2.0 * np.linalg.norm(target) * np.tan(np.radians(self.camera.yfov_deg) / 2) / height
        )
        self._drawn = drawn_faces(self._parts, reference_poses, self._materials,
                                  landmarks or {}, self.detail, self.mm_per_px,
                                  self.camera.eye)  # fmt: skip

        _, self.backend = import_pyrender(backend)
        from OpenGL import GL

        self._gl = GL
        self._platform = make_context(self.backend, width, height)
        try:
            self._build()
            self.gl_renderer = GL.glGetString(GL.GL_RENDERER).decode()
            self.gl_version = GL.glGetString(GL.GL_VERSION).decode()
        except BaseException:
            self.close()
            raise

    # --- set-up ---------------------------------------------------------------------------
    def _build(self) -> None:
        gl = self._gl
        names = list(self._parts)
        counts = [len(self._parts[n].vertices) for n in names]
        starts = np.concatenate([[0], np.cumsum(counts)])
        self._ranges = {n: (int(starts[i]), int(starts[i + 1])) for i, n in enumerate(names)}
        self._topology = {
            n: normal_topology(self._parts[n].faces, len(self._parts[n].vertices), self._drawn[n])
            for n in names
        }
        # Index order: the per-vertex-lit parts first (in part order: the skin first lets the
        # depth test reject hidden fragments early), then the per-pixel-lit ones; one draw call
        # per program.
        groups = (
            [i for i, n in enumerate(names) if n not in self._per_pixel],
            [i for i, n in enumerate(names) if n in self._per_pixel],
        )
        chunks = [
            np.asarray(self._drawn[names[i]], dtype=np.uint32).reshape(-1) + starts[i]
            for group in groups
            for i in group
        ]
        indices = np.concatenate(chunks).astype(np.uint32)
        n_vertex_lit = sum(self._drawn[names[i]].size for i in groups[0])
        self._draws = [(False, 0, n_vertex_lit), (True, n_vertex_lit, len(indices) - n_vertex_lit)]
        self._draws = [d for d in self._draws if d[2] > 0]
        static = np.hstack(
            [
                np.vstack([np.asarray(self._parts[n].colours, dtype=np.float32) for n in names]),
                np.vstack([self._materials[n] for n in names]),
            ]
        ).astype(np.float32)
        dynamic = np.vstack(
            [self._vertex_block(n, np.asarray(self._parts[n].vertices)) for n in names]
        )
        self._last = {n: np.array(self._parts[n].vertices, dtype=np.float64) for n in names}
        self._clusters = {
            n: tile_clusters(
                self._view_proj, self._parts[n].vertices, self._drawn[n], self.size, TILE
            )
            for n in names
        }
        self._covers = {n: self._cover(n, b[:, :3]) for n, b in
                        zip(names, np.split(dynamic, starts[1:-1]), strict=True)}  # fmt: skip

        self._vao = gl.glGenVertexArrays(1)
        gl.glBindVertexArray(self._vao)
        self._dynamic, static_vbo, ebo = gl.glGenBuffers(3)
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, self._dynamic)
        gl.glBufferData(gl.GL_ARRAY_BUFFER, dynamic.nbytes, dynamic, gl.GL_DYNAMIC_DRAW)
        for loc, offset in ((0, 0), (1, 12)):
            gl.glEnableVertexAttribArray(loc)
            gl.glVertexAttribPointer(loc, 3, gl.GL_FLOAT, False, 24, ctypes.c_void_p(offset))
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, static_vbo)
        gl.glBufferData(gl.GL_ARRAY_BUFFER, static.nbytes, static, gl.GL_STATIC_DRAW)
        gl.glEnableVertexAttribArray(2)
        gl.glVertexAttribPointer(2, 3, gl.GL_FLOAT, False, 20, ctypes.c_void_p(0))
        gl.glEnableVertexAttribArray(3)
        gl.glVertexAttribPointer(3, 2, gl.GL_FLOAT, False, 20, ctypes.c_void_p(12))
        gl.glBindBuffer(gl.GL_ELEMENT_ARRAY_BUFFER, ebo)
        gl.glBufferData(gl.GL_ELEMENT_ARRAY_BUFFER, indices.nbytes, indices, gl.GL_STATIC_DRAW)
        gl.glBindVertexArray(0)
        self._build_shading()
        self._build_targets()
        self._resolver.calibrate(self._work_fbo, self._clear)

    def _build_shading(self) -> None:
        self._programs = {}
        for per_pixel in sorted({d[0] for d in self._draws}):
            self._programs[per_pixel] = self._shading_program(per_pixel)

    def _shading_program(self, per_pixel: bool):
        gl = self._gl
        lights = self.lighting.lights
        defines = {"N_LIGHTS": max(1, len(lights))}
        if not per_pixel:
            defines["VERTEX_LIT"] = True
        if self._coded is not None:
            defines.update(CODED=True, TABLE_N=len(self._coded.table))
        prog = compile_program(
            gl, shaders.source(shaders.SHADE_VS, defines), shaders.source(shaders.SHADE_FS, defines)
        )
        gl.glUseProgram(prog)
        u = lambda name: gl.glGetUniformLocation(prog, name)  # noqa: E731
        gl.glUniformMatrix4fv(u("u_view_proj"), 1, gl.GL_TRUE, self._view_proj.astype(np.float32))
        gl.glUniform3fv(u("u_eye"), 1, np.asarray(self.camera.eye, np.float32))
        gl.glUniform3fv(u("u_ambient"), 1, np.asarray(self.lighting.ambient, np.float32))
        dirs = np.zeros((defines["N_LIGHTS"], 3), np.float32)
        rads = np.zeros((defines["N_LIGHTS"], 3), np.float32)
        for i, li in enumerate(lights):
            dirs[i], rads[i] = li.direction, li.radiance
        gl.glUniform3fv(u("u_light_dir"), len(dirs), dirs)
        gl.glUniform3fv(u("u_light_rad"), len(rads), rads)
        gl.glUniform1f(u("u_exposure"), self.exposure)
        bind_block(gl, prog, "EncodeTable", ENCODE_BINDING)
        gl.glUseProgram(0)
        return prog

    def _build_targets(self) -> None:
        gl = self._gl
        w, h = self.size
        k, samples = self._scale, self.msaa_samples
        fmt = {"rgba8": gl.GL_RGBA8, "rgba16f": gl.GL_RGBA16F, "rgba32f": gl.GL_RGBA32F}[
            self.working.split()[0]
        ]
        # One working buffer: drawing frame n + 1 into a second one while frame n resolves
        # was measured slower on llvmpipe (two cores shared by three busy threads).
        depth = renderbuffer(gl, gl.GL_DEPTH_COMPONENT24, samples, w * k, h * k)
        self._source = colour_texture(gl, fmt, samples, w * k, h * k)
        self._work_fbo = framebuffer(gl, [("tex", *self._source)], depth, self.backend)
        self._resolver = Resolve(gl, self.outputs, self._coded, self._source, self.size, k,
                                 samples, BT709_LUMINANCE, self.backend)  # fmt: skip
        gl.glUseProgram(0)
        gl.glPixelStorei(gl.GL_PACK_ALIGNMENT, 1)
        gl.glEnable(gl.GL_CULL_FACE)
        gl.glCullFace(gl.GL_BACK)
        if self._coded is not None:
            clear = self._coded_clear()
        else:
            clear = np.asarray(self.background, np.float64) * self.exposure
        self._clear = [float(c) for c in clear] + [1.0]

    def _coded_clear(self) -> np.ndarray:
        """The background as 8-bit codes of the working encoding (cleared exactly)."""
        table = np.asarray(self._coded.table, np.float64)
        lin = np.clip(np.asarray(self.background, np.float64) * self.exposure, 0.0, 1.0)
        x = np.sqrt(lin) * (len(table) - 1)
        return np.round(np.interp(x, np.arange(len(table)), table) * 255.0) / 255.0

    # --- per frame ------------------------------------------------------------------------
    def _vertex_block(self, name: str, positions: np.ndarray) -> np.ndarray:
        corners, op = self._topology[name]
        return vertex_block(positions, corners, op)

    def prepare(self, positions: Mapping[str, np.ndarray]) -> list[tuple]:
        """CPU work for new vertex positions: each changed part's interleaved positions and
        normals, and the screen bounds of its vertices.  Parts whose positions equal their
        last upload are left out."""
        blocks = []
        for name, pos in positions.items():
            part = self._parts.get(name)
            if part is None:
                raise LipstimError(
                    f"no part '{name}' in this renderer; parts: {', '.join(self._parts)}"
                )
            pos = np.asarray(pos, dtype=np.float64)
            if pos.shape != np.shape(part.vertices):
                raise ValueError(f"{name}: positions {pos.shape} != {np.shape(part.vertices)}")
            if np.array_equal(pos, self._last[name]):
                continue  # unchanged since the last upload: nothing to send
            self._last[name] = pos.copy()
            pos32 = pos.astype(np.float32)
            blocks.append((name, self._vertex_block(name, pos32), self._cover(name, pos32)))
        return blocks

    def _send(self, blocks: list[tuple]) -> None:
        """Overwrite the prepared parts' ranges of the vertex buffer in place."""
        if not blocks:
            return
        gl = self._gl
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, self._dynamic)
        for name, block, cover in blocks:
            start = self._ranges[name][0]
            gl.glBufferSubData(gl.GL_ARRAY_BUFFER, start * 24, block.nbytes, block)
            self._covers[name] = cover
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, 0)

    def upload(self, positions: Mapping[str, np.ndarray]) -> None:
        """Send new vertex positions (and their normals) for some or all parts; parts whose
        positions did not change since their last upload are skipped."""
        self._platform.make_current()
        self._send(self.prepare(positions))

    def _draw(self) -> None:
        """The shading pass, submitted and flushed: the rasteriser starts on it while the
        caller goes on."""
        gl = self._gl
        w, h = self.size
        k = self._scale
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, self._work_fbo)
        gl.glViewport(0, 0, w * k, h * k)
        gl.glClearColor(*self._clear)
        gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)
        gl.glEnable(gl.GL_DEPTH_TEST)
        if self._coded is not None:
            gl.glBindBufferBase(gl.GL_UNIFORM_BUFFER, ENCODE_BINDING,
                                self._resolver.tables[self._coded.name])  # fmt: skip
        gl.glBindVertexArray(self._vao)
        for per_pixel, first, count in self._draws:
            gl.glUseProgram(self._programs[per_pixel])
            gl.glDrawElements(
                gl.GL_TRIANGLES, count, gl.GL_UNSIGNED_INT, ctypes.c_void_p(4 * first)
            )
        gl.glFlush()

    def _cover(self, name: str, positions: np.ndarray) -> np.ndarray | None:
        """The output tiles part ``name``'s drawn triangles can touch at ``positions``."""
        return tile_cover(self._view_proj, positions, self._clusters[name], self.size, TILE)

    def _covered(self) -> np.ndarray | None:
        """The tiles any part as last sent can touch (None: any tile)."""
        covers = list(self._covers.values())
        return None if any(c is None for c in covers) else np.logical_or.reduce(covers)

    def render_frame(self, positions: Mapping[str, np.ndarray] | None = None) -> RenderedFrame:
        """Draw one frame and read back every output.

        Parameters
        ----------
        positions : dict part name -> (N, 3) float mm, optional
            New vertex positions for some or all parts (others keep their last positions).
        """
        self._platform.make_current()
        self._send(self.prepare(positions or {}))
        self._draw()
        self._resolver.resolve(self._covered())
        return self._resolver.read()

    def render_sequence(
        self, frames: Iterable[Mapping[str, np.ndarray]]
    ) -> Iterator[RenderedFrame]:
        """Render each positions mapping of ``frames`` in order, pipelined: while the
        rasteriser draws frame n, the next positions are produced (the iterable's own work,
        e.g. posing the face) and their normals computed.  A frame whose positions equal the
        previous frame's (a held pose, neutral lead-in and lead-out frames) is not drawn
        again: it is a copy of the previous frame's images, which are the same bytes.  The
        frames are the same, byte for byte, as :meth:`render_frame` one at a time would give."""
        it = iter(frames)
        nxt = next(it, None)
        blocks = self.prepare(nxt) if nxt is not None else None
        held = None  # the last frame drawn, kept while the frames after it repeat it
        try:
            while blocks is not None:
                if held is not None and not blocks:  # nothing moved: the same pixels
                    nxt = next(it, None)
                    blocks = self.prepare(nxt) if nxt is not None else None
                    yield held.copy()
                    continue
                self._platform.make_current()
                self._send(blocks)
                self._draw()
                blocks = None
                nxt = next(it, None)
                blocks = self.prepare(nxt) if nxt is not None else None
                self._platform.make_current()
                self._resolver.resolve(self._covered())
                frame = self._resolver.read()
                # Keep a private copy only when the next frame repeats this one (the caller
                # may reuse the arrays it is given).
                held = frame.copy() if blocks is not None and not blocks else None
                yield frame
        finally:
            for name, *_ in blocks or ():  # prepared but never sent: force the next upload
                self._last[name] = np.full_like(self._last[name], np.nan)

    def render(self, positions: Mapping[str, np.ndarray] | None = None) -> np.ndarray:
        """Draw one frame; returns the first output's ``(H, W, 3)`` image."""
        return self.render_frame(positions).images[self.outputs[0].name]

    def describe(self) -> dict:
        """What the sidecar records about this renderer."""
        return {
            "backend": self.backend,
            "gl_renderer": self.gl_renderer,
            "gl_version": self.gl_version,
            "draw_path": "lipstim Blinn-Phong (stimuli/render/shaders.py), linear light",
            "antialias": self.antialias,
            "msaa_samples": self.msaa_samples,
            "supersampling": self._scale,
            "working_buffer": self.working,
            "view": self.view,
            "camera": self.camera.as_dict(),
            "lighting": self.lighting.as_dict(),
            "background": {"preset": self.background_name, "linear_rgb": list(self.background)},
            "exposure": self.exposure,
            "materials": self.materials_record,
            "detail": {
                **self.detail.as_dict(),
                "algorithm": ALGORITHM if self.detail.reduce else None,
                "mm_per_px": round(self.mm_per_px, 6),
                "triangles": {n: int(len(p.faces)) for n, p in self._parts.items()},
                "triangles_drawn": {n: int(len(f)) for n, f in self._drawn.items()},
            },
            "width": self.size[0],
            "height": self.size[1],
            "outputs": {o.name: {"transfer": o.transfer, "dtype": o.dtype} for o in self.outputs},
        }

    def close(self) -> None:
        """Release the OpenGL context."""
        platform = getattr(self, "_platform", None)
        self._platform = None
        release_context(self.backend, platform)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
