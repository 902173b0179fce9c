"""A face's rig: muscles by standard name placed at landmarks, the jaw axis and its weights.

The same code rigs the built-in faces and a researcher's own mesh:

* **Landmarks.**  Primary landmarks (mouth corners, lip midpoints, eye centres, nose tip,
  chin, and where known condyles and incisor edges) come from the generator or from the
  user's landmarks file.  The muscles' bony attachments are derived from them by the rules of
  ``[rig_landmarks]``: ``name = { from = "landmark", offset = [lateral, up, forward] }`` in
  mm at the reference interpupillary distance (``rig.reference_ipd``), scaled with the face;
  ``lateral`` is mirrored for the ``_r`` side.  A rule marked ``estimate = true`` is used
  only where the landmark is missing (a user mesh without condyles, say).
* **Muscles.**  ``[muscles.NAME]`` tables give each muscle's type and constants: a linear
  muscle's ``attachment`` and ``insertion`` are landmark names (or points), its
  ``fall_start``/``fall_finish`` fractions of its length; a sphincter's ``center`` is a
  landmark and its ``semi_axes``, ``protrusion`` and ``depth`` are mm at the reference size.
  ``bilateral = true`` makes ``NAME_l`` and ``NAME_r``.
* **Jaw.**  A rotation about the line through both condyles; the skin's weights follow the
  rule of :func:`jaw_weights` (docs/muscle-model.md: 1 on the chin and lower lip, 0 above the upper
  lip, smooth in between).
"""

from __future__ import annotations

import numpy as np

from stimuli.face.head import smoothstep
from stimuli.face.params import Section
from stimuli.muscles import Jaw, LinearMuscle, MuscleModel, SphincterMuscle

MUSCLE_TYPES = ("linear", "sphincter")
SIDES = (("_l", 1.0), ("_r", -1.0))


def face_scale(landmarks: dict, reference_ipd: float) -> float:
    """The face's size relative to the reference: its interpupillary distance over it."""
    ipd = float(np.linalg.norm(np.asarray(landmarks["eye_centre_l"]) - landmarks["eye_centre_r"]))
    return ipd / reference_ipd


def derive_landmarks(landmarks: dict, rules: Section, scale: float) -> dict:
    """Add the landmarks of ``[rig_landmarks]`` (see module docstring); returns a new dict."""
    out = dict(landmarks)
    for name, rule in rules.items():
        src = rule.s("from")
        offset = rule.vec("offset", 3, -200, 200) * scale
        estimate = bool(rule.data.get("estimate", False))
        rule._used.add(rule.key("estimate"))
        bilateral = f"{src}_l" in out and f"{src}_r" in out
        if not bilateral and src not in out:
            raise rules.table.error(
                rule.key("from"),
                f"unknown landmark '{src}'; known: {', '.join(sorted(k for k in out if not k.endswith('_index')))}",
            )
        targets = (
            [(f"{name}{suf}", f"{src}{suf}", sgn) for suf, sgn in SIDES]
            if bilateral
            else [(name, src, 1.0)]
        )
        for dst, s, sgn in targets:
            if estimate and dst in out:
                continue
            out[dst] = np.asarray(out[s], dtype=np.float64) + offset * [sgn, 1.0, 1.0]
    return out


def jaw_weights(points: np.ndarray, lower: np.ndarray, landmarks: dict, j: Section) -> np.ndarray:
    """Jaw weight of each skin vertex (0..1).

    ``lower`` marks the vertices on the lower lip's side of the mouth slit.  Below the slit
    and within the mouth's width the weight reaches 1 within ``blend_mm``; beside the corners
    it rises over twice that, so the cheeks stretch; it fades out toward the back of the head
    (behind the condyles) and down the neck.
    """
    blend, corner = j.f("blend_mm", 1, 40), j.f("corner_mm", 1, 30)
    cl, cr = np.asarray(landmarks["mouth_corner_l"]), np.asarray(landmarks["mouth_corner_r"])
    hw = 0.5 * abs(cl[0] - cr[0])
    y_m = 0.5 * (landmarks["upper_lip_inner"][1] + landmarks["lower_lip_inner"][1])
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    inside = smoothstep(0.0, corner, hw - np.abs(x))
    y_eff = (y - y_m) - np.where(lower, blend * inside, 0.0)
    w = smoothstep(0.0, -blend, y_eff)
    z_c = 0.5 * (landmarks["condyle_l"][2] + landmarks["condyle_r"][2])
    w *= smoothstep(z_c + j.f("back_fade_start", -60, 60), z_c + j.f("back_fade_end", -40, 100), z)
    y_chin = landmarks["chin"][1]
    w *= smoothstep(
        y_chin - j.f("neck_fade_end", 0, 100), y_chin - j.f("neck_fade_start", -20, 80), y
    )
    return w


def _point(table_sec: Section, key: str, value, landmarks: dict, suffix: str) -> np.ndarray:
    if isinstance(value, str):
        name = value + suffix if value + suffix in landmarks else value
        if name not in landmarks:
            valid = sorted(k for k in landmarks if not k.endswith("_index"))
            raise table_sec.table.error(
                table_sec.key(key), f"unknown landmark '{value}{suffix}'; valid: {', '.join(valid)}"
            )
        return np.asarray(landmarks[name], dtype=np.float64)
    if isinstance(value, list) and len(value) == 3:
        return table_sec.vec(key, 3)
    raise table_sec.table.error(table_sec.key(key), "must be a landmark name or [x, y, z] in mm")


def build_muscles(sec: Section, landmarks: dict, scale: float) -> tuple[dict, dict]:
    """The muscles of ``[muscles]`` at the landmarks: (name -> muscle, name -> record)."""
    muscles, record = {}, {}
    for base, spec in sec.items():
        kind = spec.s("type", MUSCLE_TYPES)
        sides = SIDES if spec.data.get("bilateral", False) else (("", 1.0),)
        spec._used.add(spec.key("bilateral"))
        for suffix, _ in sides:
            name = base + suffix
            if kind == "linear":
                v1 = _point(spec, "attachment", spec.data.get("attachment"), landmarks, suffix)
                v2 = _point(spec, "insertion", spec.data.get("insertion"), landmarks, suffix)
                spec._used.update({spec.key("attachment"), spec.key("insertion")})
                length = float(np.linalg.norm(v2 - v1))
                if length < 1.0:
                    raise spec.table.error(
                        spec.key("insertion"), f"{name}: insertion within 1 mm of the attachment"
                    )
                params = {
                    "zone": spec.f("zone", 1.0, 89.0),
                    "fall_start": length * spec.f("fall_start", 0.05, 5),
                    "fall_finish": length * spec.f("fall_finish", 0.1, 6),
                    "spring": spec.f("spring", 0.0, 0.999),
                    "elasticity": spec.f("elasticity", 1.0, 50.0),
                }
                if params["fall_finish"] <= params["fall_start"]:
                    raise spec.table.error(
                        spec.key("fall_finish"), "must be larger than fall_start"
                    )
                muscles[name] = LinearMuscle(v1, v2, **params)
                record[name] = {
                    "type": kind,
                    "attachment": v1.round(4).tolist(),
                    "insertion": v2.round(4).tolist(),
                    **{k: round(v, 6) for k, v in params.items()},
                }
            else:
                centre = _point(spec, "center", spec.data.get("center"), landmarks, suffix)
                spec._used.add(spec.key("center"))
                axes = spec.vec("semi_axes", 2, 0.5, 200) * scale
                params = {
                    "tension": spec.f("tension", 0.0, 0.999),
                    "elasticity": spec.f("elasticity", 1.0, 50.0),
                    "protrusion": spec.f("protrusion", -30.0, 30.0) * scale,
                }
                depth = spec.f("depth", 1, 200) * scale
                muscles[name] = SphincterMuscle(centre, tuple(axes), depth=depth, **params)
                record[name] = {
                    "type": kind,
                    "center": centre.round(4).tolist(),
                    "semi_axes": axes.round(4).tolist(),
                    "depth": round(depth, 4),
                    **{k: round(v, 6) for k, v in params.items()},
                }
    return muscles, record


def build_rig(
    sec: Section, skin: np.ndarray, landmarks: dict, weights: dict, pivot, axis, scale: float
):
    """The skin's MuscleModel, a Jaw per other moving part, and a JSON-ready record."""
    muscles, record = build_muscles(sec, landmarks, scale)
    skin_model = MuscleModel(skin, muscles, jaw=Jaw(pivot, axis, weights["skin"]))
    jaws = {
        name: Jaw(pivot, axis, w) for name, w in weights.items() if name != "skin" and np.any(w > 0)
    }
    record["jaw"] = {"pivot": np.round(pivot, 4).tolist(), "axis": np.round(axis, 6).tolist()}
    return skin_model, jaws, record
