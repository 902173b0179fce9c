"""Writing a rig TOML for a researcher's own mesh: its landmarks normalised into lipstim's
face frame, every derived landmark, and a recipe face's tables (:mod:`stimuli.face.usermesh`
reads the result back as a :class:`~stimuli.face.face.Face`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stimuli.face.loader import load_face
from stimuli.face.params import Reader, load_face_table
from stimuli.face.rig import derive_landmarks, face_scale
from stimuli.face.usermesh import (
    RECIPE_TABLES,
    UNITS,
    apply,
    face_frame,
    find_opening,
    load_mesh,
    read_landmarks,
)


def _toml_value(v):
    if isinstance(v, np.ndarray):
        return (
            [round(float(x), 5) for x in v.ravel()]
            if v.ndim == 1
            else [[round(float(x), 6) for x in row] for row in v]
        )
    if isinstance(v, dict):
        return {k: _toml_value(x) for k, x in v.items()}
    return v


def make_rig(
    mesh_path: str | Path, landmarks_path: str | Path, out_path: str | Path, recipe: str = "default"
) -> dict:
    """Write a rig TOML for a mesh from its landmarks file (:mod:`stimuli.face.usermesh`)."""
    import tomli_w

    mesh_path, out_path = Path(mesh_path), Path(out_path)
    vertices, faces, _ = load_mesh(mesh_path)
    points, units = read_landmarks(landmarks_path)
    base = load_face_table(recipe)
    eye_depth = float(base.data["rig"].get("eye_depth", 66.0))
    transform = face_frame(points, UNITS[units], load_face(recipe).landmarks)
    lm = {k: apply(transform, v)[0] for k, v in points.items()}
    reader = Reader(base)
    scale = face_scale(lm, reader["rig"].f("reference_ipd", 40, 90))
    lm = derive_landmarks(lm, reader["rig_landmarks"], scale)
    verts = apply(transform, vertices)
    find_opening(verts, faces, lm)  # fails early, with advice, if there is no mouth opening
    try:
        mesh_ref = str(mesh_path.resolve().relative_to(out_path.resolve().parent))
    except ValueError:
        mesh_ref = str(mesh_path.resolve())
    doc = {
        "meta": {
            "kind": "lipstim-rig",
            "name": mesh_path.stem,
            "description": f"{mesh_path.name}, rigged by lipstim rig from {Path(landmarks_path).name} (recipe: {recipe})",
        },
        "mesh": {
            "path": mesh_ref,
            "units": units,
            "scale_to_mm": UNITS[units],
            "transform": _toml_value(transform),
            "eye_depth": eye_depth,
        },
        "landmarks": {
            k: _toml_value(np.asarray(v)) for k, v in sorted(lm.items()) if not k.endswith("_index")
        },
    }
    for key in RECIPE_TABLES:
        doc[key] = base.data[key]
    # The user's face has no painted brows or generated conformation: eyes need the canthi.
    ipd = float(np.linalg.norm(lm["eye_centre_l"] - lm["eye_centre_r"]))
    conf = base.data["conformation"]
    doc["eyes"] = dict(doc["eyes"])
    doc["eyes"]["radius"] = conf["eyeball_diameter"] / 2
    doc["eyes"]["medial_canthus_u"] = round(
        (conf["intercanthal_width"] - conf["interpupillary"]) / 2 * ipd / conf["interpupillary"], 4
    )
    doc["eyes"]["lateral_canthus_u"] = round(
        (conf["biocular_width"] - conf["interpupillary"]) / 2 * ipd / conf["interpupillary"], 4
    )
    out_path.parent.mkdir(parents=True, exist_ok=True)
    tmp = out_path.with_name(f".{out_path.name}.partial")
    tmp.write_bytes(tomli_w.dumps(doc).encode())
    tmp.replace(out_path)
    return doc
