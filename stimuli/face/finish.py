"""Finishing a face: rig, contact and lids on generated or loaded geometry -> :class:`Face`.

Shared by every kind of face (:mod:`stimuli.face.assemble` for the generated faces,
:mod:`stimuli.face.usermesh` for a rig and the MakeHuman talker).
"""

from __future__ import annotations

import numpy as np

from stimuli.face.contact import ContactParams, FaceContact, ToothArch
from stimuli.face.face import Face
from stimuli.face.params import Reader, check_unused
from stimuli.face.rig import build_rig, derive_landmarks, face_scale


def finish(reader: Reader, parts: dict, landmarks: dict, info: dict, name_default: str) -> Face:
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
    return Face(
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
