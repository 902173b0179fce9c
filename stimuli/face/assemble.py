"""Putting a face together: geometry, landmarks, rig, contact, lids -> :class:`Face`.

A built-in face TOML goes through the generator (:func:`stimuli.face.builtin.build_head`);
a rig TOML (``[meta] kind = "lipstim-rig"``) through :mod:`stimuli.face.usermesh`; the
MakeHuman talker (``kind = "lipstim-makehuman"``) through :mod:`stimuli.face.human`.  All
share the rig (:mod:`stimuli.face.rig`) and the contact constraints
(:mod:`stimuli.face.finish`).  :func:`stimuli.face.loader.load_face` caches the result.
"""

from __future__ import annotations

from pathlib import Path

from stimuli.face.builtin import build_head
from stimuli.face.face import Face
from stimuli.face.finish import finish
from stimuli.face.human import MAKEHUMAN_KIND, build_human_face
from stimuli.face.params import Reader, load_face_table
from stimuli.face.talker import face_table_of, is_talker
from stimuli.face.usermesh import build_user_face

RIG_KIND = "lipstim-rig"


def assemble(name_or_path: str) -> Face:
    """A new :class:`Face` from a built-in face's name, a face, rig or talker TOML's path, or a
    talker spec (``talker:sex=0.2,age=34``, :mod:`stimuli.face.talker`)."""
    if is_talker(name_or_path):
        return build_human_face(face_table_of(name_or_path))
    ref = (
        Path(name_or_path)
        if ("/" in name_or_path or name_or_path.endswith(".toml"))
        else name_or_path
    )
    table = load_face_table(ref)
    kind = table.data.get("meta", {}).get("kind")
    if kind == MAKEHUMAN_KIND:
        return build_human_face(table)
    if kind == RIG_KIND:
        return build_user_face(table)
    reader = Reader(table)
    parts, landmarks, info = build_head(table, reader)
    return finish(reader, parts, landmarks, info, name_default=Path(str(name_or_path)).stem)
