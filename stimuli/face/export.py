"""Writing a face out: its skin as a mesh file (PLY, OBJ, GLB through trimesh) and its
landmarks as the TOML file ``lipstim rig`` reads, so a built-in face can stand in for a
researcher's own mesh (and a researcher can start from one)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stimuli.face.usermesh import OPTIONAL, REQUIRED
from visemes.errors import LipstimError

FORMATS = (".ply", ".obj", ".glb", ".stl", ".off")
# The landmarks a rig is made from (lipstim rig): required, then optional.
LANDMARK_KEYS = REQUIRED + OPTIONAL


def outer_skin(face) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices, faces, linear colours) of the skin without the lips' lining (which lipstim
    adds again when it rigs a mesh): the head with its mouth cut open between the lips."""
    skin = face.parts["skin"]
    rings = face.landmarks.get("lining_rings_index")
    n = len(skin.vertices) if rings is None else int(np.asarray(rings).min())
    keep = np.all(skin.faces < n, axis=1)
    return skin.vertices[:n], skin.faces[keep], skin.colours[:n]


def export_mesh(face, path: str | Path) -> Path:
    """Write the outer skin to ``path`` (format from its suffix), vertex colours included."""
    import trimesh

    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise LipstimError(f"{path}: unknown mesh format; use one of {', '.join(FORMATS)}")
    v, f, c = outer_skin(face)
    rgba = np.hstack(
        [np.clip(np.round(255 * np.clip(c, 0, 1) ** (1 / 2.2)), 0, 255), np.full((len(c), 1), 255)]
    )
    mesh = trimesh.Trimesh(v, f, vertex_colors=rgba.astype(np.uint8), process=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.partial{path.suffix}")
    mesh.export(str(tmp))
    tmp.replace(path)
    return path


def export_landmarks(face, path: str | Path) -> Path:
    """Write the face's landmarks (mm) as a landmarks file for ``lipstim rig``."""
    import tomli_w

    path = Path(path)
    doc = {
        "meta": {"units": "mm", "source": f"lipstim face {face.name}"},
        "landmarks": {
            k: [round(float(x), 5) for x in face.landmarks[k]]
            for k in LANDMARK_KEYS
            if k in face.landmarks
        },
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(tomli_w.dumps(doc).encode())
    return path
