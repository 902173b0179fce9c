"""The resolve-and-encode passes of :class:`stimuli.render.renderer.FaceRenderer`: from the
working buffer to each output's image (the second pass of :mod:`stimuli.render.shaders`).

Per frame only the pixels the drawn triangles can touch are resolved: the renderer gives a
grid of :data:`TILE`-pixel tiles (:func:`stimuli.render.vertices.tile_cover`), the covered
tiles are drawn as quads, and every other pixel is cleared to what the resolve gives for bare
background, measured once at start-up (:meth:`Resolve.calibrate`), so the bytes are the same
as resolving every pixel.

Every method takes the caller's current OpenGL context.
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence

import numpy as np

from stimuli.render import shaders
from stimuli.render.outputs import READ_TYPES, Output, RenderedFrame
from stimuli.render.pyrender_adapter import (
    DECODE_BINDING,
    ENCODE_BINDING,
    bind_block,
    compile_program,
    table_buffer,
)
from stimuli.render.targets import framebuffer, renderbuffer
from stimuli.render.vertices import cover_quads

TILE = 16  # pixels a side of the tiles the resolve covers or clears
OUT_FORMATS = {"uint8": "GL_RGBA8", "uint16": "GL_RGBA16", "float16": "GL_RGBA16F",
               "float32": "GL_RGBA32F"}  # fmt: skip
SCALE = {"uint8": 255.0, "uint16": 65535.0}  # stored value -> normalised read-back


class Resolve:
    """One pass per output, each writing its encoding (and the first also the luminance).

    Parameters
    ----------
    gl : the ``OpenGL.GL`` module.
    outputs : the outputs, in order.
    coded : the output whose transfer the working buffer holds as 8-bit codes, or None
        (linear light).
    source : ``(target, name)`` of the working buffer's colour texture.
    size : output (width, height) pixels; the working buffer is ``scale`` times that.
    scale, samples : supersampling factor and multisample count of the working buffer.
    luminance_weights : the linear RGB weights of relative luminance.
    backend : the context's backend name, for errors.
    """

    def __init__(self, gl, outputs: Sequence[Output], coded: Output | None, source,
                 size: tuple[int, int], scale: int, samples: int,
                 luminance_weights: Sequence[float], backend: str):  # fmt: skip
        self._gl = gl
        self.size = size
        self._coded = coded
        self._source = source
        w, h = size
        # Each encoded output's transfer table (the shading pass reads the coded output's
        # too), and the coded output's inverse, as uniform buffers.
        self.tables = {o.name: table_buffer(gl, o.table) for o in outputs if o.encoded}
        if coded is not None:
            self.tables["decode"] = table_buffer(gl, coded.inverse)
        self.passes = []
        for i, o in enumerate(outputs):
            fmt = getattr(gl, OUT_FORMATS[o.dtype])
            attachments = [("rb", None, renderbuffer(gl, fmt, 0, w, h))]
            if i == 0:
                attachments.append(("rb", None, renderbuffer(gl, gl.GL_R32F, 0, w, h)))
            fbo = framebuffer(gl, attachments, None, backend)
            defines = {"SAMPLES": max(samples, 1), "SCALE": scale}
            if coded is not None:
                defines["CODED_SOURCE"] = True
            if o.encoded:
                defines.update(ENCODE=True, TABLE_N=len(o.table))
            if i == 0:
                defines["LUMINANCE"] = True
            prog = compile_program(
                gl,
                shaders.source(shaders.RESOLVE_VS, {}),
                shaders.source(shaders.RESOLVE_FS, defines),
            )
            gl.glUseProgram(prog)
            gl.glUniform1i(gl.glGetUniformLocation(prog, "u_source"), 0)
            bind_block(gl, prog, "EncodeTable", ENCODE_BINDING)
            bind_block(gl, prog, "DecodeTable", DECODE_BINDING)
            gl.glUniform1i(gl.glGetUniformLocation(prog, "u_height"), h)
            gl.glUniform3fv(gl.glGetUniformLocation(prog, "u_luminance_weights"), 1,
                            np.asarray(luminance_weights, np.float32))  # fmt: skip
            self.passes.append((o, fbo, prog))
        gl.glUseProgram(0)
        self._vao = gl.glGenVertexArrays(1)
        gl.glBindVertexArray(self._vao)
        self._quads = gl.glGenBuffers(1)
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, self._quads)
        gl.glEnableVertexAttribArray(0)
        gl.glVertexAttribPointer(0, 2, gl.GL_FLOAT, False, 8, ctypes.c_void_p(0))
        gl.glBindVertexArray(0)
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, 0)
        self._outside = None

    def calibrate(self, work_fbo: int, clear: Sequence[float]) -> None:
        """What every output (and the luminance) holds where nothing is drawn: clear the
        working buffer ``work_fbo`` to ``clear`` (RGBA as the buffer stores it), resolve
        every pixel once and keep the values, for the pixels outside the covered tiles."""
        gl = self._gl
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, work_fbo)
        gl.glClearColor(*clear)
        gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)
        self.resolve(None)
        self._outside = []
        for i, (o, _, _) in enumerate(self.passes):
            pixel = self._read(i, 0, o.dtype, 3)[0, 0].astype(np.float64)
            colour = np.r_[pixel / SCALE.get(o.dtype, 1.0), 1.0].astype(np.float32)
            lum = None
            if i == 0:
                lum = np.array([self._read(i, 1, "float32", 1)[0, 0], 0, 0, 0], np.float32)
            self._outside.append((colour, lum))
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, 0)

    def resolve(self, cover: np.ndarray | None) -> None:
        """Run every pass over the tiles ``cover`` marks (:func:`tile_cover`; None: every
        pixel), the other pixels cleared to the calibrated background results."""
        gl = self._gl
        w, h = self.size
        quads = cover_quads(cover, TILE, self.size)
        gl.glDisable(gl.GL_DEPTH_TEST)
        gl.glBindVertexArray(self._vao)
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, self._quads)
        if len(quads):  # nothing to resolve: the outputs are only cleared
            gl.glBufferData(gl.GL_ARRAY_BUFFER, quads.nbytes, quads, gl.GL_STREAM_DRAW)
        gl.glViewport(0, 0, w, h)
        for i, (o, fbo, prog) in enumerate(self.passes):
            gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, fbo)
            if cover is not None and self._outside is not None:
                colour, lum = self._outside[i]
                gl.glClearBufferfv(gl.GL_COLOR, 0, colour)
                if lum is not None:
                    gl.glClearBufferfv(gl.GL_COLOR, 1, lum)
            if not len(quads):
                continue
            gl.glUseProgram(prog)
            gl.glActiveTexture(gl.GL_TEXTURE0)
            gl.glBindTexture(*self._source)
            if o.encoded:
                gl.glBindBufferBase(gl.GL_UNIFORM_BUFFER, ENCODE_BINDING, self.tables[o.name])
            if self._coded is not None:
                gl.glBindBufferBase(gl.GL_UNIFORM_BUFFER, DECODE_BINDING, self.tables["decode"])
            gl.glDrawArrays(gl.GL_TRIANGLES, 0, len(quads))
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, 0)

    def _read(self, index: int, attachment: int, dtype: str, channels: int) -> np.ndarray:
        gl = self._gl
        w, h = self.size
        gl_type, np_type = READ_TYPES[dtype]
        image = np.empty((h, w, channels) if channels > 1 else (h, w), np_type)
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, self.passes[index][1])
        gl.glReadBuffer(gl.GL_COLOR_ATTACHMENT0 + attachment)
        fmt = gl.GL_RGB if channels == 3 else gl.GL_RED
        gl.glReadPixels(0, 0, w, h, fmt, getattr(gl, gl_type), image.ctypes.data)
        return image

    def read(self) -> RenderedFrame:
        """Read back every output (and the mean luminance) of the last resolve."""
        images, luminance = {}, 0.0
        for i, o in enumerate(o for o, _, _ in self.passes):
            images[o.name] = self._read(i, 0, o.dtype, 3)
            if i == 0:
                luminance = float(np.mean(self._read(i, 1, "float32", 1), dtype=np.float64))
        self._gl.glBindFramebuffer(self._gl.GL_FRAMEBUFFER, 0)
        return RenderedFrame(images, luminance)
