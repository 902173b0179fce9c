"""What the renderer reads back per frame: :class:`Output` (an image in a stated encoding)
and :class:`RenderedFrame`; and the choice of working buffer those outputs imply (no OpenGL
here)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from visemes.errors import LipstimError

DTYPES = ("uint8", "uint16", "float16", "float32")
READ_TYPES = {
    "uint8": ("GL_UNSIGNED_BYTE", np.uint8),
    "uint16": ("GL_UNSIGNED_SHORT", np.uint16),
    "float16": ("GL_HALF_FLOAT", np.float16),
    "float32": ("GL_FLOAT", np.float32),
}


@dataclass(frozen=True)
class Output:
    """One image read back per frame.

    Attributes
    ----------
    name : key of the image in :meth:`FaceRenderer.render_frame`'s result.
    transfer : label of its encoding (``"bt709"``, ``"srgb"``, ``"linear"``), recorded.
    dtype : ``uint8``, ``uint16`` (encoded code values) or ``float16``/``float32`` (linear).
    table : ``(N,)`` float32 transfer table over ``L = (k / (N - 1))**2``, giving code values
        in [0, 1]; required for integer outputs, absent for linear ones.
    inverse : ``(256,)`` float32, 8-bit code -> linear light; required for ``uint8`` outputs.
    """

    name: str
    transfer: str
    dtype: str
    table: np.ndarray | None = None
    inverse: np.ndarray | None = None

    def __post_init__(self):
        if self.dtype not in DTYPES:
            raise LipstimError(f"output '{self.name}': dtype '{self.dtype}' not in {DTYPES}")
        if self.dtype.startswith("uint") and self.table is None:
            raise LipstimError(f"output '{self.name}': an integer output needs a transfer table")
        if self.dtype == "uint8" and self.inverse is None:
            raise LipstimError(f"output '{self.name}': an 8-bit output needs its inverse table")

    @property
    def encoded(self) -> bool:
        return self.table is not None


LINEAR_FLOAT = Output("linear", "linear", "float32")


@dataclass
class RenderedFrame:
    """One frame's images (by output name, ``(H, W, 3)``, row 0 at the top) and its mean
    relative luminance (BT.709 weights, linear light clipped to [0, 1])."""

    images: dict[str, np.ndarray]
    mean_luminance: float

    def copy(self) -> RenderedFrame:
        """The same frame with its own copies of the images."""
        return RenderedFrame({k: v.copy() for k, v in self.images.items()}, self.mean_luminance)


def working_buffer(outputs: tuple[Output, ...]) -> tuple[str, Output | None]:
    """The shading pass's buffer for ``outputs``: ``"rgba8 T-coded"`` (and the output whose
    transfer ``T`` it holds) when every output is 8-bit in one transfer function, else
    ``"rgba32f linear"`` if any output is float32, else ``"rgba16f linear"`` (and None)."""
    if all(o.dtype == "uint8" for o in outputs) and len({o.transfer for o in outputs}) == 1:
        return f"rgba8 {outputs[0].transfer}-coded", outputs[0]
    if any(o.dtype == "float32" for o in outputs):
        return "rgba32f linear", None
    return "rgba16f linear", None
