"""Putting a face together: geometry, landmarks, rig, contact, lids -> :class:`Face`.

A built-in face TOML goes through the generator (:func:`stimuli.face.builtin.build_head`);
a rig TOML (``[meta] kind = "lipstim-rig"``) through :mod:`stimuli.face.usermesh`; the
MakeHuman talker (``kind = "lipstim-makehuman"``) through :mod:`stimuli.face.human`.  All
share the rig (:mod:`stimuli.face.rig`) and the contact constraints.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stimuli.face.contact import ContactParams, FaceContact, ToothArch
from stimuli.face.params import Reader, check_unused, load_face_table
from stimuli.face.rig import build_rig, derive_landmarks, face_scale

RIG_KIND = "lipstim-rig"
MAKEHUMAN_KIND = "lipstim-makehuman"  # stimuli/face/human.py


def assemble(name_or_path: str):
    from stimuli.face.builtin import build_head
    from stimuli.face.face import Face

    ref = (
        Path(name_or_path)
        if ("/" in name_or_path or name_or_path.endswith(".toml"))
        else name_or_path
    )
    table = load_face_table(ref)
    kind = table.data.get("meta", {}).get("kind")
    if kind == MAKEHUMAN_KIND:
        from stimuli.face.human import build_human_face

        return build_human_face(table)
    if kind == RIG_KIND:
        from stimuli.face.usermesh import build_user_face

        return build_user_face(table)
    reader = Reader(table)
    parts, landmarks, info = build_head(table, reader)
    return finish(Face, reader, parts, landmarks, info, name_default=Path(str(name_or_path)).stem)


def finish(face_cls, reader: Reader, parts: dict, landmarks: dict, info: dict, name_default: str):
    """Rig, contact and lids on generated or loaded geometry; checks the table's keys."""
    table = reader.table
    scale = face_scale(landmarks, reader["rig"].f("reference_ipd", 40, 90))
    reader["rig"].f("eye_depth", -200, 200)
    landmarks = derive_landmarks(landmarks, reader["rig_landmarks"], scale)
    skin_model, jaws, record = build_rig(
        reader["muscles"],
        parts["skin"].vertices,
        landmarks,
        info["jaw_weights"],
        info["jaw_pivot"],
        info["jaw_axis"],
        scale,
    )
    contact_params = ContactParams.from_table(table)
    reader.used.add("contact")
    reader.used.update(f"contact.{k}" for k in table.data.get("contact", {}))
    arches = {k: ToothArch(**v) for k, v in info["teeth_arches"].items()}
    contact = FaceContact(parts["skin"].vertices, landmarks, arches, jaws, contact_params)
    record["contact"] = {k: getattr(contact_params, k) for k in contact_params.__dataclass_fields__}
    eyes = info["eyes"]
    record["lids"] = {
        side: {
            "pivot": np.round(eyes.centres[side], 4).tolist(),
            "axis": [1.0, 0.0, 0.0],
            "close_deg": round(eyes.close_deg[side], 3),
            "raise_deg": round(eyes.raise_deg, 3),
        }
        for side in eyes.centres
    }
    record["scale"] = round(scale, 6)
    check_unused(reader)
    name = str(table.data.get("meta", {}).get("name", name_default))
    return face_cls(
        name=name,
        origin=table.origin,
        parts=parts,
        landmarks=landmarks,
        skin_model=skin_model,
        jaws=jaws,
        rig=record,
        contact=contact,
        tongue=info["tongue"],
        eyes=eyes,
        cavity=info["cavity"],
        lining_last=info["lining"].rings[-1],
    )
