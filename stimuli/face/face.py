"""A rigged face: its parts, landmarks and muscle rig, posed from track values.

``load_face(name_or_path)`` builds the built-in parametric face from its TOML conformation
and rig (``stimuli/face/data``).  ``Face.pose(values)`` applies the Waters (1987) muscle model
to the skin and the jaw rotation to every part, and returns the deformed vertices.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from stimuli.face.builtin import build_head
from stimuli.face.mesh import Part
from stimuli.face.rig import build_rig
from stimuli.muscles import Jaw, MuscleModel
from visemes.datafiles import load_table
from visemes.errors import LipstimError

JAW_CHANNEL = "jaw_deg"


@dataclass
class Face:
    """A face ready to pose.

    Attributes
    ----------
    name, origin : str
        Its name and the TOML it was built from.
    parts : dict name -> Part (rest pose).
    landmarks : dict name -> ndarray (points in mm, or ``*_index`` skin vertex indices).
    skin_model : MuscleModel
        The muscles and jaw acting on the skin.
    jaws : dict part name -> Jaw, for the other parts (rigid or weighted).
    """

    name: str
    origin: str
    parts: dict[str, Part]
    landmarks: dict[str, np.ndarray]
    skin_model: MuscleModel
    jaws: dict[str, Jaw]
    rig: dict = field(default_factory=dict)

    @property
    def muscle_names(self) -> tuple[str, ...]:
        return self.skin_model.names

    def pose(self, values: Mapping[str, float]) -> dict[str, np.ndarray]:
        """Deformed vertices of every part for one frame of track values.

        Parameters
        ----------
        values : mapping channel -> value
            Muscle activations by standard name and ``jaw_deg`` (degrees, opening > 0).
            Channels this rig has no muscle for are ignored only if they are known standard
            channels at rest; an activation for a muscle the rig lacks is an error.

        Returns
        -------
        dict part name -> (N, 3) float64 mm.
        """
        jaw = float(values.get(JAW_CHANNEL, 0.0))
        acts = {k: float(v) for k, v in values.items() if k != JAW_CHANNEL}
        missing = [k for k, v in acts.items() if k not in self.muscle_names and v != 0.0]
        if missing:
            raise LipstimError(
                f"face '{self.name}' has no muscle {', '.join(missing)}; its rig has: "
                f"{', '.join(self.muscle_names)}"
            )
        acts = {k: v for k, v in acts.items() if k in self.muscle_names}
        out = {"skin": self.skin_model.deform(acts, jaw_deg=jaw)}
        for name, part in self.parts.items():
            if name == "skin":
                continue
            jaw_part = self.jaws.get(name)
            out[name] = part.vertices if jaw_part is None else jaw_part.rotate(part.vertices, jaw)
        return out

    def lip_aperture(self, skin: np.ndarray) -> float:
        """Inner-lip gap at the midline, mm (negative means the lips interpenetrate)."""
        up = skin[int(self.landmarks["upper_lip_inner_index"])]
        lo = skin[int(self.landmarks["lower_lip_inner_index"])]
        return float(up[1] - lo[1])

    def lip_width(self, skin: np.ndarray) -> float:
        """Corner-to-corner distance, mm."""
        left = skin[int(self.landmarks["mouth_corner_l_index"])]
        right = skin[int(self.landmarks["mouth_corner_r_index"])]
        return float(np.linalg.norm(left - right))


@lru_cache(maxsize=4)
def load_face(name_or_path: str | Path = "default") -> Face:
    """Build a face from its TOML (by name from ``stimuli/face/data`` or by path)."""
    table = load_table("stimuli.face", name_or_path)
    for section in ("mesh", "head", "eyes", "nose", "mouth", "chin", "jaw", "teeth", "colours"):
        table.section(section)
    try:
        parts, landmarks, info = build_head(table)
    except KeyError as exc:
        raise table.error(str(exc.args[0]), "missing from the face table") from None
    skin_model, jaws, rig = build_rig(table, parts, landmarks, info)
    name = str(table.data.get("meta", {}).get("name", Path(str(name_or_path)).stem))
    return Face(name, table.origin, parts, landmarks, skin_model, jaws, rig)
