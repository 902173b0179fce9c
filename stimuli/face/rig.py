"""Build a face's muscle rig from its TOML: standard muscle names placed at landmarks."""

from __future__ import annotations

import numpy as np

from stimuli.face.mesh import Part
from stimuli.muscles import Jaw, LinearMuscle, MuscleModel, SphincterMuscle
from visemes.datafiles import DataTable

MUSCLE_TYPES = ("linear", "sphincter")


def _landmark(table: DataTable, landmarks: dict, key: str, name: str) -> np.ndarray:
    if name not in landmarks:
        valid = sorted(k for k in landmarks if not k.endswith("_index"))
        raise table.error(key, f"unknown landmark '{name}'; valid: {', '.join(valid)}")
    return np.asarray(landmarks[name], dtype=np.float64)


def build_rig(
    table: DataTable, parts: dict[str, Part], landmarks: dict, info: dict
) -> tuple[MuscleModel, dict[str, Jaw], dict]:
    """The skin's MuscleModel, a Jaw per other part, and a JSON-ready record of the rig.

    Linear muscles give ``attachment`` and ``insertion`` as landmark names (bilateral muscles
    get ``_l``/``_r`` appended); ``fall_start`` and ``fall_finish`` are fractions of the
    muscle's length.  Sphincters give ``center`` as a landmark and ``semi_axes`` in mm.
    """
    muscles = {}
    record = {}
    for base, spec in table.section("muscles").items():
        where = f"muscles.{base}"
        kind = spec.get("type")
        if kind not in MUSCLE_TYPES:
            raise table.error(f"{where}.type", f"{kind!r} is not one of {', '.join(MUSCLE_TYPES)}")
        if kind == "linear":
            sides = ("_l", "_r") if spec.get("bilateral", False) else ("",)
            for side in sides:
                v1 = _landmark(table, landmarks, f"{where}.attachment", spec["attachment"] + side)
                v2 = _landmark(table, landmarks, f"{where}.insertion", spec["insertion"] + side)
                length = float(np.linalg.norm(v2 - v1))
                params = {
                    "zone": table.number(spec, "zone", where, lo=1.0, hi=89.0),
                    "fall_start": length * table.number(spec, "fall_start", where, lo=0.05, hi=5),
                    "fall_finish": length * table.number(spec, "fall_finish", where, lo=0.1, hi=6),
                    "spring": table.number(spec, "spring", where, lo=0.0, hi=0.999),
                    "elasticity": table.number(spec, "elasticity", where, lo=1.0, hi=50.0),
                }
                muscles[base + side] = LinearMuscle(v1, v2, **params)
                record[base + side] = {
                    "type": kind,
                    "attachment": v1.round(4).tolist(),
                    "insertion": v2.round(4).tolist(),
                    **{k: round(v, 6) for k, v in params.items()},
                }
        else:
            centre = _landmark(table, landmarks, f"{where}.center", spec["center"])
            axes_mm = spec.get("semi_axes")
            if not (isinstance(axes_mm, list) and len(axes_mm) == 2):
                raise table.error(f"{where}.semi_axes", "must be [Lx, Ly] in mm")
            params = {
                "tension": table.number(spec, "tension", where, lo=0.0, hi=0.999),
                "elasticity": table.number(spec, "elasticity", where, lo=1.0, hi=50.0),
                "protrusion": table.number(spec, "protrusion", where, lo=0.0, hi=30.0),
            }
            muscles[base] = SphincterMuscle(centre, tuple(float(v) for v in axes_mm), **params)
            record[base] = {
                "type": kind,
                "center": centre.round(4).tolist(),
                "semi_axes": [float(v) for v in axes_mm],
                **params,
            }
    pivot, axis, weights = info["jaw_pivot"], info["jaw_axis"], info["jaw_weights"]
    skin_model = MuscleModel(parts["skin"].vertices, muscles, jaw=Jaw(pivot, axis, weights["skin"]))
    jaws = {
        name: Jaw(pivot, axis, w) for name, w in weights.items() if name != "skin" and np.any(w > 0)
    }
    record["jaw"] = {"pivot": np.round(pivot, 4).tolist(), "axis": axis.tolist()}
    return skin_model, jaws, record
