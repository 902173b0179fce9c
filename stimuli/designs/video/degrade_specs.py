"""Degradation specs: ``"blur:sigma=2"`` -> a checked spec -> a chain applied to frames.

A spec is a name and parameters, written on the command line as ``NAME:KEY=VALUE,...``
(``bandpass:low=2,high=8,face_px=300``) or in a TOML file as ``[[degradation]]`` tables
(``name = "blur"``, ``sigma = 2``).  Names, parameters, types, ranges and defaults come from
``stimuli/designs/data/degradations.toml``; an unknown name or key is an error that lists
the valid ones.  Parameters whose default is ``"auto"`` (face width, mouth box) are filled
from the stimulus's :class:`~stimuli.designs.video.framing.Framing` when the chain is built.

A :class:`Chain` decodes a frame to linear light once, applies every spec in order, and
encodes once; :meth:`Chain.records` are what the sidecar records (every parameter as used,
whether it ran in linear light, and how many values were clipped).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from stimuli.designs.video import degrade
from stimuli.designs.video.light import to_code, to_linear
from visemes.datafiles import DataTable, load_table
from visemes.errors import LipstimError

TABLE = "degradations"
AUTO = "auto"
# exactly one of each pair must be given
ONE_OF = {"blur": ("sigma", "cpf"), "mosaic": ("block", "per_face")}


@dataclass(frozen=True)
class Param:
    """One parameter of a degradation, as the table declares it."""

    name: str
    type: str
    help: str = ""
    default: Any = None
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] = ()

    def parse(self, value: Any, where: str) -> Any:
        """Check (and, for strings from a command line, convert) one value."""
        if isinstance(value, str) and value.strip().lower() == AUTO and self.default == AUTO:
            return AUTO
        if self.type == "bool":
            if isinstance(value, bool):
                return value
            text = str(value).strip().lower()
            if text in ("true", "yes", "1", "on"):
                return True
            if text in ("false", "no", "0", "off"):
                return False
            raise LipstimError(f"{where}: {self.name}={value!r} must be true or false")
        if self.type == "choice":
            text = str(value).strip()
            if text not in self.choices:
                raise LipstimError(
                    f"{where}: {self.name}={value!r}; valid: {', '.join(self.choices)}"
                )
            return text
        try:
            if isinstance(value, bool):
                raise ValueError
            number = float(value)
        except (TypeError, ValueError):
            raise LipstimError(f"{where}: {self.name}={value!r} must be a number") from None
        if not math.isfinite(number):
            raise LipstimError(f"{where}: {self.name}={value!r} must be finite")
        if self.type == "int":
            if number != int(number):
                raise LipstimError(f"{where}: {self.name}={value!r} must be a whole number")
            number = int(number)
        if (self.lo is not None and number < self.lo) or (self.hi is not None and number > self.hi):
            raise LipstimError(
                f"{where}: {self.name}={value!r} is outside {self.lo:g}..{self.hi:g}"
            )
        return number


@dataclass(frozen=True)
class Op:
    """One degradation the table declares."""

    name: str
    summary: str
    linear_light: bool
    params: dict[str, Param] = field(default_factory=dict)


@dataclass(frozen=True)
class Registry:
    """The parsed degradations table: ops by name, and the framing scales."""

    origin: str
    ops: dict[str, Op]
    mouth_scales: tuple[float, float, float]


def _parse_table(table: DataTable) -> Registry:
    ops = {}
    for name, entry in table.section("ops").items():
        where = f"ops.{name}"
        if not isinstance(entry, Mapping):
            raise table.error(where, "must be a table")
        if not hasattr(_Apply, name):
            raise table.error(where, f"lipstim has no code for a degradation named '{name}'")
        params = {}
        for key, p in dict(entry.get("params", {})).items():
            pw = f"{where}.params.{key}"
            if not isinstance(p, Mapping) or p.get("type") not in (
                "float",
                "int",
                "bool",
                "choice",
            ):
                raise table.error(pw, "must be a table with type = float, int, bool or choice")
            lo = table.number(p, "min", pw) if "min" in p else None
            hi = table.number(p, "max", pw) if "max" in p else None
            params[key] = Param(
                key,
                p["type"],
                str(p.get("help", "")),
                p.get("default"),
                lo,
                hi,
                tuple(p.get("choices", ())),
            )
        ops[name] = Op(name, str(entry.get("summary", "")), bool(entry.get("linear_light")), params)
    missing = [n for n in _Apply.names() if n not in ops]
    if missing:
        raise table.error("ops", f"no entry for {', '.join(missing)}")
    fr = table.section("framing")
    scales = tuple(
        table.number(fr, k, "framing", lo=0.0, hi=100.0)
        for k in ("mouth_width_scale", "mouth_height_scale", "mouth_down_shift")
    )
    return Registry(table.origin, ops, scales)


@lru_cache(maxsize=4)
def load_registry(name_or_path: str = TABLE) -> Registry:
    """The degradations table (shipped by name, or a path to your own copy)."""
    return _parse_table(load_table("stimuli.designs", name_or_path))


@dataclass(frozen=True)
class Spec:
    """A degradation as asked for: its name and the parameters given (typed, checked)."""

    name: str
    params: tuple[tuple[str, Any], ...] = ()

    @property
    def given(self) -> dict[str, Any]:
        return dict(self.params)

    def __str__(self) -> str:
        def text(v):
            if isinstance(v, bool):
                return str(v).lower()
            return f"{v:g}" if isinstance(v, float) else str(v)

        inner = ",".join(f"{k}={text(v)}" for k, v in self.params)
        return f"{self.name}:{inner}" if inner else self.name


def make_spec(name: str, params: Mapping[str, Any], where: str, registry=None) -> Spec:
    """Check a name and parameters against the table; ``where`` prefixes errors."""
    reg = registry or load_registry()
    if name not in reg.ops:
        raise LipstimError(
            f"{where}: unknown degradation '{name}'; valid: {', '.join(sorted(reg.ops))}"
        )
    op = reg.ops[name]
    out = {}
    for key, value in params.items():
        if key not in op.params:
            raise LipstimError(
                f"{where}: '{name}' has no parameter '{key}'; valid: {', '.join(op.params)}"
            )
        out[key] = op.params[key].parse(value, where)
    for key, p in op.params.items():
        if p.default is None and key not in out and key not in ONE_OF.get(name, ()):
            raise LipstimError(f"{where}: '{name}' needs {key}= ({p.help})")
    pair = ONE_OF.get(name)
    if pair and sum(k in out for k in pair) != 1:
        raise LipstimError(f"{where}: '{name}' needs exactly one of {pair[0]}= or {pair[1]}=")
    if name == "bandpass" and out["low"] >= out["high"]:
        raise LipstimError(
            f"{where}: bandpass low={out['low']:g} must be below high={out['high']:g}"
        )
    return Spec(name, tuple(out.items()))


def parse_spec(text: str, registry=None) -> Spec:
    """``"NAME"`` or ``"NAME:KEY=VALUE,KEY=VALUE"`` -> a checked :class:`Spec`."""
    where = f"degradation '{text}'"
    name, _, rest = text.strip().partition(":")
    params = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise LipstimError(f"{where}: '{item}' is not KEY=VALUE (e.g. blur:sigma=2)")
        params[key.strip()] = value.strip()
    return make_spec(name.strip(), params, where, registry)


def load_specs(path: str | Path, registry=None) -> list[Spec]:
    """A TOML file of ``[[degradation]]`` tables (each with ``name`` and parameters)."""
    table = load_table("stimuli.designs", Path(path))
    entries = table.data.get("degradation")
    if not isinstance(entries, list) or not entries:
        raise table.error("degradation", 'missing; write [[degradation]] tables with name = "..."')
    specs = []
    for i, entry in enumerate(entries):
        where = f"{table.origin}: key 'degradation[{i}]'"
        if not isinstance(entry, Mapping) or not isinstance(entry.get("name"), str):
            raise LipstimError(f'{where}: needs name = "blur" (or another degradation)')
        params = {k: v for k, v in entry.items() if k != "name"}
        specs.append(make_spec(entry["name"], params, where, registry))
    return specs


class _Apply:
    """Each degradation's code: ``(linear image, params, frame index, transfer) -> image``."""

    @staticmethod
    def names() -> list[str]:
        return [n for n in vars(_Apply) if not n.startswith("_") and n != "names"]

    @staticmethod
    def blur(img, p, n, transfer):
        sigma = (
            p["sigma"]
            if p.get("sigma") is not None
            else degrade.sigma_for_cutoff(p["cpf"], p["face_px"])
        )
        return degrade.blur(img, sigma)

    @staticmethod
    def bandpass(img, p, n, transfer):
        return degrade.bandpass(
            img, p["low"], p["high"], p["face_px"], p["rolloff"], p["keep_mean"]
        )

    @staticmethod
    def mosaic(img, p, n, transfer):
        return degrade.mosaic(img, p["block_px"])

    @staticmethod
    def noise(img, p, n, transfer):
        frame = 0 if p["static"] else n
        return degrade.add_noise(img, p["sigma"], p["seed"], frame, p["space"], transfer)

    @staticmethod
    def oval(img, p, n, transfer):
        return degrade.oval(img, p["cx"], p["cy"], p["w"], p["h"], p["feather"], p["fill"])

    @staticmethod
    def crop(img, p, n, transfer):
        return degrade.crop(img, p["box"])

    @staticmethod
    def invert(img, p, n, transfer):
        return degrade.invert(img, p["mode"])

    @staticmethod
    def equalise(img, p, n, transfer):
        source = p["source"] if p["per"] == "stimulus" else degrade.light_stats(img)
        return degrade.equalise(img, source, p["mean"], p["rms"])


class Chain:
    """Specs resolved for one stimulus (frame size, framing), applied frame by frame.

    Parameters
    ----------
    specs : the degradations, applied in order (``equalise`` only last).
    size : (width, height) of the input frames.
    transfer : the frames' transfer function (``"bt709"`` for lipstim videos).
    framing : where the face is (for ``auto`` parameters): a Framing, a function returning
        one (called only if some parameter is ``auto``), or None if every such parameter is
        given explicitly.  Explicit positions are in the coordinates of the frame as that
        step receives it (after any earlier crop or inversion); ``auto`` ones are moved
        through earlier crops and inversions.
    """

    def __init__(self, specs: Sequence[Spec], size, transfer="bt709", framing=None, registry=None):
        self.registry = registry or load_registry()
        self.transfer = transfer
        self.specs = list(specs)
        for i, s in enumerate(self.specs[:-1]):
            if s.name == "equalise":
                raise LipstimError(
                    f"degradation {i + 1} ({s}): equalise must come last, since it matches the "
                    "statistics of what the others produce"
                )
        w, h = size
        self._framing, self._framing_source = None, framing
        self.steps = []
        for spec in self.specs:
            params = self._resolve(spec, (h, w))
            if spec.name == "crop":
                h, w = params["box"][2], params["box"][3]
            self.steps.append((spec, params))
        self.out_size = (w, h)
        self.clipped = 0
        self.values = 0

    def _get_framing(self, spec):
        if self._framing is None:
            source = self._framing_source
            self._framing = source() if callable(source) else source
        if self._framing is None:
            raise LipstimError(
                f"degradation '{spec}': auto parameters need the stimulus's framing (its "
                "sidecar .json beside the video); give face_px= or cx=,cy=,w=,h= explicitly"
            )
        return self._framing

    def _mouth_box(self, spec) -> dict:
        """The framing's mouth box, moved through the crops and inversions before ``spec``."""
        fr = self._get_framing(spec)
        cx, cy, bw, bh = fr.mouth_box(*self.registry.mouth_scales)
        w, h = fr.width, fr.height
        for prev, params in self.steps:
            if prev.name == "crop":
                top, left, h, w = params["box"]
                cx, cy = cx - left, cy - top
            elif prev.name == "invert":
                cx, cy = (w - cx if params["mode"] == "rotate" else cx), h - cy
        return {"cx": cx, "cy": cy, "w": bw, "h": bh}

    def _resolve(self, spec, shape) -> dict:
        op = self.registry.ops[spec.name]
        p = {k: par.default for k, par in op.params.items()}
        p.update(spec.given)
        autos = [k for k, v in p.items() if v == AUTO]
        uses_face = (
            spec.name == "bandpass"
            or (spec.name == "blur" and p["cpf"] is not None)
            or (spec.name == "mosaic" and p["per_face"] is not None)
        )
        if "face_px" in autos and not uses_face:
            p.pop("face_px")
            autos.remove("face_px")
        if "face_px" in autos:
            p["face_px"] = self._get_framing(spec).face_px
            autos.remove("face_px")
        if autos:
            box = self._mouth_box(spec)
            for k in autos:
                p[k] = box[k]
        if spec.name == "mosaic":
            p["block_px"] = (
                p["block"]
                if p["block"] is not None
                else max(2, round(p["face_px"] / p["per_face"]))
            )
        if spec.name == "crop":
            p["box"] = degrade.crop_box(shape, p["cx"], p["cy"], p["w"], p["h"])
        return p

    @property
    def needs_source_stats(self) -> bool:
        """True if the last step equalises per stimulus (needs a first pass over the video)."""
        return (
            bool(self.steps)
            and self.steps[-1][0].name == "equalise"
            and self.steps[-1][1]["per"] == "stimulus"
        )

    def before_equalise(self, frame: np.ndarray, n: int) -> np.ndarray:
        """Linear light after every step except a final ``equalise``."""
        img = to_linear(frame, self.transfer)
        for spec, params in self.steps:
            if spec.name == "equalise":
                break
            img = getattr(_Apply, spec.name)(img, params, n, self.transfer)
        return img

    def set_source_stats(self, mean: float, rms: float) -> None:
        """The input statistics a per-stimulus ``equalise`` maps from."""
        self.steps[-1][1]["source"] = (mean, rms)

    def apply(self, frame: np.ndarray, n: int) -> np.ndarray:
        """Degrade frame ``n`` (uint8, in :attr:`transfer`) -> uint8 frame of :attr:`out_size`."""
        img = self.before_equalise(frame, n)
        if self.steps and self.steps[-1][0].name == "equalise":
            spec, params = self.steps[-1]
            if params["per"] == "stimulus" and "source" not in params:
                raise RuntimeError("set_source_stats first")
            img = _Apply.equalise(img, params, n, self.transfer)
        self.clipped += int(np.count_nonzero((img < 0.0) | (img > 1.0)))
        self.values += img.size
        return to_code(img, self.transfer)

    def records(self) -> list[dict]:
        """One record per step: name, every parameter as used, linear light or not."""
        out = []
        for spec, params in self.steps:
            rec = {"name": spec.name, "spec": str(spec)}
            for k, v in params.items():
                if v is None or k in ("box", "block_px"):
                    continue
                if k == "source":
                    rec["source_mean"], rec["source_rms"] = (round(x, 6) for x in v)
                    continue
                rec[k] = round(v, 6) if isinstance(v, float) else v
            if spec.name == "crop":
                top, left, h, w = params["box"]
                rec.update({"top": top, "left": left, "height": h, "width": w})
            if spec.name == "mosaic":
                rec["block"] = params["block_px"]
            if spec.name == "blur" and params.get("sigma") is None:
                rec["sigma"] = round(degrade.sigma_for_cutoff(params["cpf"], params["face_px"]), 6)
            if spec.name == "noise":
                rec["generator"] = "numpy PCG64, SeedSequence([seed, frame]) (frame 0 if static)"
            rec["linear_light"] = self.registry.ops[spec.name].linear_light
            out.append(rec)
        return out

    def clipped_fraction(self) -> float:
        """Fraction of output values clipped to [0, 1] so far."""
        return self.clipped / self.values if self.values else 0.0


def describe(registry=None) -> str:
    """A plain-text list of the degradations and their parameters (for ``--help``)."""
    reg = registry or load_registry()
    lines = []
    for op in reg.ops.values():
        lines.append(f"  {op.name:<9} {op.summary}")
        for p in op.params.values():
            default = "" if p.default is None else f" (default {str(p.default).lower()})"
            lines.append(f"      {p.name}: {p.help}{default}")
    return "\n".join(lines)
