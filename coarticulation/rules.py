"""Context rules as data: the rule format of ``coarticulation/data/rules.toml``.

A rule matches a segment by features of the current, previous and next phonemes (and of the
nearest vowels across consonants) and rewrites the segment's target for one channel group
or a list of channels: ``set`` values, ``blend`` sources with weights, ``copy`` one source
with a weight, and/or set the dominance.  The file's header documents the format; this module
loads and validates it (every error names the file and the key) and evaluates conditions.
:mod:`coarticulation.context` applies the rules to timed segments.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

from visemes.datafiles import DataTable, load_table
from visemes.inventory import VOWEL_KINDS, Phoneme, load_inventory
from visemes.targets import Channel, TargetTable

NEIGHBOURS = ("cur", "prev", "next", "prev_vowel", "next_vowel")
SOURCES = ("cur", "own", "neutral", "prev", "next", "prev_vowel", "next_vowel")
FEATURES = ("symbol", "kind", "place", "height", "rounded", "voiced", "vowel")
DOMINANCE_TESTS = ("dominance_below", "dominance_at_least")
ACTIONS = ("set", "blend", "copy")
RULE_KEYS = ("name", "why", "group", "channels", "when", "dominance", "weight", *ACTIONS)


@dataclass(frozen=True)
class Condition:
    """Conditions on one neighbour: every feature test must hold, and the ``negated`` tests
    must not all hold.

    Attributes
    ----------
    neighbour : one of :data:`NEIGHBOURS`.
    features : ((feature, allowed values), ...); allowed is a frozenset.
    dominance : ((test, threshold), ...) with test in :data:`DOMINANCE_TESTS`.
    negated : a Condition (same neighbour) whose conjunction must fail, or None.
    """

    neighbour: str
    features: tuple[tuple[str, frozenset], ...]
    dominance: tuple[tuple[str, float], ...] = ()
    negated: Condition | None = None

    def holds(self, phoneme: Phoneme, own_dominance: float) -> bool:
        """Whether ``phoneme`` (with its table dominance for the rule's channels) matches."""
        for feature, allowed in self.features:
            value = phoneme.kind in VOWEL_KINDS if feature == "vowel" else getattr(phoneme, feature)
            if value not in allowed:
                return False
        for test, threshold in self.dominance:
            below = own_dominance < threshold
            if below != (test == "dominance_below"):
                return False
        return not (self.negated is not None and self.negated.holds(phoneme, own_dominance))


@dataclass(frozen=True)
class Rule:
    """One context rule.

    Attributes
    ----------
    name, why : its name and rationale.
    channels : the channels it acts on (a group's members or an explicit list).
    when : the conditions, all of which must hold.
    action : ``"set"``, ``"blend"``, ``"copy"`` or ``"none"`` (dominance only).
    values : for ``set``: channel -> value.
    weights : for ``blend``: source -> weight; for ``copy``: {source: weight}.
    dominance : the new dominance of ``channels``, or None (unchanged).
    """

    name: str
    why: str
    channels: tuple[str, ...]
    when: tuple[Condition, ...]
    action: str
    values: Mapping[str, float]
    weights: Mapping[str, float]
    dominance: float | None

    def describe(self) -> dict:
        """A JSON-ready summary (for the tracks' params)."""
        out = {"name": self.name, "channels": list(self.channels), "action": self.action}
        if self.action == "set":
            out["set"] = dict(self.values)
        elif self.action in ("blend", "copy"):
            out[self.action] = dict(self.weights)
        if self.dominance is not None:
            out["dominance"] = self.dominance
        return out


@dataclass(frozen=True)
class RuleSet:
    """A loaded rule table, with the channels it adds to the target table's.

    Attributes
    ----------
    name, origin : its name and where it was read from.
    rules : the rules, in file order.
    channels : the target table's channels followed by the extra ones declared here.
    groups : channel groups (the target table's, extended by the extra channels).
    extra_dominance : extra channel -> the dominance every phoneme has for it.
    """

    name: str
    origin: str
    rules: tuple[Rule, ...]
    channels: tuple[Channel, ...]
    groups: Mapping[str, tuple[str, ...]]
    extra_dominance: Mapping[str, float]

    @property
    def channel_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.channels)


def _expand(name: str, channels: Mapping[str, Channel]) -> list[str]:
    """A bilateral name (``risorius``) stands for its ``_l`` and ``_r`` channels."""
    if name in channels:
        return [name]
    sides = [f"{name}_l", f"{name}_r"]
    return sides if all(s in channels for s in sides) else []


def _extra_channels(
    table: DataTable, targets: TargetTable
) -> tuple[dict[str, Channel], dict[str, tuple[str, ...]], dict[str, float]]:
    channels = {c.name: c for c in targets.channels}
    groups = {g: tuple(m) for g, m in targets.groups.items()}
    dominance: dict[str, float] = {}
    for name, spec in table.data.get("channels", {}).items():
        where = f"channels.{name}"
        if not isinstance(spec, Mapping):
            raise table.error(where, "must be a table with neutral, min, max, unit, group")
        if name in channels:
            raise table.error(where, "already a channel of the target table; pick a new name")
        unknown = sorted(set(spec) - {"neutral", "min", "max", "unit", "group", "dominance"})
        if unknown:
            raise table.error(
                f"{where}.{unknown[0]}",
                "unknown key; valid: neutral, min, max, unit, group, dominance",
            )
        lo = table.number(spec, "min", where)
        hi = table.number(spec, "max", where)
        if lo >= hi:
            raise table.error(where, f"min ({lo:g}) must be below max ({hi:g})")
        neutral = table.number(spec, "neutral", where, lo=lo, hi=hi)
        group = spec.get("group")
        if not isinstance(group, str) or not group:
            raise table.error(f"{where}.group", "missing; name an existing or a new group")
        channels[name] = Channel(name, neutral, lo, hi, str(spec.get("unit", "")))
        groups[group] = (*groups.get(group, ()), name)
        dominance[name] = table.number(spec, "dominance", where, lo=0.0, hi=1.0, default=0.5)
    return channels, groups, dominance


def _allowed(table: DataTable, where: str, feature: str, value) -> frozenset:
    inventory = load_inventory()
    values = value if isinstance(value, list) else [value]
    if not values:
        raise table.error(where, "an empty list matches nothing; give at least one value")
    if feature in ("rounded", "voiced", "vowel"):
        if not all(isinstance(v, bool) for v in values):
            raise table.error(where, "must be true or false")
        return frozenset(values)
    known = {getattr(p, feature) for p in inventory.values()} - {None}
    bad = [v for v in values if v not in known]
    if bad:
        raise table.error(
            where, f"{bad[0]!r} is not a {feature}; valid: {', '.join(sorted(known))}"
        )
    return frozenset(values)


def _condition(table: DataTable, where: str, neighbour: str, spec, depth: int = 0) -> Condition:
    if not isinstance(spec, Mapping) or not spec:
        raise table.error(where, "must be a table of feature tests, e.g. { place = 'bilabial' }")
    features, dominance, negated = [], [], None
    for key, value in spec.items():
        at = f"{where}.{key}"
        if key in FEATURES:
            features.append((key, _allowed(table, at, key, value)))
        elif key in DOMINANCE_TESTS:
            dominance.append((key, table.number(spec, key, where, lo=0.0, hi=1.0)))
        elif key == "not" and depth == 0:
            negated = _condition(table, at, neighbour, value, depth + 1)
        else:
            valid = (*FEATURES, *DOMINANCE_TESTS) + (("not",) if depth == 0 else ())
            raise table.error(at, f"unknown condition; valid: {', '.join(valid)}")
    return Condition(neighbour, tuple(features), tuple(dominance), negated)


def _weights(table: DataTable, where: str, spec) -> dict[str, float]:
    if not isinstance(spec, Mapping) or not spec:
        raise table.error(
            where, f"must be a table of source weights; sources: {', '.join(SOURCES)}"
        )
    out = {}
    for source in spec:
        if source not in SOURCES:
            raise table.error(f"{where}.{source}", f"unknown source; valid: {', '.join(SOURCES)}")
        out[source] = table.number(spec, source, where, lo=0.0)
    if sum(out.values()) <= 0.0:
        raise table.error(where, "the weights must not all be 0")
    return out


def _rule(table: DataTable, i: int, spec, channels, groups, names: set) -> Rule:
    where = f"rules[{i}]"
    if not isinstance(spec, Mapping):
        raise table.error(where, "each [[rules]] entry must be a table")
    name = spec.get("name")
    if not isinstance(name, str) or not name:
        raise table.error(f"{where}.name", "missing; every rule needs a unique name")
    where = f"rules[{i}] ({name})"
    if name in names:
        raise table.error(f"{where}.name", "duplicate rule name; names must be unique")
    unknown = sorted(set(spec) - set(RULE_KEYS))
    if unknown:
        raise table.error(f"{where}.{unknown[0]}", f"unknown key; valid: {', '.join(RULE_KEYS)}")
    if not isinstance(spec.get("why"), str) or not spec["why"].strip():
        raise table.error(f"{where}.why", "missing; give the rule's rationale in a sentence")
    if ("group" in spec) == ("channels" in spec):
        raise table.error(where, "give exactly one of group = '...' or channels = [...]")
    if "group" in spec:
        if spec["group"] not in groups:
            raise table.error(f"{where}.group", f"unknown group; valid: {', '.join(groups)}")
        acted = tuple(groups[spec["group"]])
    else:
        listed = spec["channels"]
        if not isinstance(listed, list) or not listed:
            raise table.error(f"{where}.channels", "must be a non-empty list of channel names")
        acted = []
        for c in listed:
            expanded = _expand(str(c), channels)
            if not expanded:
                raise table.error(
                    f"{where}.channels", f"unknown channel {c!r}; valid: {', '.join(channels)}"
                )
            acted += [e for e in expanded if e not in acted]
        acted = tuple(acted)

    when = spec.get("when")
    if not isinstance(when, Mapping) or not when:
        raise table.error(f"{where}.when", "missing; e.g. when.cur = { place = 'bilabial' }")
    conditions = []
    for neighbour, cond in when.items():
        if neighbour not in NEIGHBOURS:
            raise table.error(
                f"{where}.when.{neighbour}", f"unknown neighbour; valid: {', '.join(NEIGHBOURS)}"
            )
        conditions.append(_condition(table, f"{where}.when.{neighbour}", neighbour, cond))

    actions = [a for a in ACTIONS if a in spec]
    if len(actions) > 1:
        raise table.error(where, f"give at most one action of {', '.join(ACTIONS)}")
    action = actions[0] if actions else "none"
    values: dict[str, float] = {}
    weights: dict[str, float] = {}
    if action == "set":
        given = spec["set"]
        if not isinstance(given, Mapping) or not given:
            raise table.error(f"{where}.set", "must be a table channel = value")
        for key in given:
            expanded = _expand(str(key), channels)
            if not expanded or any(e not in acted for e in expanded):
                raise table.error(
                    f"{where}.set.{key}",
                    f"not a channel this rule acts on; valid: {', '.join(acted)}",
                )
            for e in expanded:
                ch = channels[e]
                values[e] = table.number(given, key, f"{where}.set", lo=ch.lo, hi=ch.hi)
    elif action == "blend":
        weights = _weights(table, f"{where}.blend", spec["blend"])
    elif action == "copy":
        if spec["copy"] not in SOURCES:
            raise table.error(f"{where}.copy", f"unknown source; valid: {', '.join(SOURCES)}")
        weights = {spec["copy"]: table.number(spec, "weight", where, lo=0.0, hi=1.0)}
    if "weight" in spec and action != "copy":
        raise table.error(f"{where}.weight", "only a copy action takes a weight")
    dominance = None
    if "dominance" in spec:
        dominance = table.number(spec, "dominance", where, lo=0.0, hi=1.0)
    elif action == "none":
        raise table.error(
            where, f"does nothing; give an action ({', '.join(ACTIONS)}) or dominance"
        )
    return Rule(
        name=name,
        why=" ".join(spec["why"].split()),
        channels=acted,
        when=tuple(conditions),
        action=action,
        values=MappingProxyType(values),
        weights=MappingProxyType(weights),
        dominance=dominance,
    )


def load_rules(name_or_path: str | Path, targets: TargetTable) -> RuleSet:
    """Load and validate a rule table against ``targets`` (its channels and groups).

    Raises LipstimError naming the file and key for an unknown neighbour, feature, feature
    value, source, channel or group, a missing rationale, or a value outside its range.
    """
    table = load_table("coarticulation", name_or_path)
    unknown = sorted(set(table.data) - {"meta", "channels", "rules"})
    if unknown:
        raise table.error(unknown[0], "unknown section; valid: meta, channels, [[rules]]")
    channels, groups, extra = _extra_channels(table, targets)
    specs = table.data.get("rules", [])
    if not isinstance(specs, list):
        raise table.error("rules", "must be an array of tables, written [[rules]]")
    rules, names = [], set()
    for i, spec in enumerate(specs):
        rule = _rule(table, i, spec, channels, groups, names)
        names.add(rule.name)
        rules.append(rule)
    meta = table.data.get("meta", {})
    return RuleSet(
        name=str(meta.get("name", Path(str(name_or_path)).stem)),
        origin=table.origin,
        rules=tuple(rules),
        channels=tuple(channels.values()),
        groups=MappingProxyType(groups),
        extra_dominance=MappingProxyType(extra),
    )


def track_channels() -> tuple:
    """The tracks' channels with their ranges (:class:`visemes.targets.Channel`): the shipped
    target table's and the shipped rules table's extra ones, in column order."""
    from visemes.targets import load_targets

    return load_rules("rules", load_targets()).channels
