"""Camera, framing, lights and backgrounds: the data presets a render uses (no OpenGL here).

Presets are TOML files in ``stimuli/render/data`` (``views``, ``lights``, ``backgrounds``),
loadable by name or by path.  A view names a direction around the face and a region of the
face to frame; :func:`frame_camera` turns it into a :class:`Camera` from the face's *rest*
pose, once, so every stimulus rendered with the same face and view is framed identically (the
camera is recorded in each sidecar).

Units: millimetres, right-handed, +y up, the face looks toward +z.  Colours and light
intensities are linear light (see :mod:`stimuli.render.shaders` for the shading equation).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from visemes.datafiles import DataTable, load_table
from visemes.errors import LipstimError

HEAD_REGION = "head"
CHIN_LANDMARKS = ("chin", "gnathion")  # the lowest of these bounds the "head" region


@dataclass(frozen=True)
class ViewSpec:
    """A view preset: where the camera looks from and what it frames.

    ``azimuth_deg`` turns the camera about +y from straight ahead (+z) toward the face's left
    (+x); ``elevation_deg`` raises it.  ``region`` is ``"head"`` (every part's rest vertices)
    or landmark names; ``fill`` is the fraction of the image height (or width, if tighter) the
    region fills.  ``eye``/``target`` given explicitly fix the camera instead.
    """

    name: str
    yfov_deg: float
    azimuth_deg: float = 0.0
    elevation_deg: float = 0.0
    region: tuple[str, ...] = (HEAD_REGION,)
    fill: float = 0.8
    below_chin_mm: float | None = None
    eye: tuple[float, float, float] | None = None
    target: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class Camera:
    """A perspective camera: positions in mm, vertical field of view in degrees."""

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float]
    yfov_deg: float
    znear: float
    zfar: float

    def pose(self) -> np.ndarray:
        """4x4 camera-to-world matrix (OpenGL convention: the camera looks down -z)."""
        eye, target, up = (
            np.asarray(v, dtype=np.float64) for v in (self.eye, self.target, self.up)
        )
        back = eye - target
        back /= np.linalg.norm(back)
        right = np.cross(up, back)
        right /= np.linalg.norm(right)
        true_up = np.cross(back, right)
        m = np.eye(4)
        m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, true_up, back, eye
        return m

    def view_matrix(self) -> np.ndarray:
        """4x4 world-to-camera matrix."""
        return np.linalg.inv(self.pose())

    def projection(self, aspect: float) -> np.ndarray:
        """4x4 OpenGL perspective projection for ``aspect`` = width / height."""
        f = 1.0 / math.tan(math.radians(self.yfov_deg) / 2.0)
        n, z = self.znear, self.zfar
        p = np.zeros((4, 4))
        p[0, 0], p[1, 1] = f / aspect, f
        p[2, 2], p[2, 3] = (z + n) / (n - z), 2.0 * z * n / (n - z)
        p[3, 2] = -1.0
        return p

    def as_dict(self) -> dict:
        r = lambda v: [round(float(x), 6) for x in v]  # noqa: E731
        return {
            "eye_mm": r(self.eye),
            "target_mm": r(self.target),
            "up": r(self.up),
            "yfov_deg": round(self.yfov_deg, 6),
            "znear_mm": round(self.znear, 6),
            "zfar_mm": round(self.zfar, 6),
        }


@dataclass(frozen=True)
class Light:
    """A directional light: unit ``direction`` toward the light, linear ``radiance`` RGB."""

    name: str
    direction: tuple[float, float, float]
    radiance: tuple[float, float, float]


@dataclass(frozen=True)
class Lighting:
    """A lighting preset: an ambient term and directional lights (world space)."""

    name: str
    ambient: tuple[float, float, float]
    lights: tuple[Light, ...]

    def as_dict(self) -> dict:
        return {
            "preset": self.name,
            "ambient": list(self.ambient),
            "lights": [
                {
                    "name": li.name,
                    "direction": [round(x, 6) for x in li.direction],
                    "radiance": [round(x, 6) for x in li.radiance],
                }
                for li in self.lights
            ],
        }


def _rgb(table: DataTable, value, where: str) -> tuple[float, float, float]:
    if not (isinstance(value, list) and len(value) == 3):
        raise table.error(where, f"must be three numbers [r, g, b] in linear light, got {value!r}")
    holder = dict(enumerate(value))
    return tuple(table.number(holder, i, where, lo=0.0, hi=1000.0) for i in range(3))


def _vec3(table: DataTable, value, where: str) -> tuple[float, float, float]:
    if not (isinstance(value, list) and len(value) == 3):
        raise table.error(where, f"must be three numbers [x, y, z], got {value!r}")
    holder = dict(enumerate(value))
    return tuple(table.number(holder, i, where) for i in range(3))


def _preset(kind: str, name: str, presets: str | Path) -> tuple[DataTable, Mapping]:
    table = load_table("stimuli.render", presets)
    section = table.section(kind)
    label = {"views": "view", "lights": "lighting preset", "backgrounds": "background"}[kind]
    if name not in section:
        raise LipstimError(
            f"unknown {label} '{name}' in {table.origin}; valid: {', '.join(section)}"
        )
    return table, section[name]


def load_view(name: str, presets: str | Path = "views") -> ViewSpec:
    """A view preset by name (``front``, ``three-quarter``, ``profile``, ``mouth`` ...)."""
    table, v = _preset("views", name, presets)
    where = f"views.{name}"
    region = v.get("region", HEAD_REGION)
    region = (region,) if isinstance(region, str) else tuple(region)
    if not region or not all(isinstance(r, str) for r in region):
        raise table.error(f"{where}.region", '"head" or a list of landmark names')
    eye = _vec3(table, v["eye"], f"{where}.eye") if "eye" in v else None
    target = _vec3(table, v["target"], f"{where}.target") if "target" in v else None
    if (eye is None) != (target is None):
        raise table.error(where, "give both 'eye' and 'target', or neither (then it is framed)")
    return ViewSpec(
        name=name,
        yfov_deg=table.number(v, "yfov_deg", where, lo=1.0, hi=120.0),
        azimuth_deg=table.number(v, "azimuth_deg", where, lo=-180.0, hi=180.0, default=0.0),
        elevation_deg=table.number(v, "elevation_deg", where, lo=-80.0, hi=80.0, default=0.0),
        region=region,
        fill=table.number(v, "fill", where, lo=0.05, hi=1.0, default=0.8),
        below_chin_mm=(
            table.number(v, "below_chin_mm", where, lo=0.0, hi=500.0)
            if "below_chin_mm" in v
            else None
        ),
        eye=eye,
        target=target,
    )


def load_lighting(name: str = "studio", presets: str | Path = "lights") -> Lighting:
    """A lighting preset: ``[lights.NAME]`` with ``ambient`` and ``[lights.NAME.LIGHT]``
    tables of ``direction_from`` (toward the light), ``colour`` and ``intensity``."""
    table, spec = _preset("lights", name, presets)
    where = f"lights.{name}"
    ambient = _rgb(table, spec.get("ambient", [0.0, 0.0, 0.0]), f"{where}.ambient")
    lights = []
    for key, li in spec.items():
        if key == "ambient":
            continue
        w = f"{where}.{key}"
        if not isinstance(li, Mapping):
            raise table.error(w, "must be a table with direction_from, colour, intensity")
        d = np.asarray(_vec3(table, li.get("direction_from"), f"{w}.direction_from"))
        if np.linalg.norm(d) == 0:
            raise table.error(f"{w}.direction_from", "must not be the zero vector")
        colour = np.asarray(_rgb(table, li.get("colour", [1.0, 1.0, 1.0]), f"{w}.colour"))
        intensity = table.number(li, "intensity", w, lo=0.0, hi=1000.0)
        lights.append(
            Light(
                key, tuple((d / np.linalg.norm(d)).tolist()), tuple((colour * intensity).tolist())
            )
        )
    if len(lights) > 8:
        raise table.error(where, f"{len(lights)} lights; at most 8")
    return Lighting(name, ambient, tuple(lights))


def load_background(name: str = "grey18", presets: str | Path = "backgrounds") -> tuple:
    """A background colour preset (linear RGB) by name."""
    table, spec = _preset("backgrounds", name, presets)
    return _rgb(table, spec.get("colour"), f"backgrounds.{name}.colour")


def _direction(view: ViewSpec) -> tuple[np.ndarray, np.ndarray]:
    """Unit vector from the target toward the camera, and the camera's up hint."""
    az, el = math.radians(view.azimuth_deg), math.radians(view.elevation_deg)
    back = np.array([math.sin(az) * math.cos(el), math.sin(el), math.cos(az) * math.cos(el)])
    return back, np.array([0.0, 1.0, 0.0])


def region_points(view: ViewSpec, parts: Mapping, landmarks: Mapping) -> np.ndarray:
    """The rest-pose points a view frames: every part's vertices, or named landmarks."""
    if view.region == (HEAD_REGION,):
        pts = np.vstack([np.asarray(p.vertices, dtype=np.float64) for p in parts.values()])
        chins = [np.asarray(landmarks[k], dtype=np.float64).reshape(3) for k in CHIN_LANDMARKS
                 if k in landmarks]  # fmt: skip
        if view.below_chin_mm is None or not chins:
            return pts
        # A head on a neck: frame the head, down to below_chin_mm under the lowest chin point.
        floor = min(c[1] for c in chins) - view.below_chin_mm
        return pts[pts[:, 1] >= floor]
    points = []
    for name in view.region:
        value = landmarks.get(name)
        if value is None or name.endswith("_index") or np.shape(value)[-1:] != (3,):
            valid = sorted(
                k
                for k, v in landmarks.items()
                if np.shape(v)[-1:] == (3,) and not k.endswith("_index")
            )
            raise LipstimError(
                f"view '{view.name}' frames unknown landmark '{name}'; valid: "
                f'{", ".join(valid) or "(this face has none)"}, or region = "head"'
            )
        points.append(np.asarray(value, dtype=np.float64).reshape(-1, 3))
    return np.vstack(points)


def frame_camera(view: ViewSpec, parts: Mapping, landmarks: Mapping, aspect: float) -> Camera:
    """The camera for ``view`` on a face at rest (``parts``' vertices, ``landmarks``).

    The region's points are measured in the camera's own axes; the target is the centre of
    their extent, and the distance is the smallest at which every point, in perspective,
    lies within ``fill`` of the image's half-height (and half-width) from the centre.  The
    clipping planes enclose every part with a margin.
    """
    everything = np.vstack([np.asarray(p.vertices, dtype=np.float64) for p in parts.values()])
    if view.eye is not None:
        eye, target = np.asarray(view.eye), np.asarray(view.target)
        up = np.array([0.0, 1.0, 0.0])
    else:
        back, up = _direction(view)
        right = np.cross(up, back)
        right /= np.linalg.norm(right)
        true_up = np.cross(back, right)
        pts = region_points(view, parts, landmarks)
        axes = np.stack([right, true_up, back])
        local = pts @ axes.T
        centre = 0.5 * (local.min(axis=0) + local.max(axis=0))
        target = axes.T @ centre
        rel = local - centre
        # Perspective fit, point by point: a point at (x, y) across and z toward the camera
        # projects to y * f / (d - z); it must stay within fill of the half-height (and of
        # the half-width, for x).
        f = 1.0 / math.tan(math.radians(view.yfov_deg) / 2.0)
        need = rel[:, 2] + np.maximum(np.abs(rel[:, 1]), np.abs(rel[:, 0]) / aspect) * f / view.fill
        distance = max(float(need.max()), 1.0)
        eye = target + back * distance
    dist = np.linalg.norm(everything - eye, axis=1)
    znear = max(1.0, float(dist.min()) * 0.5)
    zfar = float(dist.max()) * 1.5 + 10.0
    clean = lambda v: tuple(round(float(x), 9) for x in v)  # noqa: E731
    return Camera(
        clean(eye), clean(target), clean(up), float(view.yfov_deg), round(znear, 6), round(zfar, 6)
    )
