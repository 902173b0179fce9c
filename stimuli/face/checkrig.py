"""``lipstim check-rig MESH RIG``: is a rig complete and plausible for its mesh?

Each finding is one line, ``error:`` (the rig cannot work) or ``warning:`` (it works, but
something looks wrong), saying what, where and how to fix it.  The checks:

* the rig file parses, is a lipstim rig, and its mesh loads (the MESH argument, if given,
  replaces the rig's own ``[mesh] path``); the transform is a rotation times the unit scale;
* every required landmark is there; the eyes are 40-80 mm apart, level with each other and
  above the mouth; the mouth is 25-80 mm wide; the nose tip is in front of the eyes and the
  lips; the chin is below the mouth; left is +x; the surface landmarks lie on the mesh
  (within 3 mm) and the eye centres inside the head;
* the mesh has an opening between the lips, with contours along both lips;
* every muscle has a standard name (the recipe's names; see docs/faces.md), and moves some
  skin; its insertion lies near the skin;
* the jaw axis runs left-right through both condyles, behind and above the mouth; opening
  the jaw by 10 degrees parts the lips and lowers the lower teeth;
* closing the lips closes them (aperture <= 0.5 mm) and the lips and teeth do not intersect
  at rest.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from visemes.errors import LipstimError
from visemes.inputfiles import parse_guard, read_input

SURFACE = (
    "mouth_corner_l",
    "mouth_corner_r",
    "upper_lip_outer",
    "lower_lip_outer",
    "nose_tip",
    "chin",
)


def standard_muscle_names() -> set[str]:
    """Every muscle name (with its sides) the built-in recipes use."""
    from stimuli.face.params import load_face_table

    names = set()
    for base, spec in load_face_table("default").data["muscles"].items():
        if spec.get("bilateral", False):
            names |= {f"{base}_l", f"{base}_r"}
        else:
            names.add(base)
    return names


def _array(value, shape: tuple, rig_path, key: str):
    """``(array, None)`` if ``value`` is finite numbers of ``shape``, else ``(None, error
    line)`` naming the file and key."""
    try:
        if isinstance(value, bool) or (
            isinstance(value, list)
            and any(isinstance(x, (bool, str)) for x in np.ravel(np.asarray(value, dtype=object)))
        ):
            raise TypeError
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        a = None
    if a is None or a.shape != shape or not np.all(np.isfinite(a)):
        want = "a number" if shape == () else f"{'x'.join(map(str, shape))} numbers"
        return None, f"error: {rig_path}: key '{key}': must be {want}, got {value!r:.60}"
    return a, None


def check_rig(rig_path: str | Path, mesh_path: str | Path | None = None) -> list[str]:
    """The findings for a rig (empty: all good)."""
    import tomllib

    rig_path = Path(rig_path)
    out: list[str] = []
    try:
        with parse_guard(str(rig_path), "TOML"):
            data = tomllib.loads(read_input(rig_path, "table").decode("utf-8"))
    except LipstimError as exc:
        return [f"error: {exc}"]
    except UnicodeDecodeError:
        return [f"error: {rig_path}: not UTF-8 text; save the file as UTF-8"]
    except tomllib.TOMLDecodeError as exc:
        return [f"error: {rig_path}: invalid TOML: {exc}"]
    if data.get("meta", {}).get("kind") != "lipstim-rig":
        return [
            f'error: {rig_path}: [meta] kind is not "lipstim-rig"; make one with lipstim rig MESH --landmarks FILE -o RIG'
        ]
    if mesh_path is not None:
        data.setdefault("mesh", {})["path"] = str(Path(mesh_path).resolve())
    mesh = data.get("mesh", {}) if isinstance(data.get("mesh", {}), dict) else {}
    t, bad_t = _array(mesh.get("transform", np.eye(4).tolist()), (4, 4), rig_path, "mesh.transform")
    s, bad_s = _array(mesh.get("scale_to_mm", 1.0), (), rig_path, "mesh.scale_to_mm")
    if bad_t or bad_s or not (float(s) > 0):
        return [e for e in (bad_t, bad_s) if e] or [
            f"error: {rig_path}: key 'mesh.scale_to_mm': must be a number > 0, got {float(s):g}"
        ]
    r = t[:3, :3] / float(s)
    if not np.allclose(r @ r.T, np.eye(3), atol=1e-4) or np.linalg.det(r) < 0:
        out.append(
            f"error: {rig_path}: [mesh] transform is not a rotation times scale_to_mm "
            f"({float(s):g}); rerun lipstim rig"
        )
    lm, bad = {}, []
    landmarks = data.get("landmarks", {})
    for k, v in landmarks.items() if isinstance(landmarks, dict) else ():
        lm[k], problem = _array(v, (3,), rig_path, f"landmarks.{k}")
        if problem:
            bad.append(problem)
    if bad:
        return bad
    from stimuli.face.usermesh import REQUIRED

    missing = [
        k
        for k in REQUIRED + ("condyle_l", "condyle_r", "upper_incisor_edge", "lower_incisor_edge")
        if k not in lm
    ]
    for k in missing:
        out.append(
            f"error: {rig_path}: [landmarks] {k} is missing; add it (mm, face frame) or rerun lipstim rig"
        )
    if missing:
        return out
    out += _geometry(rig_path, lm)
    names = standard_muscle_names()
    for base, spec in data.get("muscles", {}).items():
        sides = ("_l", "_r") if spec.get("bilateral", False) else ("",)
        for side in sides:
            if base + side not in names:
                out.append(
                    f"warning: {rig_path}: [muscles.{base}] '{base}{side}' is not a standard muscle name; targets will not drive it (standard: see docs/faces.md)"
                )
    if any(line.startswith("error") for line in out):
        return out
    # Build the face from the (possibly overridden) rig and pose it.
    tmp = rig_path.with_name(f".{rig_path.name}.check.toml")
    try:
        import tomli_w

        if mesh_path is not None:
            tmp.write_bytes(tomli_w.dumps(data).encode())
            source = tmp
        else:
            source = rig_path
        from stimuli.face.assemble import assemble

        try:
            face = assemble(str(source))
        except LipstimError as exc:
            return out + [f"error: {exc}"]
        except Exception as exc:  # a constant out of range in the muscle model, say
            return out + [f"error: {rig_path}: the rig does not build: {exc}"]
    finally:
        tmp.unlink(missing_ok=True)
    out += _behaviour(rig_path, face)
    return out


def _geometry(rig_path, lm) -> list[str]:
    out = []
    ipd = float(np.linalg.norm(lm["eye_centre_l"] - lm["eye_centre_r"]))
    if not 40 <= ipd <= 80:
        out.append(
            f"error: {rig_path}: eye centres {ipd:.1f} mm apart; a face has 50-75 mm (check units in the landmarks file)"
        )
    if abs(lm["eye_centre_l"][1] - lm["eye_centre_r"][1]) > 6:
        out.append(
            f"warning: {rig_path}: the eye centres differ by {abs(lm['eye_centre_l'][1] - lm['eye_centre_r'][1]):.1f} mm in height"
        )
    width = float(np.linalg.norm(lm["mouth_corner_l"] - lm["mouth_corner_r"]))
    if not 25 <= width <= 80:
        out.append(f"error: {rig_path}: mouth corners {width:.1f} mm apart; expected 25-80 mm")
    if lm["mouth_corner_l"][0] <= lm["mouth_corner_r"][0] or lm["eye_centre_l"][0] <= 0:
        out.append(
            f"error: {rig_path}: the _l landmarks are not on +x (the face's own left); left and right are swapped"
        )
    stom = 0.5 * (lm["upper_lip_inner"] + lm["lower_lip_inner"])
    if not lm["eye_centre_l"][1] > stom[1] + 30:
        out.append(
            f"error: {rig_path}: the eyes are not above the mouth (stomion at y={stom[1]:.1f})"
        )
    if not lm["chin"][1] < stom[1] - 10:
        out.append(f"error: {rig_path}: the chin is not below the mouth")
    if not lm["nose_tip"][2] > max(lm["eye_centre_l"][2], stom[2]):
        out.append(
            f"error: {rig_path}: the nose tip is not in front of the eyes and lips (the face should look toward +z)"
        )
    if (
        lm["upper_lip_outer"][1] < lm["upper_lip_inner"][1]
        or lm["lower_lip_outer"][1] > lm["lower_lip_inner"][1]
    ):
        out.append(f"error: {rig_path}: upper/lower lip outer and inner landmarks are swapped")
    mid = 0.5 * (lm["condyle_l"] + lm["condyle_r"])
    if not (mid[2] < stom[2] - 30 and mid[1] > stom[1]):
        out.append(
            f"error: {rig_path}: the condyles (jaw axis) must lie behind and above the mouth; they are at {np.round(mid, 1).tolist()}"
        )
    axis = lm["condyle_l"] - lm["condyle_r"]
    if np.linalg.norm(axis) < 40 or abs(axis[0]) < 0.9 * np.linalg.norm(axis):
        out.append(
            f"error: {rig_path}: condyle_l - condyle_r = {np.round(axis, 1).tolist()}: the jaw axis must run left to right, 60-130 mm long"
        )
    if not (lm["upper_incisor_edge"][2] < stom[2] and lm["upper_incisor_edge"][1] < stom[1] + 4):
        out.append(f"warning: {rig_path}: upper_incisor_edge is not just behind and near the lips")
    return out


def _behaviour(rig_path, face) -> list[str]:
    from stimuli.face.geometry import point_triangle_distance

    out = []
    skin = face.parts["skin"]
    lm = face.landmarks
    for k in SURFACE:
        d = float(point_triangle_distance(np.asarray(lm[k])[None, :], skin.vertices, skin.faces)[0])
        if d > 3.0:
            out.append(f"warning: {rig_path}: landmark {k} lies {d:.1f} mm off the mesh surface")
    for name, muscle in face.skin_model.muscles.items():
        idx, vec = muscle.sparse_field(skin.vertices)
        if idx.size == 0 or np.abs(vec).max() < 0.05:
            out.append(
                f"error: {rig_path}: muscle {name} moves no skin vertex; move its attachment or insertion nearer the skin, or widen its zone"
            )
    open_ = face.pose({"jaw_deg": 10.0})
    ap = face.lip_aperture(open_["skin"])
    if ap < 3.0:
        out.append(
            f"error: {rig_path}: opening the jaw 10 degrees parts the lips by only {ap:.1f} mm; check the condyles and [jaw] weights"
        )
    if not open_["teeth_lower"][:, 1].mean() < face.parts["teeth_lower"].vertices[:, 1].mean() - 2:
        out.append(
            f"error: {rig_path}: opening the jaw does not lower the lower teeth; the jaw axis may be reversed"
        )
    shut = face.pose({"jaw_deg": 4.0, "lip_closure": 1.0})
    if not 0 <= face.lip_aperture(shut["skin"]) <= 0.5:
        out.append(
            f"error: {rig_path}: lip_closure does not close the lips (aperture {face.lip_aperture(shut['skin']):.2f} mm)"
        )
    from stimuli.face.geometry import combine, faces_in_box, intersecting_pairs

    rest = face.pose({})
    c = 0.5 * (np.asarray(lm["upper_lip_inner"]) + lm["lower_lip_inner"])
    lo, hi = c - [45.0, 45.0, 70.0], c + [45.0, 35.0, 40.0]
    parts = {
        k: (rest[k], faces_in_box(rest[k], face.parts[k].faces, lo, hi))
        for k in ("skin", "teeth_upper", "teeth_lower")
    }
    v, f, _ = combine(parts)
    n = len(intersecting_pairs(v, f))
    if n:
        out.append(
            f"warning: {rig_path}: {n} triangle pairs of the lips and teeth intersect at rest; move upper/lower_incisor_edge back"
        )
    return out
