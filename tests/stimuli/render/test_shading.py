"""Shading that knows its encoding: linear light in, each output's transfer function out.

Scenes are built by hand (a lit square, a sphere, a half-covered pixel column) so every
expected value is computed here from the shading equation in stimuli/render/shaders.py and
the standards' formulas, never taken from the renderer.  These render in this process (on the
auto backend), at small sizes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from stimuli.designs.pipeline.outputs import coded_output
from stimuli.encode import colour
from stimuli.face.mesh import Part
from stimuli.render.renderer import BT709_LUMINANCE, FaceRenderer
from stimuli.render.scene import Camera, Light, Lighting
from visemes.errors import LipstimError

pytestmark = pytest.mark.render

W, H = 64, 48
D, FOV = 100.0, 40.0
CAMERA = Camera((0.0, 0.0, D), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), FOV, 1.0, 1000.0)
PX = 2 * D * math.tan(math.radians(FOV / 2)) / H  # one pixel, in mm, at z = 0


def srgb(lin):  # IEC 61966-2-1
    return 12.92 * lin if lin <= 0.0031308 else 1.055 * lin ** (1 / 2.4) - 0.055


def bt709(lin):  # ITU-R BT.709 OETF
    return 4.5 * lin if lin < 0.018 else 1.099 * lin**0.45 - 0.099


def lighting(direction=(0.0, 0.0, 1.0), radiance=1.0, ambient=0.0):
    d = np.asarray(direction, float)
    d /= np.linalg.norm(d)
    return Lighting("test", (ambient,) * 3, (Light("l", tuple(d), (radiance,) * 3),))


def square(albedo, x0=-1000.0, specular=0.0):
    """A square in z = 0 facing +z, from x = x0 rightward, covering the view vertically."""
    v = np.array([[x0, -500, 0], [1000, -500, 0], [1000, 500, 0], [x0, 500, 0]], float)
    f = np.array([[0, 1, 2], [0, 2, 3]])
    return Part("square", v, f, np.full((4, 3), albedo), {"specular": specular, "shininess": 1})


def sphere(radius, albedo, centre=(0.0, 0.0, 0.0), rings=65, segments=128):
    """A UV sphere with its poles on the y axis, so its front point (0, 0, radius) is a
    regular vertex; triangles counter-clockwise from outside."""
    th = np.linspace(0.0, np.pi, rings)[1:-1]
    ph = np.arange(segments) * 2 * np.pi / segments
    t, p = np.meshgrid(th, ph, indexing="ij")
    ring = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], -1).reshape(-1, 3)
    v = np.vstack([[0.0, 1.0, 0.0], ring, [0.0, -1.0, 0.0]])
    faces, last = [], len(v) - 1
    for j in range(segments):
        k = (j + 1) % segments
        faces.append([0, 1 + k, 1 + j])
        for i in range(rings - 3):
            a, b = 1 + i * segments + j, 1 + i * segments + k
            faces += [[a, b, a + segments], [b, b + segments, a + segments]]
        base = 1 + (rings - 3) * segments
        faces.append([last, base + j, base + k])
    faces = np.array(faces)
    normal = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    inward = np.sum(normal * v[faces].mean(axis=1), axis=1) < 0
    faces[inward] = faces[inward][:, ::-1]
    return Part("eyes", radius * v + np.asarray(centre), faces, np.full((len(v), 3), albedo), {})


def render(parts, outputs, antialias="none", light=None, exposure=1.0, background=(0, 0, 0)):
    with FaceRenderer(
        parts,
        size=(W, H),
        camera=CAMERA,
        outputs=outputs,
        antialias=antialias,
        lighting=light or lighting(),
        background=background,
        exposure=exposure,
    ) as r:
        return r.render_frame(), r.working


ALL = [
    coded_output("lin", "linear", "float32"),
    coded_output("s8", "srgb", "uint8"),
    coded_output("v8", "bt709", "uint8"),
    coded_output("s16", "srgb", "uint16"),
    coded_output("half", "linear", "float16"),
]


def test_lambert_square_is_exact_in_every_encoding():
    frame, working = render({"square": square(0.5)}, ALL)
    assert working == "rgba32f linear"
    im = frame.images
    assert np.allclose(im["lin"], 0.5, atol=1e-6)  # albedo 0.5 x radiance 1 x cos 0
    assert np.all(im["half"] == np.float16(0.5))
    assert np.all(im["s8"] == round(255 * srgb(0.5)))  # 188, not 128: no gamma leaks
    assert np.all(im["v8"] == round(255 * bt709(0.5)))
    assert np.all(np.abs(im["s16"].astype(int) - round(65535 * srgb(0.5))) <= 1)


def test_coded_fast_path_gives_the_same_codes():
    frame, working = render({"square": square(0.5)}, [coded_output("v8", "bt709", "uint8")])
    assert working == "rgba8 bt709-coded"
    assert np.all(frame.images["v8"] == round(255 * bt709(0.5)))


def test_lambert_cosine_law_and_exposure():
    light = lighting(direction=(math.sin(math.radians(60)), 0.0, math.cos(math.radians(60))))
    frame, _ = render({"square": square(0.5)}, ALL[:1], light=light)
    assert np.allclose(frame.images["lin"], 0.25, atol=1e-6)
    frame, _ = render({"square": square(0.5)}, ALL[:1], light=light, exposure=0.5)
    assert np.allclose(frame.images["lin"], 0.125, atol=1e-6)


def test_background_is_encoded_like_everything_else():
    frame, _ = render({"square": square(0.5, x0=900.0)}, ALL, background=(0.18, 0.18, 0.18))
    corner = {k: v[0, 0] for k, v in frame.images.items()}
    assert np.allclose(corner["lin"], 0.18, atol=1e-7)
    assert np.all(corner["s8"] == round(255 * srgb(0.18)))  # 118
    assert np.all(corner["v8"] == round(255 * bt709(0.18)))  # 104


@pytest.mark.parametrize("antialias", ["ssaa2", "msaa4"])
def test_antialiasing_averages_in_linear_light(antialias):
    # A white square whose left edge runs down the middle of pixel column W/2, on black: that
    # column is half covered, so it holds linear 0.5 -- sRGB code 188.  Averaging code values
    # instead would give 128.
    outs = [coded_output("s8", "srgb", "uint8"), coded_output("lin", "linear", "float32")]
    frame, _ = render({"square": square(1.0, x0=0.5 * PX)}, outs, antialias=antialias)
    column = frame.images["lin"][:, W // 2]
    assert np.allclose(column, 0.5, atol=1e-6)
    assert np.all(frame.images["s8"][:, W // 2] == 188)
    assert np.all(frame.images["s8"][:, W // 2 + 1 :] == 255)
    assert np.all(frame.images["s8"][:, : W // 2] == 0)
    # The 8-bit fast path decodes each sample before averaging: the same codes.
    fast, working = render({"square": square(1.0, x0=0.5 * PX)}, outs[:1], antialias=antialias)
    assert working == "rgba8 srgb-coded"
    assert np.array_equal(fast.images["s8"], frame.images["s8"])


def test_eye_has_a_specular_highlight_of_the_right_height():
    # Blinn-Phong with the eyes' material (stimuli/render/data/materials.toml: specular 0.05,
    # shininess 120), lit from the camera: at the front of the sphere n = l = h, so the peak
    # is albedo + ks * (s + 8) / 8 = 0.2 + 0.8 (unclipped in linear light).  The sphere sits
    # so that a pixel centre looks straight at its front point.
    px = 2 * (D - 12.0) * math.tan(math.radians(FOV / 2)) / H
    parts = {"eyes": sphere(12.0, 0.2, centre=(0.5 * px, 0.5 * px, 0.0))}
    outs = [coded_output("lin", "linear", "float32"), coded_output("s8", "srgb", "uint8")]
    frame, _ = render(parts, outs)
    lum = frame.images["lin"][..., 1]
    peak = lum.max()
    assert 0.2 + 0.8 * 0.98 < peak <= 0.2 + 0.8 + 1e-4
    # The highlight is small: a few pixels well above the diffuse level.
    assert 1 <= (lum > 0.5).sum() < 40
    assert np.median(lum[lum > 0.05]) < 0.25


def test_frame_luminance_is_measured_from_linear_light():
    parts = {"square": square(0.5, x0=0.0)}
    light = lighting(radiance=3.0)  # the lit half clips at 1.0
    outs = [coded_output("v8", "bt709", "uint8"), coded_output("lin", "linear", "float32")]
    frame, _ = render(parts, outs, light=light, background=(0.1, 0.2, 0.3))
    weights = np.asarray(BT709_LUMINANCE)
    expected = np.mean(np.clip(frame.images["lin"], 0, 1) @ weights)
    assert frame.mean_luminance == pytest.approx(expected, abs=1e-6)
    # ... and agrees with the 8-bit file decoded through colour-science's inverse OETF.
    assert colour.mean_luminance(frame.images["v8"], "bt709") == pytest.approx(expected, abs=2e-3)


def test_transfer_tables_match_colour_science_and_the_standards():
    s, v = colour.transfer_table("srgb"), colour.transfer_table("bt709")
    n = len(s)
    for k in (0, 1, 10, 100, 1000, 2047, 3000, n - 1):
        lin = (k / (n - 1)) ** 2
        assert s[k] == pytest.approx(srgb(lin), abs=1e-6), k
        assert v[k] == pytest.approx(bt709(lin), abs=1e-6), k
    # The exact 8-bit inverses: decoding then encoding every code gives the code back.
    for name, fn in (("srgb", srgb), ("bt709", bt709)):
        inv = colour.inverse_table(name)
        assert [round(255 * fn(float(x))) for x in inv] == list(range(256))
    # The renderer's luminance weights are the Y row of colour-science's BT.709 RGB->XYZ.
    assert np.allclose(colour.luminance_weights(), BT709_LUMINANCE, atol=1e-8)
    with pytest.raises(LipstimError, match="valid: srgb, bt709"):
        colour.transfer_table("pq")
    with pytest.raises(LipstimError, match="must be uint8 or uint16"):
        coded_output("x", "srgb", "float16")


def test_sizes_up_to_1920x1080_and_the_limits():
    with FaceRenderer({"square": square(0.5)}, size=(1920, 1080), camera=CAMERA,
                      outputs=[coded_output("v8", "bt709", "uint8")], lighting=lighting()) as r:  # fmt: skip
        image = r.render()
    assert image.shape == (1080, 1920, 3) and np.all(image == round(255 * bt709(0.5)))
    for bad in ((1921, 1080), (1920, 1082), (322, 241)):
        with pytest.raises(LipstimError, match="must be even, 16..1920"):
            FaceRenderer({"square": square(0.5)}, size=bad, camera=CAMERA)
