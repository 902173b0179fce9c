"""Render presets as data: framing, materials, lights; and the exposure solver (no OpenGL)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stimuli.designs.video.luminance import solve_exposure
from stimuli.render.materials import lip_weights, load_materials, vertex_materials
from stimuli.render.scene import frame_camera, load_background, load_lighting, load_view
from visemes.datafiles import load_table
from visemes.errors import LipstimError


def _ndc(camera, points, aspect):
    p = np.c_[points, np.ones(len(points))] @ (camera.projection(aspect) @ camera.view_matrix()).T
    return p[:, :2] / p[:, 3:4]


@pytest.mark.parametrize("name", ["front", "three-quarter", "profile", "mouth"])
def test_views_frame_their_region_tightly_from_the_rest_pose(face, name):
    from stimuli.render.scene import region_points

    view = load_view(name)
    for aspect in (4 / 3, 16 / 9):
        camera = frame_camera(view, face.parts, face.landmarks, aspect)
        ndc = _ndc(camera, region_points(view, face.parts, face.landmarks), aspect)
        reach = np.max(np.abs(ndc), axis=0)
        # Every point within `fill` of the half-height/width, and the tightest axis at it.
        assert np.all(reach <= view.fill + 1e-6)
        assert max(reach) == pytest.approx(view.fill, abs=1e-3)
        assert camera == frame_camera(view, face.parts, face.landmarks, aspect)  # repeatable
    # Everything is inside the clipping planes.
    everything = np.vstack([p.vertices for p in face.parts.values()])
    dist = np.linalg.norm(everything - np.asarray(camera.eye), axis=1)
    assert camera.znear < dist.min() and dist.max() < camera.zfar


def test_framing_ignores_the_pose(face):
    # Framing is measured on the rest pose: the parts passed are the rest parts, whatever the
    # stimulus then does (a set of stimuli is framed identically).
    a = frame_camera(load_view("mouth"), face.parts, face.landmarks, 4 / 3)
    face.pose({"jaw_deg": 20.0})
    assert a == frame_camera(load_view("mouth"), face.parts, face.landmarks, 4 / 3)


def test_preset_errors_name_the_file_and_key(tmp_path):
    bad = tmp_path / "views.toml"
    bad.write_text("[views.x]\nyfov_deg = 300\n")
    with pytest.raises(LipstimError, match=r"views\.toml: key 'views\.x\.yfov_deg': 300"):
        load_view("x", bad)
    with pytest.raises(LipstimError, match="unknown view 'top'.*valid: front, three-quarter"):
        load_view("top")
    with pytest.raises(LipstimError, match="unknown lighting preset 'moody'.*valid: studio, flat"):
        load_lighting("moody")
    with pytest.raises(LipstimError, match="unknown background 'red'"):
        load_background("red")
    bad.write_text('[views.x]\nyfov_deg = 20\nregion = ["nose_tip", "navel"]\n')
    with pytest.raises(LipstimError, match="unknown landmark 'navel'; valid: .*, chin, .*nose_tip"):
        from stimuli.face.loader import load_face

        f = load_face()
        frame_camera(load_view("x", bad), f.parts, f.landmarks, 1.0)


def test_lights_are_unit_directions_with_linear_radiance():
    studio = load_lighting("studio")
    assert [li.name for li in studio.lights] == ["key", "fill"]
    for li in studio.lights:
        assert np.linalg.norm(li.direction) == pytest.approx(1.0)
    key = studio.lights[0]
    assert key.radiance == pytest.approx((1.0, 0.97, 0.92))  # colour x intensity 1.0
    assert load_background("grey18") == (0.18, 0.18, 0.18)


def test_lip_weights_follow_the_skin_to_lips_colour_line():
    skin, lips, brows = (
        np.array([0.42, 0.22, 0.15]),
        np.array([0.45, 0.10, 0.10]),
        np.array([0.04, 0.025, 0.02]),
    )
    colours = np.array([skin, lips, 0.5 * (skin + lips), 0.7 * skin + 0.3 * brows])
    w = lip_weights(colours, skin, lips)
    assert w == pytest.approx([0.0, 1.0, 0.5, 0.0])  # the brow blend is off the line


def test_face_materials_defaults_and_overrides(face):
    table = dict(load_table("stimuli.face", "default").data)
    attrs, per_pixel, record = vertex_materials(face.parts, table)
    defaults = load_materials()
    assert per_pixel == {"eyes", "teeth_upper", "teeth_lower"}
    skin = attrs["skin"]
    # Lip vertices carry the lips material, the rest the skin material.
    lipsy = np.isclose(skin[:, 1], defaults["lips"].shininess)
    plain = np.isclose(skin[:, 1], defaults["skin"].shininess)
    assert lipsy.sum() > 200 and plain.sum() > 0.8 * len(skin)
    assert record["teeth_upper"]["shininess"] == defaults["teeth"].shininess
    # A face's [materials.PART] may override specular and shininess (optional keys).
    table["materials"] = {**table["materials"], "lips": {"specular": 0.2, "shininess": 5.0}}
    attrs, _, record = vertex_materials(face.parts, table)
    assert record["lips"]["specular"] == 0.2 and np.isclose(attrs["skin"][:, 1], 5.0).sum() > 200


def test_exposure_solver_reaches_a_clipping_target():
    # Luminance proportional to exposure, clipping at 0.5 for a third of the image.
    def measure(e):
        return (2 / 3) * 0.1 * e + (1 / 3) * min(1.0, 0.4 * e)

    eq = solve_exposure(measure, 0.5)
    assert abs(measure(eq.exposure) - 0.5) <= 0.5e-3
    assert len(eq.steps) >= 2 and eq.as_dict()["achieved"] == pytest.approx(0.5, abs=1e-3)
    with pytest.raises(LipstimError, match="not reached"):
        solve_exposure(lambda e: min(0.3, 0.1 * e), 0.5)
    with pytest.raises(LipstimError, match="between 0 and 1"):
        solve_exposure(lambda e: 0.1 * e, 1.5)
    assert math.isclose(solve_exposure(lambda e: 0.2 * e, 0.1).exposure, 0.5)
