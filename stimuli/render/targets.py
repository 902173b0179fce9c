"""OpenGL render targets for the renderer: renderbuffers, textures and framebuffers.

Every function takes the ``OpenGL.GL`` module (the caller's current context)."""

from __future__ import annotations

from visemes.errors import LipstimError


def renderbuffer(gl, fmt, samples: int, w: int, h: int) -> int:
    """A renderbuffer of ``fmt``, multisampled when ``samples`` > 0."""
    rb = gl.glGenRenderbuffers(1)
    gl.glBindRenderbuffer(gl.GL_RENDERBUFFER, rb)
    if samples:
        gl.glRenderbufferStorageMultisample(gl.GL_RENDERBUFFER, samples, fmt, w, h)
    else:
        gl.glRenderbufferStorage(gl.GL_RENDERBUFFER, fmt, w, h)
    return rb


def colour_texture(gl, fmt, samples: int, w: int, h: int) -> tuple[int, int]:
    """``(target, name)`` of a texture to draw into and read with ``texelFetch``: 2D
    multisample when ``samples`` > 0, else 2D with nearest filtering and one level."""
    tex = gl.glGenTextures(1)
    if samples:
        target = gl.GL_TEXTURE_2D_MULTISAMPLE
        gl.glBindTexture(target, tex)
        gl.glTexImage2DMultisample(target, samples, fmt, w, h, gl.GL_TRUE)
        return target, tex
    gl.glBindTexture(gl.GL_TEXTURE_2D, tex)
    gl.glTexParameteri(gl.GL_TEXTURE_2D, gl.GL_TEXTURE_MIN_FILTER, gl.GL_NEAREST)
    gl.glTexParameteri(gl.GL_TEXTURE_2D, gl.GL_TEXTURE_MAG_FILTER, gl.GL_NEAREST)
    gl.glTexParameteri(gl.GL_TEXTURE_2D, gl.GL_TEXTURE_MAX_LEVEL, 0)
    gl.glTexImage2D(gl.GL_TEXTURE_2D, 0, fmt, w, h, 0, gl.GL_RGBA, gl.GL_FLOAT, None)
    return gl.GL_TEXTURE_2D, tex


def framebuffer(gl, colours: list[tuple[str, int | None, int]], depth: int | None = None,
                backend: str = "") -> int:  # fmt: skip
    """A complete framebuffer with ``(kind, target, name)`` colour attachments (kind ``rb``
    for a renderbuffer, else a texture of ``target``) and an optional depth renderbuffer."""
    fbo = gl.glGenFramebuffers(1)
    gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, fbo)
    for i, (kind, target, name) in enumerate(colours):
        point = gl.GL_COLOR_ATTACHMENT0 + i
        if kind == "rb":
            gl.glFramebufferRenderbuffer(gl.GL_FRAMEBUFFER, point, gl.GL_RENDERBUFFER, name)
        else:
            gl.glFramebufferTexture2D(gl.GL_FRAMEBUFFER, point, target, name, 0)
    if depth is not None:
        gl.glFramebufferRenderbuffer(
            gl.GL_FRAMEBUFFER, gl.GL_DEPTH_ATTACHMENT, gl.GL_RENDERBUFFER, depth
        )
    gl.glDrawBuffers(len(colours), [gl.GL_COLOR_ATTACHMENT0 + i for i in range(len(colours))])
    status = gl.glCheckFramebufferStatus(gl.GL_FRAMEBUFFER)
    if status != gl.GL_FRAMEBUFFER_COMPLETE:
        raise LipstimError(
            f"OpenGL framebuffer incomplete (status 0x{int(status):x}) on {backend}; "
            "run lipstim doctor"
        )
    return fbo
