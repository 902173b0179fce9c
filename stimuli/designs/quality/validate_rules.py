"""The validation rules (``stimuli/designs/data/validation.toml``): reading and checking them.

The table has these parts (every key is checked; an unknown one is an error listing the valid
ones):

* ``[rules.NAME]``, a **segment rule**.  It selects phonemes by ``places``, ``kinds``,
  ``heights`` and/or ``phonemes`` (all that are given must match; from
  ``visemes/data/phonemes.toml``) and states one or more conditions on a per-frame measure
  over the frames inside each matching phoneme.  One condition is written in the rule's own
  table, more as ``[[rules.NAME.require]]`` tables; all must hold.  A condition is

  - ``measure``: one of :data:`MEASURES` (default ``lip_aperture_mm``);
  - ``statistic``: ``min`` or ``max`` over the phoneme's frames (the extreme, not the
    midpoint: the frame where the articulation goes furthest);
  - a bound in the measure's unit (``mm`` or ``deg``): ``at_most_mm`` / ``at_least_mm``
    (absolute), or ``reference`` (``rest``: the rest pose; ``neighbour_vowel``: the nearest
    vowel on each side that the rule does not select and that is not rounded, at the frame
    nearest its midpoint, the stricter of the two; the rest pose where there is none) with
    ``below_reference_mm`` (value <= reference - margin) or ``above_reference_mm``
    (value >= reference + margin).

  ``severity`` is ``fail`` (the stimulus is wrong for its purpose) or ``warning`` (worth a
  look); ``message`` says in words what a failure means.
* ``[tracks_rules.NAME]``: a measure against a tracks channel at every frame:
  ``|measure - channel| <= tolerance`` (the measure's unit).  It catches a face whose rig cannot
  do what the tracks ask.  Same ``severity`` and ``message``.
* ``[consistency]``: ``lip_aperture_mm``, how far the re-posed face's aperture may differ from
  the ``measures.lip_aperture_mm`` the sidecar recorded while rendering (mm).
* ``[tracks_fallback]``: for sidecars without measures or a face, the bilabial rule's
  ``closure_channel`` must reach ``closure_at_least``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from visemes.datafiles import DataTable, load_table

#: Per-frame measures (:mod:`stimuli.face.measures`) a rule may name, and their units.
MEASURES = {
    "lip_aperture_mm": "mm",
    "lip_width_mm": "mm",
    "lip_protrusion_mm": "mm",
    "jaw_deg": "deg",
    "incisor_gap_mm": "mm",
    "lip_to_incisor_mm": "mm",
    "tongue_tip_mm": "mm",
}
SEVERITIES = ("fail", "warning")
STATISTICS = ("min", "max")
REFERENCES = ("rest", "neighbour_vowel")
SELECTORS = ("places", "kinds", "heights", "phonemes")
BOUNDS = {  # key prefix -> (bound, relative to a reference)
    "at_most": ("at_most", False),
    "at_least": ("at_least", False),
    "below_reference": ("at_most", True),
    "above_reference": ("at_least", True),
}


@dataclass(frozen=True)
class Condition:
    """One condition: ``statistic`` of ``measure`` over a phoneme's frames against a bound.

    ``value`` is the threshold (absolute) or, with a ``reference``, the margin from it, in
    the measure's unit."""

    measure: str
    statistic: str
    bound: str  # "at_most" or "at_least"
    value: float
    reference: str | None = None

    @property
    def unit(self) -> str:
        return MEASURES[self.measure]

    def limit(self, reference_value: float | None = None) -> float:
        """The threshold the statistic is compared with (reference +- margin if relative)."""
        if self.reference is None:
            return self.value
        if self.bound == "at_most":
            return float(reference_value) - self.value
        return float(reference_value) + self.value

    def passes(self, value: float, limit: float) -> bool:
        return value <= limit if self.bound == "at_most" else value >= limit

    def describe(self) -> dict:
        d = {"measure": self.measure, "statistic": self.statistic}
        if self.reference is None:
            d[f"{self.bound}_{self.unit}"] = self.value
        else:
            side = "below" if self.bound == "at_most" else "above"
            d["reference"] = self.reference
            d[f"{side}_reference_{self.unit}"] = self.value
        return d


@dataclass(frozen=True)
class Rule:
    """A segment rule: which phonemes, its conditions, severity and message."""

    name: str
    conditions: tuple[Condition, ...]
    severity: str
    message: str = ""
    places: tuple[str, ...] = ()
    kinds: tuple[str, ...] = ()
    heights: tuple[str, ...] = ()
    phonemes: tuple[str, ...] = ()

    def matches(self, phone) -> bool:
        """Does ``phone`` (a :class:`visemes.inventory.Phoneme`) fall under this rule?"""
        return (
            (not self.places or phone.place in self.places)
            and (not self.kinds or phone.kind in self.kinds)
            and (not self.heights or phone.height in self.heights)
            and (not self.phonemes or phone.symbol in self.phonemes)
        )


@dataclass(frozen=True)
class TracksRule:
    """``|measure - tracks channel| <= tolerance`` at every frame (the measure's unit)."""

    name: str
    measure: str
    channel: str
    tolerance: float
    severity: str
    message: str = ""

    @property
    def unit(self) -> str:
        return MEASURES[self.measure]


@dataclass(frozen=True)
class Rules:
    origin: str
    rules: tuple[Rule, ...]
    tracks_rules: tuple[TracksRule, ...]
    closure_channel: str
    closure_at_least: float
    aperture_tolerance_mm: float

    def describe(self) -> dict:
        return {
            "table": self.origin,
            "rules": {
                r.name: {
                    "select": {k: list(getattr(r, k)) for k in SELECTORS if getattr(r, k)},
                    "conditions": [c.describe() for c in r.conditions],
                    "severity": r.severity,
                    "message": r.message,
                }
                for r in self.rules
            },
            "tracks_rules": {
                t.name: {
                    "measure": t.measure,
                    "channel": t.channel,
                    f"tolerance_{t.unit}": t.tolerance,
                    "severity": t.severity,
                    "message": t.message,
                }
                for t in self.tracks_rules
            },
            "consistency": {"lip_aperture_mm": self.aperture_tolerance_mm},
        }


def _check_keys(table: DataTable, where: str, entry: Mapping, valid: list[str]) -> None:
    for key in entry:
        if key not in valid:
            dotted = f"{where}.{key}" if where else key
            raise table.error(dotted, f"unknown key; valid: {', '.join(valid)}")


def _severity(table: DataTable, where: str, entry: Mapping) -> str:
    severity = entry.get("severity", "fail")
    if severity not in SEVERITIES:
        raise table.error(f"{where}.severity", f"must be one of {', '.join(SEVERITIES)}")
    return severity


def _message(table: DataTable, where: str, entry: Mapping) -> str:
    message = entry.get("message", "")
    if not isinstance(message, str):
        raise table.error(f"{where}.message", "must be a string")
    return message


def _measure(table: DataTable, where: str, entry: Mapping, default: str | None) -> str:
    measure = entry.get("measure", default)
    if measure not in MEASURES:
        raise table.error(f"{where}.measure", f"must be one of {', '.join(MEASURES)}")
    return measure


def _bound_keys(measure: str) -> list[str]:
    return [f"{prefix}_{MEASURES[measure]}" for prefix in BOUNDS]


CONDITION_KEYS = ("measure", "statistic", "reference")


def _condition(table: DataTable, where: str, entry: Mapping) -> Condition:
    measure = _measure(table, where, entry, "lip_aperture_mm")
    if entry.get("statistic") not in STATISTICS:
        raise table.error(f"{where}.statistic", 'must be "min" or "max"')
    unit = MEASURES[measure]
    given = [k for k in entry if k.endswith(f"_{unit}") and k.removesuffix(f"_{unit}") in BOUNDS]
    if len(given) != 1:
        raise table.error(where, f"needs exactly one of {', '.join(_bound_keys(measure))}")
    bound, relative = BOUNDS[given[0].removesuffix(f"_{unit}")]
    reference = entry.get("reference")
    if relative and reference not in REFERENCES:
        raise table.error(f"{where}.reference", f"must be one of {', '.join(REFERENCES)}")
    if not relative and reference is not None:
        raise table.error(
            f"{where}.reference",
            f"needs below_reference_{unit} or above_reference_{unit}, not {given[0]}",
        )
    lo = -100.0 if relative or measure in ("lip_protrusion_mm", "tongue_tip_mm") else 0.0
    value = table.number(entry, given[0], where, lo=lo, hi=100.0)
    return Condition(measure, entry["statistic"], bound, value, reference if relative else None)


def _segment_rule(table: DataTable, name: str, r) -> Rule:
    where = f"rules.{name}"
    if not isinstance(r, Mapping):
        raise table.error(where, "must be a table")
    own = "statistic" in r or any(k in r for k in CONDITION_KEYS)
    measure = r.get("measure") if r.get("measure") in MEASURES else "lip_aperture_mm"
    valid = [*SELECTORS, "severity", "message", "require", *CONDITION_KEYS]
    valid += _bound_keys(measure)
    _check_keys(table, where, r, valid)
    conditions = []
    if own:
        conditions.append(_condition(table, where, r))
    require = r.get("require", [])
    if not isinstance(require, list) or not all(isinstance(c, Mapping) for c in require):
        raise table.error(f"{where}.require", "must be an array of tables ([[rules.NAME.require]])")
    for k, c in enumerate(require):
        cw = f"{where}.require[{k}]"
        m = c.get("measure") if c.get("measure") in MEASURES else "lip_aperture_mm"
        _check_keys(table, cw, c, [*CONDITION_KEYS, *_bound_keys(m)])
        conditions.append(_condition(table, cw, c))
    if not conditions:
        raise table.error(where, "states no condition; give statistic and a bound")
    select = {}
    for key in SELECTORS:
        value = r.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise table.error(f"{where}.{key}", "must be a list of strings")
        select[key] = tuple(value)
    if not any(select.values()):
        raise table.error(where, "selects no phonemes; give places, kinds, heights or phonemes")
    return Rule(
        name,
        tuple(conditions),
        _severity(table, where, r),
        _message(table, where, r),
        **select,
    )


def _tracks_rule(table: DataTable, name: str, r) -> TracksRule:
    where = f"tracks_rules.{name}"
    if not isinstance(r, Mapping):
        raise table.error(where, "must be a table")
    _check_keys(table, where, r, ["measure", "channel", "tolerance", "severity", "message"])
    measure = _measure(table, where, r, None)
    channel = r.get("channel")
    if not isinstance(channel, str) or not channel:
        raise table.error(f"{where}.channel", "must name a tracks channel, e.g. jaw_deg")
    tolerance = table.number(r, "tolerance", where, lo=0.0, hi=100.0)
    return TracksRule(
        name, measure, channel, tolerance, _severity(table, where, r), _message(table, where, r)
    )


def load_rules(name_or_path: str | Path = "validation") -> Rules:
    """The rules table (shipped by name, or a path to your own); see the module docstring."""
    table = load_table("stimuli.designs", name_or_path)
    _check_keys(table, "", table.data, ["rules", "tracks_rules", "consistency", "tracks_fallback"])
    segment = table.data.get("rules", {})
    if not isinstance(segment, Mapping):
        raise table.error("rules", "must be a table of tables")
    rules = tuple(_segment_rule(table, n, r) for n, r in segment.items())
    tracks = table.data.get("tracks_rules", {})
    if not isinstance(tracks, Mapping):
        raise table.error("tracks_rules", "must be a table of tables")
    tracks_rules = tuple(_tracks_rule(table, n, r) for n, r in tracks.items())
    consistency = table.data.get("consistency", {})
    _check_keys(table, "consistency", consistency, ["lip_aperture_mm"])
    fb = table.section("tracks_fallback")
    _check_keys(table, "tracks_fallback", fb, ["closure_channel", "closure_at_least"])
    return Rules(
        table.origin,
        rules,
        tracks_rules,
        str(fb.get("closure_channel", "lip_closure")),
        table.number(fb, "closure_at_least", "tracks_fallback", lo=0.0, hi=1.0),
        table.number(consistency, "lip_aperture_mm", "consistency", lo=0.0, hi=10.0, default=0.001),
    )
