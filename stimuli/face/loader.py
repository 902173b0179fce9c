"""The one place faces are loaded: :func:`load_face` and its cache.

A cached face is shared by every caller in the process, so it is frozen when it is built:
every numpy array it holds (vertices, triangles, colours, lip weights, landmarks, the muscle
model's and jaws' arrays) is made read-only, and writing into one raises ``ValueError``
instead of changing the face under another caller.  Posing never writes into a face: it
computes new vertex arrays from the rest ones.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from stimuli.face.assemble import assemble
from stimuli.face.face import DEFAULT_FACE, Face
from stimuli.face.params import load_face_table
from stimuli.face.talker import face_table_of, is_talker
from visemes.datafiles import DataTable


def load_face(name_or_path: str | Path = DEFAULT_FACE) -> Face:
    """Build a face: a built-in by name (default :data:`~stimuli.face.face.DEFAULT_FACE`), a
    face TOML by path, or a rig TOML by path.  The same name or path gives the same, frozen
    :class:`Face` object while it stays in the cache (six faces) and, for a path, while the
    file keeps its size and modification time (an edited face TOML or rig is built again):
    its arrays are read-only."""
    text = str(name_or_path)
    return _load(text, _stamp(text))


def face_data(name_or_path: str | Path = DEFAULT_FACE) -> DataTable:
    """The table a face is built from: a talker's (:func:`stimuli.face.talker.talker_table`,
    the human head's table with the talker's targets and colours), otherwise the face TOML
    with its ``extends`` chain merged.  A bad reference is a one-line LipstimError."""
    text = str(name_or_path)
    return face_table_of(text) if is_talker(text) else load_face_table(name_or_path)


def _stamp(name_or_path: str) -> tuple[int, int] | None:
    """A face file's (size, mtime in ns), None for a built-in name or a missing file (which
    :func:`assemble` reports)."""
    if "/" not in name_or_path and not name_or_path.endswith(".toml"):
        return None  # a shipped face or a talker spec: its text says everything
    try:
        st = Path(name_or_path).stat()
    except OSError:
        return None
    return st.st_size, st.st_mtime_ns


@lru_cache(maxsize=6)
def _load(name_or_path: str, stamp: tuple[int, int] | None) -> Face:
    face = assemble(name_or_path)
    freeze(face)
    return face


def freeze(obj, seen: set[int] | None = None) -> None:
    """Make every numpy array reachable from ``obj`` (through attributes, dicts, lists and
    tuples) read-only."""
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        obj.setflags(write=False)
    elif isinstance(obj, dict):
        for v in obj.values():
            freeze(v, seen)
    elif isinstance(obj, list | tuple | set | frozenset):
        for v in obj:
            freeze(v, seen)
    elif hasattr(obj, "__dict__") and not isinstance(obj, type):
        for v in vars(obj).values():
            freeze(v, seen)
    elif hasattr(obj, "__slots__"):
        for name in obj.__slots__:
            freeze(getattr(obj, name, None), seen)
