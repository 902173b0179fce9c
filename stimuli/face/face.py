"""A rigged face: its parts, landmarks and muscle rig, posed from track values.

:func:`stimuli.face.loader.load_face` builds one: a built-in face from its TOML
(``stimuli/face/data``, or a face TOML by path) or a researcher's mesh from its rig file
(:mod:`stimuli.face.usermesh`).  ``Face.pose(values)`` applies, per frame:

1. the Waters (1987) muscle model and the jaw rotation to the skin;
2. the contact constraints (:mod:`stimuli.face.contact`): lips vs lips with ``lip_closure``,
   the lower lip to the upper incisors with ``labiodental``, lips vs teeth;
3. the jaw to the lower teeth, the oral cavity (whose front follows the lips' lining) and the
   tongue, which first takes its own channels (:mod:`stimuli.face.tongue`);
4. the eyelids (``eyelid_close_l/_r``, ``levator_palpebrae_l/_r``): the ``eyelids`` part
   (:mod:`stimuli.face.eyes`), or, on a mesh with lids of its own, the skin's upper lids and
   the lashes on them (:mod:`stimuli.face.skinlids`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from stimuli.face.contact import (
    CLOSURE_CHANNEL,
    LABIODENTAL_CHANNEL,
    ContactParams,
    FaceContact,
    ToothArch,
)
from stimuli.face.mesh import Part
from stimuli.face.tongue import CHANNELS as TONGUE_CHANNELS
from stimuli.muscles import Jaw, MuscleModel
from stimuli.muscles.hinge import rotate_about_axis
from visemes.errors import LipstimError

#: The face every command uses unless told otherwise: the MakeHuman talker
#: (``stimuli/face/data/human.toml``).  The generated faces keep their names
#: (``default``, ``adult_female``, ``adult_male``, ``child``).
DEFAULT_FACE = "human"
JAW_CHANNEL = "jaw_deg"
LID_CLOSE = ("eyelid_close_l", "eyelid_close_r")
LID_RAISE = ("levator_palpebrae_l", "levator_palpebrae_r")
#: Channels that are not skin muscles; each is 0..1 except the jaw (degrees).
FRACTION_CHANNELS = (CLOSURE_CHANNEL, LABIODENTAL_CHANNEL, *TONGUE_CHANNELS, *LID_CLOSE, *LID_RAISE)
PART_NAMES = ("skin", "eyes", "eyelids", "mouth", "teeth_upper", "teeth_lower", "tongue", "ears")


@dataclass
class Face:
    """A face ready to pose.

    Attributes
    ----------
    name, origin : str
        Its name and the TOML (face or rig) it was built from.
    parts : dict name -> Part (rest pose).
    landmarks : dict name -> ndarray (points in mm, or ``*_index`` skin vertex indices).
    skin_model : MuscleModel
        The muscles and jaw acting on the skin.
    jaws : dict part name -> Jaw, for the other parts that move with the jaw.
    rig : dict, a JSON-ready record of the rig (muscles, jaw, contact, lids).
    contact : FaceContact or None
        The lip constraints applied after the muscles and the jaw; None poses without them.
    tongue, eyes, cavity : the tongue model, eyelid hinges, and the cavity's follow data.
    lid_rig : :class:`stimuli.face.skinlids.LidRig` or None
        Lids made of the skin itself (and the lashes on them), for a mesh that has its own
        (the MakeHuman head); None where the lids are the ``eyelids`` part.
    followers : dict part name -> (parents (N, k) int64, weights (N, k) float64)
        Parts carried by the skin (brow hairs, a haircut): each vertex moves by the weighted
        sum of its skin parents' displacements.
    """

    name: str
    origin: str
    parts: dict[str, Part]
    landmarks: dict[str, np.ndarray]
    skin_model: MuscleModel
    jaws: dict[str, Jaw]
    rig: dict = field(default_factory=dict)
    contact: FaceContact | None = None
    tongue: object = None
    eyes: object = None
    cavity: object = None
    lining_last: np.ndarray | None = None
    measures: dict = field(default_factory=dict)
    lid_rig: object = None
    followers: dict = field(default_factory=dict)

    @property
    def muscle_names(self) -> tuple[str, ...]:
        return self.skin_model.names

    @property
    def channels(self) -> tuple[str, ...]:
        """Every channel this face takes: its muscles, ``jaw_deg`` and the fraction channels."""
        return (JAW_CHANNEL, *self.muscle_names, *FRACTION_CHANNELS)

    def pose(self, values: Mapping[str, float]) -> dict[str, np.ndarray]:
        """Deformed vertices of every part for one frame of track values.

        Parameters
        ----------
        values : mapping channel -> value
            Muscle activations by standard name, ``jaw_deg`` (degrees, opening > 0) and the
            fraction channels (0..1, absent = 0): ``lip_closure`` (1 closes the inner lips to
            touching whatever the jaw and the lip shape), ``labiodental`` (1 brings the lower
            lip to the upper incisors), ``tongue_tip_raise``, ``tongue_tip_protrude``,
            ``tongue_body_height``, ``tongue_body_back``, ``eyelid_close_l/_r`` and
            ``levator_palpebrae_l/_r``.  An activation for a muscle the rig lacks is an error.

        Returns
        -------
        dict part name -> (N, 3) float64 mm.
        """
        jaw = float(values.get(JAW_CHANNEL, 0.0))
        frac = {}
        for name in FRACTION_CHANNELS:
            v = float(values.get(name, 0.0))
            if not -1e-9 <= v <= 1.0 + 1e-9:  # NaN fails too
                raise LipstimError(f"face '{self.name}': {name} = {v!r}; allowed: 0 to 1")
            frac[name] = min(max(v, 0.0), 1.0)
        skip = (JAW_CHANNEL, *FRACTION_CHANNELS)
        acts = {k: float(v) for k, v in values.items() if k not in skip}
        missing = [k for k, v in acts.items() if k not in self.muscle_names and v != 0.0]
        if missing:
            raise LipstimError(
                f"face '{self.name}' has no muscle {', '.join(missing)}; its rig has: "
                f"{', '.join(self.muscle_names)}"
            )
        acts = {k: v for k, v in acts.items() if k in self.muscle_names}
        skin = self.skin_model.deform(acts, jaw_deg=jaw)
        if self.contact is not None:
            skin = self.contact.apply(skin, frac[CLOSURE_CHANNEL], jaw, frac[LABIODENTAL_CHANNEL])
        close = {"l": frac["eyelid_close_l"], "r": frac["eyelid_close_r"]}
        lift = {"l": frac["levator_palpebrae_l"], "r": frac["levator_palpebrae_r"]}
        attached = {}
        if self.lid_rig is not None:
            skin = self.lid_rig.pose_skin(skin, close, lift)
            attached = self.lid_rig.attached
        out = {"skin": skin}
        for name, part in self.parts.items():
            if name in ("skin", "mouth", "tongue", "eyelids"):
                continue
            if name in attached:
                out[name] = self.lid_rig.pose_part(name, part.vertices, close, lift)
                continue
            if name in self.followers:
                idx, w = self.followers[name]
                moved = skin[idx] - self.parts["skin"].vertices[idx]  # (N, k, 3)
                out[name] = part.vertices + np.einsum("nk,nkd->nd", w, moved)
                continue
            jaw_part = self.jaws.get(name)
            out[name] = part.vertices if jaw_part is None else jaw_part.rotate(part.vertices, jaw)
        if "mouth" in self.parts:
            out["mouth"] = self._cavity(skin, jaw)
        if "tongue" in self.parts:
            out["tongue"] = self.tongue.pose({**frac, JAW_CHANNEL: jaw}, self.jaws.get("tongue"))
        if "eyelids" in self.parts:
            out["eyelids"] = self.eyes.lid_positions(close, lift)
        return out

    def _cavity(self, skin: np.ndarray, jaw: float) -> np.ndarray:
        """The cavity: its own jaw rotation, plus its front ring's follow of the lining."""
        cav, rest = self.cavity, self.parts["mouth"].vertices
        j = self.jaws.get("mouth")
        theta = np.radians(jaw)
        if j is None or theta == 0.0:
            turned, front_rest = rest.copy(), self.skin_model.rest[self.lining_last]
        else:
            turned = rotate_about_axis(rest, j.pivot, j.axis, theta * j.weights)
            w_front = j.weights[cav.front]
            front_rest = rotate_about_axis(
                self.skin_model.rest[self.lining_last], j.pivot, j.axis, theta * w_front
            )
        residual = skin[self.lining_last] - front_rest
        return turned + cav.follow[:, None] * residual[cav.ring_of]

    # --- measurements (landmark based; see docs/faces.md) -------------------------------------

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


__all__ = ["DEFAULT_FACE", "Face", "PART_NAMES", "ContactParams", "ToothArch"]
