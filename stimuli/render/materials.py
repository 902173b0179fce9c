"""Per-part Blinn-Phong materials, resolved to per-vertex attributes (no OpenGL here).

Defaults by kind of part are in ``stimuli/render/data/materials.toml``; a face's own
``[materials.PART]`` table may override ``specular`` and ``shininess`` (optional keys).  The
lips are part of the skin mesh, and the lips material is blended in by each vertex's lip
weight: the face's own (``Part.lips``, which the generated faces paint), else one inferred
from its colour (how far it lies from the face's ``skin`` colour toward its ``lips`` colour).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from visemes.datafiles import load_table

LIPS = "lips"


@dataclass(frozen=True)
class Material:
    """Blinn-Phong terms: ``specular`` reflectance (0..1), ``shininess`` exponent (>= 1), and
    whether the part is shaded per pixel (small sharp highlights) or per vertex."""

    specular: float
    shininess: float
    per_pixel: bool = False

    def as_dict(self) -> dict:
        return {"specular": self.specular, "shininess": self.shininess,
                "shading": "per pixel" if self.per_pixel else "per vertex"}  # fmt: skip


def load_materials(presets: str | Path = "materials") -> dict[str, Material]:
    """The material defaults by kind (``default``, ``skin``, ``lips``, ``eyes`` ...)."""
    table = load_table("stimuli.render", presets)
    out = {}
    for kind, spec in table.data.items():
        if not isinstance(spec, Mapping):
            raise table.error(kind, "must be a table with specular and shininess")
        per_pixel = spec.get("per_pixel", False)
        if not isinstance(per_pixel, bool):
            raise table.error(f"{kind}.per_pixel", f"must be true or false, got {per_pixel!r}")
        out[kind] = Material(
            table.number(spec, "specular", kind, lo=0.0, hi=1.0),
            table.number(spec, "shininess", kind, lo=1.0, hi=10000.0),
            per_pixel,
        )
    if "default" not in out:
        raise table.error("default", "missing; every material file needs a [default] table")
    return out


def _override(base: Material, spec: Mapping | None) -> Material:
    if not spec:
        return base
    spec_value = spec.get("specular", base.specular)
    shininess = spec.get("shininess", base.shininess)
    return Material(float(spec_value), max(1.0, float(shininess)), base.per_pixel)


def material_for(part_name: str, part_spec: Mapping | None, defaults: Mapping) -> Material:
    """A part's material: its exact kind, else the kind before the first ``_``, else default;
    then the face's optional ``specular``/``shininess`` for that part."""
    kind = part_name if part_name in defaults else part_name.split("_")[0]
    return _override(defaults.get(kind, defaults["default"]), part_spec)


def lip_weights(colours: np.ndarray, skin_rgb, lips_rgb, tolerance: float = 0.15) -> np.ndarray:
    """``(N,)`` weights in [0, 1]: where each colour lies on the line from ``skin_rgb`` to
    ``lips_rgb``.  Colours farther from that line than ``tolerance`` (a fraction of the
    skin-to-lips distance: brows, say) get 0."""
    skin, lips = np.asarray(skin_rgb, dtype=np.float64), np.asarray(lips_rgb, dtype=np.float64)
    axis = lips - skin
    length2 = float(axis @ axis)
    if length2 == 0.0:
        return np.zeros(len(colours))
    rel = np.asarray(colours, dtype=np.float64) - skin
    w = rel @ axis / length2
    off_line = np.linalg.norm(rel - w[:, None] * axis, axis=1) > tolerance * np.sqrt(length2)
    return np.where(off_line, 0.0, np.clip(w, 0.0, 1.0))


def vertex_materials(
    parts: Mapping, face_table: Mapping | None = None, presets: str | Path = "materials"
) -> tuple[dict[str, np.ndarray], set[str], dict]:
    """Per-vertex ``(N, 2)`` float32 ``[specular, shininess]`` for each part, the names of
    the parts shaded per pixel, and a record of the materials used (for the sidecar).

    ``face_table`` is the face's TOML data (its ``colours`` and optional ``materials.lips``);
    without it there is no separate lips material.
    """
    defaults = load_materials(presets)
    face_materials = (face_table or {}).get("materials", {})
    colours = (face_table or {}).get("colours", {})
    out, record, per_pixel = {}, {}, set()
    for name, part in parts.items():
        mat = material_for(name, getattr(part, "material", None), defaults)
        if mat.per_pixel:
            per_pixel.add(name)
        attrs = np.empty((len(part.vertices), 2), dtype=np.float64)
        attrs[:] = (mat.specular, mat.shininess)
        record[name] = mat.as_dict()
        own = getattr(part, "lips", None)
        inferred = name == "skin" and "skin" in colours and LIPS in colours
        if own is not None or inferred:
            lips = _override(defaults.get(LIPS, mat), face_materials.get(LIPS))
            if own is not None:
                w, how = (
                    np.clip(np.asarray(own, dtype=np.float64), 0.0, 1.0),
                    "the face's lip weights",
                )
            else:
                w = lip_weights(part.colours, colours["skin"], colours[LIPS])
                how = "skin-to-lips colour weight"
            w = w[:, None]
            attrs = attrs * (1.0 - w) + np.array([lips.specular, lips.shininess]) * w
            record[LIPS] = {
                **lips.as_dict(),
                "blended_by": how,
                "vertices_with_weight_over_half": int((w > 0.5).sum()),
            }
        out[name] = attrs.astype(np.float32)
    return out, per_pixel, record
