"""Talkers: the human head made a person by parameters (sex, age, ancestry, build, regional
face shape and appearance), every one rigged by the same vertex indices.

A talker is a TOML file (``[meta] kind = "lipstim-talker"``; eight ship in
``stimuli/face/data``) or a spec on the command line, ``talker:sex=0.2,age=34,ancestry=
african:0.7+caucasian:0.3,seed=4``; both give the same :class:`Talker`.  :func:`talker_table`
turns it into a ``lipstim-makehuman`` face table: the human head's (``human.toml``) with

* ``[makehuman.targets]``: the MakeHuman macrodetails targets of its sex, age, ancestry,
  muscle, weight and proportions (:func:`stimuli.face.makehuman.macro.macro_targets`,
  after Bastioni, Re & Misra 2008) and the regional targets of its face shape
  (``talker_shapes.toml``);
* its skin tone (``talker_looks.toml``: an ITA class of Chardon, Cretois & Hourseau 1991 at
  a CIELAB colour, converted to linear sRGB with colour-science), the face's other skin
  colours kept in their ratio to the skin's; its eye and hair colours; brows by sex and age;
  ``seed`` the skin's variation pattern.

The muscles are placed at the talker's own landmarks and their lengths and zones scale with
its interpupillary distance (:func:`stimuli.face.rig.face_scale`), so a child's lips part
less in mm for the same activation; the rig records the scale.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stimuli.face.human import MAKEHUMAN_KIND
from stimuli.face.makehuman.macro import ANCESTRIES, macro_targets
from stimuli.face.params import _merge, load_face_table
from visemes.datafiles import DataTable, load_table
from visemes.errors import LipstimError

TALKER_KIND = "lipstim-talker"
SPEC_PREFIX = "talker:"
BASE_FACE = "human"
TARGETS = "anny/data/mpfb2/targets"
#: Ages (years) a talker may have: MakeHuman's babies (under 5) are outside what the rig holds.
AGE_RANGE = (5.0, 90.0)
#: The recipe colours that are skin, kept in their ratio to the skin colour.
SKIN_COLOURS = ("skin", "lips", "eyelid", "lid_crease", "caruncle", "cheeks", "beard",
                "nostrils", "ears")  # fmt: skip
BODY_KEYS = ("sex", "age", "ancestry", "muscle", "weight", "proportions", "seed")
LOOK_KEYS = ("skin", "eyes", "hair")


@dataclass(frozen=True)
class Talker:
    """One talker's parameters.  ``sex`` 0 (female) .. 1 (male); ``age`` in years
    (:data:`AGE_RANGE`); ``ancestry`` (name, proportion) pairs summing to 1; ``muscle``,
    ``weight``, ``proportions`` 0..1 (0.5 average); ``shape`` (name, -1..1) pairs of
    ``talker_shapes.toml``; ``skin`` a skin tone, ``eyes`` and ``hair`` colours of
    ``talker_looks.toml``; ``seed`` the skin variation's."""

    name: str = "talker"
    sex: float = 0.5
    age: float = 25.0
    ancestry: tuple[tuple[str, float], ...] = tuple((a, 1 / 3) for a in ANCESTRIES)
    muscle: float = 0.5
    weight: float = 0.5
    proportions: float = 0.5
    shape: tuple[tuple[str, float], ...] = ()
    skin: str = "intermediate"
    eyes: str = "brown"
    hair: str = "dark_brown"
    seed: int = 1
    description: str = field(default="", compare=False)

    def spec(self) -> str:
        """The command-line spelling of this talker (every parameter, canonical order)."""
        anc = "+".join(f"{a}:{w:.6g}" for a, w in self.ancestry)
        parts = [f"sex={self.sex:g}", f"age={self.age:g}", f"ancestry={anc}",
                 f"muscle={self.muscle:g}", f"weight={self.weight:g}",
                 f"proportions={self.proportions:g}", *(f"{k}={v:g}" for k, v in self.shape),
                 f"skin={self.skin}", f"eyes={self.eyes}", f"hair={self.hair}",
                 f"seed={self.seed}"]  # fmt: skip
        return SPEC_PREFIX + ",".join(parts)

    def record(self) -> dict:
        """The talker as a plain dict (sidecars, ``lipstim face NAME``)."""
        return {"name": self.name, "sex": self.sex, "age": self.age,
                "ancestry": dict(self.ancestry), "muscle": self.muscle, "weight": self.weight,
                "proportions": self.proportions, "shape": dict(self.shape), "skin": self.skin,
                "eyes": self.eyes, "hair": self.hair, "seed": self.seed,
                "spec": self.spec()}  # fmt: skip


def load_shapes() -> DataTable:
    table = load_table("stimuli.face", "talker_shapes")
    table.section("shapes")
    return table


def load_looks() -> DataTable:
    table = load_table("stimuli.face", "talker_looks")
    for key in ("skin_tones", "eye_colours", "hair_colours", "brows"):
        table.section(key)
    return table


def is_talker(face: str) -> bool:
    """Whether a face reference is a talker spec or names a talker file."""
    if face.startswith(SPEC_PREFIX):
        return True
    try:
        kind = load_face_table(face).data.get("meta", {}).get("kind")
    except LipstimError:
        return False
    return kind == TALKER_KIND


class _Where:
    """Error wording for one source: a file (``file: key 'talker.age'``) or a spec."""

    def __init__(self, table: DataTable | None = None, spec: str | None = None):
        self.table, self.spec = table, spec

    def error(self, key: str, problem: str) -> LipstimError:
        if self.table is not None:
            return self.table.error(key, problem)
        return LipstimError(f"talker spec '{self.spec}': '{key.split('.')[-1]}': {problem}")


def _number(where: _Where, key: str, value, lo: float, hi: float) -> float:
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            raise where.error(key, f"must be a number, got '{value}'") from None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise where.error(key, f"must be a number, got {value!r}")
    if not lo <= value <= hi:
        raise where.error(key, f"{value:g} is outside {lo:g} to {hi:g}")
    return float(value)


def _choice(where: _Where, key: str, value, table: dict, aliases: dict | None = None) -> str:
    aliases = aliases or {}
    value = aliases.get(value, value)
    if not isinstance(value, str) or value not in table:
        valid = ", ".join([*table, *aliases])
        raise where.error(key, f"unknown {key.split('.')[-1]} {value!r}; valid: {valid}")
    return value


def _ancestry(where: _Where, key: str, value) -> tuple[tuple[str, float], ...]:
    if isinstance(value, str):  # "african:0.7+caucasian:0.3" or "asian"
        pairs = {}
        for part in value.split("+"):
            name, sep, w = part.partition(":")
            pairs[name.strip()] = w if sep else 1.0
        value = pairs
    if not isinstance(value, dict) or not value:
        raise where.error(key, "must name proportions, e.g. african:0.7+caucasian:0.3")
    out = {}
    for name, w in value.items():
        if name not in ANCESTRIES:
            raise where.error(f"{key}.{name}", f"unknown ancestry; valid: {', '.join(ANCESTRIES)}")
        out[name] = _number(where, f"{key}.{name}", w, 0.0, 1.0)
    total = sum(out.values())
    if total <= 0:
        raise where.error(key, "the proportions sum to 0")
    if abs(total - 1.0) > 1e-6 and len(out) > 1:
        raise where.error(key, f"the proportions sum to {total:g}, not 1")
    return tuple((a, out[a] / total) for a in ANCESTRIES if out.get(a, 0.0) > 0.0)


def talker_from(
    values: dict, where: _Where, name: str, description: str = "", keys: dict | None = None
) -> Talker:
    """A checked :class:`Talker` from flat ``values`` (a spec's, or a file's sections merged,
    ``keys`` giving each one's dotted key in the file): every key known, every value in its
    bounds, or a one-line error naming the key."""
    shapes = load_shapes().section("shapes")
    looks = load_looks()
    known = (*BODY_KEYS, *LOOK_KEYS, *shapes)
    kw: dict = {"name": name, "description": description}
    shape = []
    for key, value in values.items():
        where_key = (keys or {}).get(key, key)
        if key not in known:
            raise where.error(where_key, f"unknown talker parameter; valid: {', '.join(known)}")
        if key == "age":
            kw["age"] = _number(where, where_key, value, *AGE_RANGE)
        elif key == "ancestry":
            kw["ancestry"] = _ancestry(where, where_key, value)
        elif key == "seed":
            seed = _number(where, where_key, value, 0, 2**31 - 1)
            if seed != int(seed):
                raise where.error(where_key, f"must be a whole number, got {seed:g}")
            kw["seed"] = int(seed)
        elif key in ("sex", "muscle", "weight", "proportions"):
            kw[key] = _number(where, where_key, value, 0.0, 1.0)
        elif key == "skin":
            tones = looks.section("skin_tones")
            aliases = {str(t.get("alias")): n for n, t in tones.items() if "alias" in t}
            kw["skin"] = _choice(where, where_key, value, dict(tones), aliases)
        elif key == "eyes":
            kw["eyes"] = _choice(where, where_key, value, dict(looks.section("eye_colours")))
        elif key == "hair":
            kw["hair"] = _choice(where, where_key, value, dict(looks.section("hair_colours")))
        else:
            shape.append((key, _number(where, where_key, value, -1.0, 1.0)))
    kw["shape"] = tuple(sorted(shape))
    return Talker(**kw)


def parse_spec(text: str) -> Talker:
    """``talker:KEY=VALUE,...`` -> :class:`Talker` (unnamed keys keep their defaults)."""
    if not text.startswith(SPEC_PREFIX):
        raise LipstimError(f"a talker spec starts with '{SPEC_PREFIX}', got '{text}'")
    where = _Where(spec=text)
    values: dict = {}
    body = text[len(SPEC_PREFIX) :]
    for item in filter(None, (p.strip() for p in body.split(","))):
        key, sep, value = item.partition("=")
        if not sep:
            raise where.error(key, "give KEY=VALUE, e.g. sex=0.2,age=34")
        if key.strip() in values:
            raise where.error(key, "given twice")
        values[key.strip()] = value.strip()
    return talker_from(values, where, "talker")


def load_talker(name_or_path: str | Path) -> Talker:
    """A talker file (shipped name or path; ``[meta] kind = "lipstim-talker"``) ->
    :class:`Talker`.  Its ``[talker]`` table holds sex, age, ancestry (a table of
    proportions), muscle, weight, proportions and seed; ``[shape]`` the regional shape;
    ``[looks]`` skin, eyes and hair."""
    table = load_face_table(name_or_path)
    data = table.data
    meta = data.get("meta", {})
    if meta.get("kind") != TALKER_KIND:
        raise table.error("meta.kind", f"must be '{TALKER_KIND}' for a talker")
    unknown = sorted(set(data) - {"meta", "talker", "shape", "looks"})
    if unknown:
        raise table.error(
            unknown[0], "unknown table; a talker has [meta], [talker], [shape], [looks]"
        )
    values, keys = {}, {}
    for sec in ("talker", "shape", "looks"):
        part = data.get(sec, {})
        if not isinstance(part, dict):
            raise table.error(sec, "must be a table")
        for k, v in part.items():
            values[k], keys[k] = v, f"{sec}.{k}"
    name = str(meta.get("name", Path(str(name_or_path)).stem))
    description = str(meta.get("description", ""))
    return talker_from(values, _Where(table=table), name, description, keys)


def shape_targets(talker: Talker) -> dict[str, float]:
    """``{target file: weight}`` of the talker's regional shape."""
    shapes = load_shapes().section("shapes")
    out: dict[str, float] = {}
    for name, v in talker.shape:
        for rel in shapes[name].get("incr" if v > 0 else "decr", ()):
            path = f"{TARGETS}/{rel}.target.gz"
            out[path] = out.get(path, 0.0) + abs(v)
    return out


def skin_albedo(tone: str, looks: DataTable | None = None) -> np.ndarray:
    """(3,) linear sRGB albedo of a skin tone: its CIELAB colour (D65) through colour-science."""
    import colour

    looks = looks or load_looks()
    sec = looks.section("skin_tones")
    lab = sec[tone]["lab"]
    if not (isinstance(lab, list) and len(lab) == 3):
        raise looks.error(f"skin_tones.{tone}.lab", "must be [L, a, b]")
    L, _, b = (looks.number(dict(enumerate(lab)), k, f"skin_tones.{tone}.lab") for k in range(3))
    lo, hi = sec[tone].get("ita_range", (-90.0, 90.0))
    ita = math.degrees(math.atan2(L - 50.0, b))
    if not lo <= ita <= hi:
        raise looks.error(f"skin_tones.{tone}.lab", f"ITA {ita:.1f} deg is outside [{lo}, {hi}]")
    rgb = colour.XYZ_to_sRGB(colour.Lab_to_XYZ(np.asarray(lab, float)), apply_cctf_encoding=False)
    return np.clip(np.asarray(rgb, dtype=np.float64), 0.0, 1.0)


def talker_table(talker: Talker, origin: str) -> DataTable:
    """The ``lipstim-makehuman`` face table of ``talker``: ``human.toml``'s with its targets,
    colours and brows (module docstring)."""
    base = load_face_table(BASE_FACE)
    data = copy.deepcopy(dict(base.data))
    looks = load_looks()
    rig = load_table("stimuli.face", "talker_rig")
    # the recipe as the human head has it: its own values over its recipe's
    recipe_data = _merge(load_face_table(str(data["meta"].get("recipe", "default"))).data, data)
    recipe = recipe_data["colours"]
    data["meta"] = {**data["meta"], "kind": MAKEHUMAN_KIND, "name": talker.name,
                    "description": talker.description or talker.spec(),
                    "talker": talker.record()}  # fmt: skip
    targets = macro_targets(talker.sex, talker.age, dict(talker.ancestry), talker.muscle,
                            talker.weight, talker.proportions)  # fmt: skip
    for path, w in shape_targets(talker).items():
        targets[path] = targets.get(path, 0.0) + w
    mh = data["makehuman"]
    mh["targets"] = {k: round(v, 12) for k, v in sorted(targets.items())}
    mh["lip_fill_rings"] = int(rig.number(rig.section("lips"), "fill_rings", "lips", 0, 10))
    mh["paint"] = {**mh["paint"], "seed": talker.seed}
    skin = skin_albedo(talker.skin, looks)
    ratio = skin / np.asarray(recipe["skin"], dtype=np.float64)
    colours = {k: np.clip(np.asarray(recipe[k]) * ratio, 0, 1).round(5).tolist()
               for k in SKIN_COLOURS if k in recipe}  # fmt: skip
    hair = np.asarray(looks.section("hair_colours")[talker.hair], dtype=np.float64)
    colours["hair"] = hair.tolist()
    colours["brows"] = hair.tolist()
    colours["lashes"] = (0.5 * hair + 0.5 * np.asarray(recipe["lashes"])).round(5).tolist()
    colours["iris"] = list(looks.section("eye_colours")[talker.eyes])
    data["colours"] = colours
    mh["brows"] = {**mh["brows"], **_brows(talker, looks)}
    scale = interior_scale(rig, mh, tuple(sorted(mh["targets"].items())), mh["lip_fill_rings"])
    for key, value in _scaled_interior(rig, recipe_data, scale).items():
        *path, last = key.split(".")
        node = data
        for part in path:
            node = node.setdefault(part, {})
        node[last] = value
    return DataTable(data, f"{origin} (a talker on {base.origin})")


def interior_scale(rig: DataTable, mh: dict, targets: tuple, fill_rings: int) -> float:
    """The talker's lower-face size over the base mesh's (``rig``: ``talker_rig.toml``): the
    mean of the mouth-width and stomion-to-gnathion ratios, clamped."""
    from stimuli.face.human import head_geometry

    sec = rig.section("interior")
    lo = rig.number(sec, "min_scale", "interior", 0.1, 1.0)
    hi = rig.number(sec, "max_scale", "interior", 1.0, 10.0)
    idx = {k: int(v) for k, v in mh["landmarks"].items()}
    cut = mh["cut"]
    args = (idx, int(cut["mouth_bag_vertex"]), float(cut["below_chin_mm"]), int(mh["subdivisions"]))

    def size(targets_: tuple) -> tuple[float, float]:
        g = head_geometry(*args, targets=targets_, lip_fill_rings=fill_rings if targets_ else 0)
        where = {int(b): int(h) for b, h in g["where"]}
        p = {k: g["skin"][where[v]] for k, v in idx.items()}
        stomion = 0.5 * (p["upper_lip_inner"] + p["lower_lip_inner"])
        width = float(np.linalg.norm(p["mouth_corner_l"] - p["mouth_corner_r"]))
        return width, float(np.linalg.norm(stomion - p["gnathion"]))

    (w0, h0), (w1, h1) = size(()), size(targets)
    return float(np.clip(0.5 * (w1 / w0 + h1 / h0), lo, hi))


def _scaled_interior(rig: DataTable, recipe: dict, scale: float) -> dict:
    """``{dotted key: value * scale}`` for ``rig``'s (``talker_rig.toml``) ``interior.keys``."""
    keys = rig.section("interior").get("keys")
    if not isinstance(keys, list) or not all(isinstance(k, str) for k in keys):
        raise rig.error("interior.keys", "must be a list of dotted keys of the recipe face")
    out = {}
    for key in keys:
        node = recipe
        for part in key.split("."):
            if not isinstance(node, dict) or part not in node:
                raise rig.error("interior.keys", f"'{key}' is not a key of the recipe face")
            node = node[part]
        out[key] = np.round(np.asarray(node, dtype=np.float64) * scale, 6).tolist()
    return out


def _brows(talker: Talker, looks: DataTable) -> dict:
    b = looks.section("brows")
    out = {}
    for key in ("count", "thickness", "arch", "base"):
        f = looks.number(b["female"], key, "brows.female")
        m = looks.number(b["male"], key, "brows.male")
        out[key] = f + talker.sex * (m - f)
    age = b["age"]
    if talker.age <= looks.number(age, "child_age", "brows.age"):
        out["count"] *= looks.number(age, "child_count", "brows.age", 0.0, 1.0)
    out["count"] = float(round(out["count"]))
    return out


def talker_of(face: str) -> Talker:
    """The :class:`Talker` of a face reference that :func:`is_talker`."""
    return parse_spec(face) if face.startswith(SPEC_PREFIX) else load_talker(face)


def face_table_of(face: str) -> DataTable:
    """The face table a talker reference builds."""
    return talker_table(talker_of(face), face if not face.startswith(SPEC_PREFIX) else "spec")
