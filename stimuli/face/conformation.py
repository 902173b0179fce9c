"""Conformation: the anthropometric measures of a face, and the landmark plan derived from them.

The ``[conformation]`` table of a face TOML gives surface measures between landmarks in mm,
named after Farkas (1994, *Anthropometry of the Head and Face*; the adult norms
used here, approximate to +-10 %): head width eu-eu, face width zy-zy, mandible width go-go,
face height n-gn, nose height n-sn, nose width al-al, upper lip height sn-sto, mouth width
ch-ch, intercanthal en-en and biocular ex-ex widths, interpupillary distance, vermilion
heights.  Depth offsets (how far each midline landmark stands in front of the nasion) and the
conformation's shape knobs (brow ridge, cheekbones, chin, jaw length) are the face's own
estimates, not norms.

The plan fixes where the landmarks go before any surface is built ("place the
landmarks first"): +y up, the face looks toward +z, the origin midway between the eye centres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stimuli.face.params import Reader


@dataclass(frozen=True)
class Plan:
    """Landmark positions (mm) of one face; every other module builds around these."""

    # heights (y) of midline landmarks
    y_vertex: float
    y_glabella: float
    y_nasion: float
    y_pronasale: float
    y_subnasale: float
    y_stomion: float
    y_gnathion: float
    y_brow: float
    # depths (z) of midline landmarks
    z_glabella: float
    z_nasion: float
    z_pronasale: float
    z_subnasale: float
    z_stomion: float
    z_labrale_sup: float
    z_labrale_inf: float
    z_sublabiale: float
    z_pogonion: float
    z_cornea: float
    # widths (half widths, x)
    head_half_width: float
    head_length: float
    face_half_width: float
    mandible_half_width: float
    nose_half_width: float
    mouth_half_width: float
    eye_x: float  # half the interpupillary distance
    medial_canthus_x: float  # en, from the midline
    lateral_canthus_x: float  # ex, from the midline
    eye_radius: float
    upper_vermilion: float
    lower_vermilion: float
    # shape knobs (mm)
    brow_ridge: float
    cheekbone: float
    chin: float
    jaw_length: float
    neck_half_width: float
    neck_half_depth: float

    @property
    def eye_centre_z(self) -> float:
        return self.z_cornea - self.eye_radius

    def eye_centre(self, sign: float) -> np.ndarray:
        return np.array([sign * self.eye_x, 0.0, self.eye_centre_z])


def make_plan(reader: Reader) -> Plan:
    """The plan from ``[conformation]`` (Farkas measures) and ``[profile]`` (depths)."""
    c, p = reader["conformation"], reader["profile"]
    face_height = c.f("face_height", 60, 160)  # n-gn
    nose_height = c.f("nose_height", 25, 80)  # n-sn
    upper_lip = c.f("upper_lip_height", 10, 35)  # sn-sto
    y_n = p.f("nasion_above_pupils", 0, 25)
    y_sn = y_n - nose_height
    y_sto = y_sn - upper_lip
    y_gn = y_n - face_height
    if y_sto - y_gn < 20:
        raise reader.table.error(
            "conformation.face_height", "leaves under 20 mm from the stomion to the chin"
        )
    z_n = p.f("nasion_z", 40, 160)
    ipd = c.f("interpupillary", 40, 80)
    en = c.f("intercanthal_width", 20, 45)
    ex = c.f("biocular_width", 60, 110)
    if not en < ipd < ex:
        raise reader.table.error(
            "conformation.interpupillary",
            f"{ipd:g} must lie between intercanthal_width ({en:g}) and biocular_width ({ex:g})",
        )
    radius = c.f("eyeball_diameter", 16, 30) / 2
    return Plan(
        y_vertex=y_gn + c.f("head_height", 150, 280),
        y_glabella=y_n + p.f("glabella_above_nasion", 0, 25),
        y_nasion=y_n,
        y_pronasale=y_sn + p.f("pronasale_above_subnasale", 0, 20),
        y_subnasale=y_sn,
        y_stomion=y_sto,
        y_gnathion=y_gn,
        y_brow=p.f("brow_above_pupils", 5, 35),
        z_glabella=z_n + p.f("glabella", -10, 20),
        z_nasion=z_n,
        z_pronasale=z_n + p.f("subnasale", -20, 30) + c.f("nose_protrusion", 5, 40),
        z_subnasale=z_n + p.f("subnasale", -20, 30),
        z_stomion=z_n + p.f("stomion", -25, 30),
        z_labrale_sup=z_n + p.f("labrale_superius", -20, 30),
        z_labrale_inf=z_n + p.f("labrale_inferius", -25, 30),
        z_sublabiale=z_n + p.f("sublabiale", -40, 20),
        z_pogonion=z_n + p.f("pogonion", -40, 25),
        z_cornea=z_n - p.f("cornea_behind_nasion", 0, 25),
        head_half_width=c.f("head_width", 100, 200) / 2,
        head_length=c.f("head_length", 130, 240),
        face_half_width=c.f("face_width", 80, 180) / 2,
        mandible_half_width=c.f("mandible_width", 50, 150) / 2,
        nose_half_width=c.f("nose_width", 15, 60) / 2,
        mouth_half_width=c.f("mouth_width", 25, 80) / 2,
        eye_x=ipd / 2,
        medial_canthus_x=en / 2,
        lateral_canthus_x=ex / 2,
        eye_radius=radius,
        upper_vermilion=c.f("upper_vermilion", 3, 16),
        lower_vermilion=c.f("lower_vermilion", 3, 18),
        brow_ridge=c.f("brow_ridge", 0, 12),
        cheekbone=c.f("cheekbone", 0, 12),
        chin=c.f("chin", -5, 15),
        jaw_length=c.f("jaw_length", 40, 130),
        neck_half_width=c.f("neck_width", 60, 160) / 2,
        neck_half_depth=c.f("neck_depth", 60, 160) / 2,
    )
