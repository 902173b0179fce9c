"""A rigged face: its parts, landmarks and muscle rig, posed from track values.

``load_face(name_or_path)`` builds the built-in parametric face from its TOML conformation
and rig (``stimuli/face/data``).  ``Face.pose(values)`` applies the Waters (1987) muscle model
to the skin and the jaw rotation to every part, then the lip contact constraints (lips vs lips
with the ``lip_closure`` channel, lips vs teeth), and returns the deformed vertices.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from stimuli.face.builtin import build_head
from stimuli.face.contact import CLOSURE_CHANNEL, ContactParams, FaceContact, ToothArch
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
    contact : FaceContact or None
        The lip-lip (with closure) and lip-teeth constraints applied after the muscles and
        the jaw (:mod:`stimuli.face.contact`); None poses without them.
    """

    name: str
    origin: str
    parts: dict[str, Part]
    landmarks: dict[str, np.ndarray]
    skin_model: MuscleModel
    jaws: dict[str, Jaw]
    rig: dict = field(default_factory=dict)
    contact: FaceContact | None = None

    @property
    def muscle_names(self) -> tuple[str, ...]:
        return self.skin_model.names

    def pose(self, values: Mapping[str, float]) -> dict[str, np.ndarray]:
        """Deformed vertices of every part for one frame of track values.

        The muscle model and the jaw deform the skin; then the contact constraints
        (:mod:`stimuli.face.contact`) keep the lips from passing through each other or through
        the teeth and apply ``lip_closure``.

        Parameters
        ----------
        values : mapping channel -> value
            Muscle activations by standard name, ``jaw_deg`` (degrees, opening > 0) and the
            optional ``lip_closure`` in [0, 1] (absent = 0; 1 closes the inner lips to
            touching whatever the jaw and the lip shape, mostly by raising the lower lip).
            Channels this rig has no muscle for are ignored only if they are known standard
            channels at rest; an activation for a muscle the rig lacks is an error.

        Returns
        -------
        dict part name -> (N, 3) float64 mm.
        """
        jaw = float(values.get(JAW_CHANNEL, 0.0))
        closure = float(values.get(CLOSURE_CHANNEL, 0.0))
        if not -1e-9 <= closure <= 1.0 + 1e-9:  # NaN fails too
            raise LipstimError(
                f"face '{self.name}': {CLOSURE_CHANNEL} = {closure!r}; allowed: 0 to 1"
            )
        closure = min(max(closure, 0.0), 1.0)
        channels = (JAW_CHANNEL, CLOSURE_CHANNEL)
        acts = {k: float(v) for k, v in values.items() if k not in channels}
        missing = [k for k, v in acts.items() if k not in self.muscle_names and v != 0.0]
        if missing:
            raise LipstimError(
                f"face '{self.name}' has no muscle {', '.join(missing)}; its rig has: "
                f"{', '.join(self.muscle_names)}"
            )
        acts = {k: v for k, v in acts.items() if k in self.muscle_names}
        skin = self.skin_model.deform(acts, jaw_deg=jaw)
        if self.contact is not None:
            skin = self.contact.apply(skin, closure, jaw)
        out = {"skin": skin}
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
    for section in (
        "mesh",
        "head",
        "eyes",
        "nose",
        "mouth",
        "chin",
        "jaw",
        "teeth",
        "colours",
        "contact",
    ):
        table.section(section)
    contact_params = ContactParams.from_table(table)
    try:
        parts, landmarks, info = build_head(table)
    except KeyError as exc:
        raise table.error(str(exc.args[0]), "missing from the face table") from None
    skin_model, jaws, rig = build_rig(table, parts, landmarks, info)
    arches = {k: ToothArch(**v) for k, v in info["teeth_arches"].items()}
    contact = FaceContact(parts["skin"].vertices, landmarks, arches, jaws, contact_params)
    rig["contact"] = {k: getattr(contact_params, k) for k in contact_params.__dataclass_fields__}
    name = str(table.data.get("meta", {}).get("name", Path(str(name_or_path)).stem))
    return Face(name, table.origin, parts, landmarks, skin_model, jaws, rig, contact)
