"""The context parser: previous/current/next phonemes decide each segment's mouth shape.

Waters (1987) proposes "a simple parser that looked at the current, previous and next
phonemes" to "establish what mouth shapes need to be created".  :func:`parse_context` walks
the timed segments; each speech segment starts from its phoneme's own target (value and
dominance per channel, from the target table) and the rules of a rule table
(:mod:`coarticulation.rules`, ``coarticulation/data/rules.toml``) rewrite it in file order.
Silence keeps the table's (neutral) shape.  The result, a :class:`Plan`, is what every
blending method turns into tracks.

Reference: Waters K. (1987) A muscle model for animating three-dimensional facial
expression, SIGGRAPH '87 (the parser).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from coarticulation.rules import Rule, RuleSet
from visemes.errors import LipstimError
from visemes.inventory import Phoneme, load_inventory
from visemes.segments import SILENCE, Segment
from visemes.targets import Channel, TargetTable


@dataclass(frozen=True)
class Shape:
    """One segment's mouth shape after the rules.

    Attributes
    ----------
    segment : the timed phoneme.
    values : channel -> target value.
    dominance : channel -> dominance in [0, 1].
    rules : names of the rules that rewrote it, in the order applied.
    """

    segment: Segment
    values: Mapping[str, float]
    dominance: Mapping[str, float]
    rules: tuple[str, ...]

    @property
    def is_silence(self) -> bool:
        return self.segment.symbol == SILENCE


@dataclass(frozen=True)
class Plan:
    """Per-segment shapes for a whole utterance, with the channels they are over.

    Attributes
    ----------
    channels : every channel, in track column order.
    groups : group -> member channels.
    shapes : one :class:`Shape` per segment, in time order.
    targets_origin, rules_origin : where the tables came from.
    """

    channels: tuple[Channel, ...]
    groups: Mapping[str, tuple[str, ...]]
    shapes: tuple[Shape, ...]
    targets_origin: str
    rules_origin: str

    @property
    def channel_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.channels)

    @property
    def segments(self) -> list[Segment]:
        return [s.segment for s in self.shapes]

    def group_of(self, channel: str) -> str:
        """The group a channel belongs to."""
        return next(g for g, members in self.groups.items() if channel in members)

    def record(self) -> list[dict]:
        """JSON-ready per-segment targets: symbol, times, values, dominance, rules applied."""
        return [
            {
                **s.segment.as_dict(),
                "values": dict(s.values),
                "dominance": dict(s.dominance),
                "rules": list(s.rules),
            }
            for s in self.shapes
        ]


def _neighbours(segments: list[Segment], i: int, inventory) -> dict[str, Segment | None]:
    """cur, prev, next, and the nearest vowels across consonants (not across silence)."""

    def nearest_vowel(step: int) -> Segment | None:
        j = i + step
        while 0 <= j < len(segments):
            symbol = segments[j].symbol
            if symbol == SILENCE:
                return None
            if inventory[symbol].is_vowel:
                return segments[j]
            j += step
        return None

    return {
        "cur": segments[i],
        "prev": segments[i - 1] if i > 0 else None,
        "next": segments[i + 1] if i + 1 < len(segments) else None,
        "prev_vowel": nearest_vowel(-1),
        "next_vowel": nearest_vowel(+1),
    }


def _own(symbol: str, targets: TargetTable, rules: RuleSet) -> tuple[dict, dict]:
    """A phoneme's own values and dominance over every channel (extra channels at neutral)."""
    try:
        target = targets[symbol]
    except KeyError:
        raise LipstimError(
            f"{targets.origin}: no target for phoneme '{symbol}'; add a [{symbol}] table"
        ) from None
    values = dict(target.values)
    dominance = dict(target.dominance)
    for c in rules.channels:
        if c.name not in values:
            values[c.name] = c.neutral
            dominance[c.name] = rules.extra_dominance[c.name]
    return values, dominance


def _matches(rule: Rule, near: dict, phonemes: dict, own_dom: dict) -> bool:
    for cond in rule.when:
        seg = near[cond.neighbour]
        if seg is None:
            return False
        dom = max(own_dom[seg.symbol][c] for c in rule.channels)
        if not cond.holds(phonemes[seg.symbol], dom):
            return False
    return True


def _apply(rule: Rule, values: dict, dominance: dict, sources: dict) -> bool:
    """Apply one rule in place; False if it changed nothing because its sources are missing."""
    if rule.action == "set":
        values.update(rule.values)
    elif rule.action in ("blend", "copy"):
        present = {s: w for s, w in rule.weights.items() if sources[s] is not None}
        if not present:
            return False
        if rule.action == "copy":
            ((source, w),) = present.items()
            present = {"cur": 1.0 - w, source: w}
        total = sum(present.values())
        if total <= 0.0:
            return False
        for c in rule.channels:
            values[c] = sum(w * sources[s][c] for s, w in present.items()) / total
    if rule.dominance is not None:
        for c in rule.channels:
            dominance[c] = rule.dominance
    return True


def parse_context(segments: list[Segment], targets: TargetTable, rules: RuleSet) -> Plan:
    """Each segment's mouth shape from its phoneme and its neighbours.

    Parameters
    ----------
    segments : contiguous timed segments.
    targets : the target table (each phoneme's own values and dominance).
    rules : the rule table, loaded against ``targets``.

    Returns
    -------
    Plan
        One :class:`Shape` per segment.  A rule's neighbour sources read the neighbours' own
        targets, ``cur`` the running values, so the result does not depend on visiting order.
    """
    inventory = load_inventory()
    symbols = {s.symbol for s in segments}
    unknown = sorted(s for s in symbols if s not in inventory)
    if unknown:
        raise LipstimError(f"segment symbol '{unknown[0]}' is not in the phoneme inventory")
    own = {s: _own(s, targets, rules) for s in symbols}
    own_dom = {s: d for s, (_, d) in own.items()}
    phonemes: dict[str, Phoneme] = {s: inventory[s] for s in symbols}
    neutral = {c.name: c.neutral for c in rules.channels}
    shapes = []
    for i, seg in enumerate(segments):
        values, dominance = (dict(d) for d in own[seg.symbol])
        applied: list[str] = []
        if seg.symbol != SILENCE:
            near = _neighbours(segments, i, inventory)
            for rule in rules.rules:
                if not _matches(rule, near, phonemes, own_dom):
                    continue
                sources = {k: (None if v is None else own[v.symbol][0]) for k, v in near.items()}
                sources["cur"] = values
                sources["own"] = own[seg.symbol][0]
                sources["neutral"] = neutral
                if _apply(rule, values, dominance, sources):
                    applied.append(rule.name)
        shapes.append(
            Shape(seg, MappingProxyType(values), MappingProxyType(dominance), tuple(applied))
        )
    return Plan(
        channels=rules.channels,
        groups=rules.groups,
        shapes=tuple(shapes),
        targets_origin=targets.origin,
        rules_origin=rules.origin,
    )
