"""MakeHuman's macro parameters (sex, age, ancestry, muscle, weight, proportions) as the
weights of its ``macrodetails`` targets.

MakeHuman models a person as the base mesh plus a weighted sum of shape targets (Bastioni M.,
Re S., Misra S. (2008) Ideas and methods for modeling 3D human figures: the principal
algorithms used by MakeHuman and their implementation in a new approach to parametric
modeling.  Proceedings of COMPUTE 2008, Bangalore).  Each macro variable has anchor values
with a target set at each anchor, and a value between two anchors weights them linearly
(the "parts" of MPFB's ``targets/macrodetails/macro.json``, shipped in anny's package data):

* sex: female 0, male 1;
* age: baby 0, child 0.1875, young 0.5, old 1, on MakeHuman's age slider, which maps 1 year to
  0, 25 years to 0.5 and 90 years to 1, linearly on each side of 25;
* muscle and weight: min 0, average 0.5, max 1;
* proportions: uncommon 0, the base 0.5 (no target), ideal 1;
* ancestry: the african, asian and caucasian proportions, normalised to sum 1.

A target file combines one anchor of several variables (``african-female-young``,
``universal-male-old-averagemuscle-maxweight``, ``proportions/female-child-...-
idealproportions``), and its weight is the product of those anchors' weights: the
combinations are MPFB's ``racegenderage``, ``genderagemuscleweight`` and
``genderagemuscleweightproportions``.  Height, cup size and firmness move the body below the
cut head, so lipstim leaves them at their average (no target).  This module is lipstim's own
code, written from that description.
"""

from __future__ import annotations

import math

from visemes.errors import LipstimError

ANCESTRIES = ("african", "asian", "caucasian")

#: (anchor name or None for "no target", slider value) per variable, in order.
ANCHORS: dict[str, tuple[tuple[str | None, float], ...]] = {
    "gender": (("female", 0.0), ("male", 1.0)),
    "age": (("baby", 0.0), ("child", 0.1875), ("young", 0.5), ("old", 1.0)),
    "muscle": (("minmuscle", 0.0), ("averagemuscle", 0.5), ("maxmuscle", 1.0)),
    "weight": (("minweight", 0.0), ("averageweight", 0.5), ("maxweight", 1.0)),
    "proportions": (("uncommonproportions", 0.0), (None, 0.5), ("idealproportions", 1.0)),
}

MIN_AGE, MID_AGE, MAX_AGE = 1.0, 25.0, 90.0

MACRO_DIR = "anny/data/mpfb2/targets/macrodetails"


def age_slider(years: float) -> float:
    """MakeHuman's age slider (0..1) for an age in years (1..90): 1 -> 0, 25 -> 0.5, 90 -> 1,
    linear between."""
    if not (math.isfinite(years) and MIN_AGE <= years <= MAX_AGE):
        raise LipstimError(f"age {years!r} years is outside MakeHuman's {MIN_AGE:g} to {MAX_AGE:g}")
    if years < MID_AGE:
        return (years - MIN_AGE) / (2 * (MID_AGE - MIN_AGE))
    return 0.5 + (years - MID_AGE) / (2 * (MAX_AGE - MID_AGE))


def anchor_weights(variable: str, value: float) -> dict[str, float]:
    """The weights of ``variable``'s anchors at slider ``value`` (0..1): the two anchors that
    bracket it, linearly (e.g. age 0.34375 -> child 0.5, young 0.5); anchors without a target
    are left out."""
    if variable not in ANCHORS:
        raise LipstimError(f"unknown macro variable '{variable}'; valid: {', '.join(ANCHORS)}")
    if not (math.isfinite(value) and 0.0 <= value <= 1.0):
        raise LipstimError(f"{variable} {value!r} is outside 0..1")
    anchors = ANCHORS[variable]
    out: dict[str, float] = {}
    for (lo_name, lo), (hi_name, hi) in zip(anchors, anchors[1:], strict=False):
        if lo <= value <= hi:
            t = (value - lo) / (hi - lo)
            for name, w in ((lo_name, 1.0 - t), (hi_name, t)):
                if name is not None and w > 0.0:
                    out[name] = out.get(name, 0.0) + w
            break
    return out


def ancestry_weights(ancestry: dict[str, float]) -> dict[str, float]:
    """The ancestry proportions normalised to sum 1 (unknown names and negative or all-zero
    proportions are errors)."""
    unknown = sorted(set(ancestry) - set(ANCESTRIES))
    if unknown:
        raise LipstimError(f"unknown ancestry '{unknown[0]}'; valid: {', '.join(ANCESTRIES)}")
    if any(not (math.isfinite(v) and v >= 0.0) for v in ancestry.values()):
        raise LipstimError("ancestry proportions must be numbers >= 0")
    total = sum(ancestry.values())
    if total <= 0.0:
        raise LipstimError(f"ancestry proportions sum to 0; give at least one of {ANCESTRIES}")
    return {k: v / total for k in ANCESTRIES if (v := ancestry.get(k, 0.0)) > 0.0}


def macro_targets(
    sex: float,
    age_years: float,
    ancestry: dict[str, float],
    muscle: float = 0.5,
    weight: float = 0.5,
    proportions: float = 0.5,
) -> dict[str, float]:
    """``{target file (relative to the anny distribution): weight}`` of the macrodetails
    targets for these parameters, the zero weights left out.

    ``sex`` 0 (female) .. 1 (male); ``age_years`` 1..90; ``ancestry`` proportions of african,
    asian, caucasian (normalised); ``muscle``, ``weight`` and ``proportions`` 0..1, 0.5 the
    average.
    """
    g = anchor_weights("gender", sex)
    a = anchor_weights("age", age_slider(age_years))
    m, w = anchor_weights("muscle", muscle), anchor_weights("weight", weight)
    p = anchor_weights("proportions", proportions)
    r = ancestry_weights(ancestry)
    out: dict[str, float] = {}

    def add(path: str, value: float) -> None:
        if value > 0.0:
            out[path] = out.get(path, 0.0) + value

    for gn, gw in g.items():
        for an, aw in a.items():
            for rn, rw in r.items():
                add(f"{MACRO_DIR}/{rn}-{gn}-{an}.target.gz", rw * gw * aw)
            for mn, mw in m.items():
                for wn, ww in w.items():
                    stem = f"{gn}-{an}-{mn}-{wn}"
                    add(f"{MACRO_DIR}/universal-{stem}.target.gz", gw * aw * mw * ww)
                    if an == "baby":  # MPFB has no baby proportions
                        continue
                    for pn, pw in p.items():
                        add(
                            f"{MACRO_DIR}/proportions/{stem}-{pn}.target.gz", gw * aw * mw * ww * pw
                        )
    return dict(sorted(out.items()))
