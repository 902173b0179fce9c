"""Colours of the MakeHuman talker: skin from MPFB's masks, and the haircut's streaks.

* **Skin** (:func:`paint_skin`): the recipe's ``[colours]`` skin, varied by a smooth seeded
  field (a sum of plane waves with incommensurate directions and wavelengths, so nothing
  tiles), moved toward the eyelid and ear colours by MPFB's eyelids and ears masks, and toward
  the lip colour by the lips mask (all three painted in hm08's UV space, CC0).  Colours are
  linear-light RGB, per vertex.
* **Hair** (:func:`hair_colours`): the hair colour with fine streaks around the crown.
"""

from __future__ import annotations

import numpy as np

from stimuli.face.makehuman import asset, obj
from stimuli.face.params import Reader

MASKS = ("lips", "eyelids", "ears")


def sample_masks(mesh: obj.ObjMesh, quads: np.ndarray, quad_uvs: np.ndarray, n: int) -> dict:
    """Each MPFB mask averaged over the UV corners of each vertex: name -> (n,) in [0, 1]."""
    from PIL import Image

    out = {}
    uv = mesh.uvs[quad_uvs.ravel()]
    for name in MASKS:
        path = asset.asset_path(f"anny/data/mpfb2/textures/mpfb_{name}.jpg")
        with Image.open(path) as im:
            img = np.asarray(im.convert("L"), dtype=np.float64) / 255.0
        h, w = img.shape
        x = np.clip(uv[:, 0] * (w - 1), 0, w - 1)
        y = np.clip((1.0 - uv[:, 1]) * (h - 1), 0, h - 1)
        x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
        x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
        fx, fy = x - x0, y - y0
        val = (
            img[y0, x0] * (1 - fx) * (1 - fy)
            + img[y0, x1] * fx * (1 - fy)
            + img[y1, x0] * (1 - fx) * fy
            + img[y1, x1] * fx * fy
        )
        acc, cnt = np.zeros(n), np.zeros(n)
        np.add.at(acc, quads.ravel(), val)
        np.add.at(cnt, quads.ravel(), 1.0)
        out[name] = acc / np.maximum(cnt, 1.0)
    return out


def _variation(points: np.ndarray, scale_mm: float, seed: int) -> np.ndarray:
    """A smooth, seeded field in [-1, 1] over 3-D points: a sum of random plane waves (no
    tiling: incommensurate directions and wavelengths between 1 and 3 times ``scale_mm``)."""
    rng = np.random.default_rng(seed)
    k = rng.normal(size=(24, 3))
    k /= np.linalg.norm(k, axis=1, keepdims=True)
    k *= 2 * np.pi / (scale_mm * rng.uniform(1.0, 3.0, size=(24, 1)))
    phase = rng.uniform(0, 2 * np.pi, size=24)
    field = np.cos(points @ k.T + phase).sum(axis=1) / np.sqrt(12.0)
    return np.tanh(field)


def paint_skin(reader: Reader, masks: dict, skin: np.ndarray):
    c = reader["colours"]
    p = reader["makehuman"].sub("paint")
    base = np.broadcast_to(c.vec("skin", 3, 0, 1), skin.shape).copy()
    vary = _variation(skin, p.f("variation_scale_mm", 1, 100), int(p.f("seed", 0, 2**31)))
    base *= 1.0 + p.f("variation", 0, 0.3) * vary[:, None]
    for name, key in (("eyelids", "eyelid"), ("ears", "ears")):
        w = masks[name][:, None] * p.f(f"{name}_amount", 0, 1)
        base += (c.vec(key, 3, 0, 1) - base) * w
    lips = lip_weights(reader, masks)
    return base + (c.vec("lips", 3, 0, 1) - base) * lips[:, None]


def lip_weights(reader: Reader, masks: dict) -> np.ndarray:
    """(N,) in [0, 1]: how much each vertex is red lip (MPFB's lips mask ^ gamma)."""
    p = reader["makehuman"].sub("paint")
    return np.clip(masks["lips"], 0.0, 1.0) ** p.f("lips_mask_gamma", 0.1, 5)


def hair_colours(points: np.ndarray, eye_mid: np.ndarray, colour: np.ndarray, streaks: float):
    """(V, 3) linear RGB of the haircut: ``colour`` times ``1 + streaks * f`` where ``f`` in
    [-1, 1] varies fast around the vertical axis through the head (strands run from the crown
    down) and slowly along it, with a seeded phase field so no stripe is regular."""
    rng = np.random.default_rng(5)
    rel = points - eye_mid - np.array([0.0, 30.0, -90.0])
    around = np.arctan2(rel[:, 0], rel[:, 2])
    height = rel[:, 1]
    f = np.zeros(len(points))
    for k, amp in ((47, 0.5), (83, 0.3), (131, 0.2)):
        phase = rng.uniform(0, 2 * np.pi) + 0.9 * np.sin(height / rng.uniform(9, 17))
        f += amp * np.cos(k * around + phase)
    return np.clip(colour[None, :] * (1.0 + streaks * f[:, None]), 0.0, 1.0)
