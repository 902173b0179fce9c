"""lipstim's muscle model (Waters 1987): linear and sphincter muscles, jaw, lids, lip contact.

Public API::

    from stimuli.muscles import LinearMuscle, SphincterMuscle, Jaw, MuscleModel, MuscleError

Units: millimetres and degrees; right-handed, +y up, the face looks toward +z. Only numpy,
scipy and the standard library are used. See docs/muscle-model.md.
"""

from .contact import LipContact, falloff_spread
from .errors import MuscleError
from .eyes import Eyeball, Eyelid, Pupil
from .interpolants import RAMPS
from .jaw import Jaw
from .linear import METHODS, LinearMuscle
from .model import MODES, MuscleModel
from .sphincter import SphincterMuscle

__all__ = [
    "METHODS",
    "MODES",
    "RAMPS",
    "Eyeball",
    "Eyelid",
    "Jaw",
    "LipContact",
    "LinearMuscle",
    "MuscleError",
    "MuscleModel",
    "Pupil",
    "SphincterMuscle",
    "falloff_spread",
]
