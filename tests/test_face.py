"""The built-in face: deterministic geometry, a real mouth opening, rigid lower teeth."""

from __future__ import annotations

import numpy as np
import pytest

from stimuli.face.builtin import build_head
from visemes.datafiles import load_table
from visemes.errors import LipstimError


def test_generation_is_deterministic():
    table = load_table("stimuli.face", "default")
    a, _, _ = build_head(table)
    b, _, _ = build_head(table)
    for name in a:
        assert np.array_equal(a[name].vertices, b[name].vertices), name
        assert np.array_equal(a[name].faces, b[name].faces), name


def test_mesh_is_valid(face):
    skin = face.parts["skin"]
    assert 10_000 <= len(skin.vertices) <= 30_000
    for part in face.parts.values():
        assert part.faces.min() >= 0 and part.faces.max() < len(part.vertices), part.name
        assert np.all(np.isfinite(part.vertices))
        assert part.colours.shape == part.vertices.shape


def test_lips_closed_at_rest_and_jaw_opens_them(face):
    rest = face.parts["skin"].vertices
    assert face.lip_aperture(rest) == 0.0
    apertures = [face.lip_aperture(face.pose({"jaw_deg": a})["skin"]) for a in (0, 5, 10, 14, 20)]
    assert apertures[0] == 0.0
    assert all(b > a for a, b in zip(apertures, apertures[1:], strict=False))  # monotonic
    assert apertures[3] >= 8.0  # /a/'s 14 deg opens by at least 8 mm


def test_lower_teeth_ride_the_jaw_rigidly_and_upper_teeth_stay(face):
    rest = face.parts["teeth_lower"].vertices
    posed = face.pose({"jaw_deg": 20.0})
    moved = posed["teeth_lower"]
    # Rigid: all pairwise distances kept.
    i, j = np.arange(0, len(rest), 7), np.arange(3, len(rest), 7)[: len(np.arange(0, len(rest), 7))]
    n = min(len(i), len(j))
    d0 = np.linalg.norm(rest[i[:n]] - rest[j[:n]], axis=1)
    d1 = np.linalg.norm(moved[i[:n]] - moved[j[:n]], axis=1)
    assert np.allclose(d0, d1, atol=1e-9)
    # Hand-computed: a rotation by 20 deg about the condyle axis (x through the pivot).
    pivot = 0.5 * (face.landmarks["condyle_l"] + face.landmarks["condyle_r"])
    a = np.radians(20.0)
    rel = rest[0] - pivot
    expect = pivot + [
        rel[0],
        rel[1] * np.cos(a) - rel[2] * np.sin(a),
        rel[1] * np.sin(a) + rel[2] * np.cos(a),
    ]
    assert np.allclose(moved[0], expect, atol=1e-9)
    assert np.array_equal(posed["teeth_upper"], face.parts["teeth_upper"].vertices)


def test_muscles_change_lip_width(face):
    rest_w = face.lip_width(face.parts["skin"].vertices)
    spread = face.lip_width(face.pose({"risorius_l": 0.7, "risorius_r": 0.7})["skin"])
    rounded = face.lip_width(face.pose({"orbicularis_oris": 1.0})["skin"])
    assert spread > rest_w * 1.05
    assert rounded < rest_w * 0.97


def test_unknown_muscle_is_an_error(face):
    with pytest.raises(LipstimError, match="has no muscle buccinator_l; its rig has: "):
        face.pose({"buccinator_l": 0.5})
