"""The one place faces are loaded: :func:`load_face` and its cache."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from stimuli.face.assemble import assemble
from stimuli.face.face import DEFAULT_FACE, Face


def load_face(name_or_path: str | Path = DEFAULT_FACE) -> Face:
    """Build a face: a built-in by name (default :data:`~stimuli.face.face.DEFAULT_FACE`), a
    face TOML by path, or a rig TOML by path.  The same name or path gives the same
    :class:`Face` object while it stays in the cache (six faces), so it must not be changed."""
    return _load(str(name_or_path))


@lru_cache(maxsize=6)
def _load(name_or_path: str) -> Face:
    return assemble(name_or_path)
