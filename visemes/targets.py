"""Viseme targets: per phoneme, a value and a dominance for every articulatory channel.

The table is data (``visemes/data/targets.toml``, or a user's file by path).  Channels are
rig-independent: muscle activations by standard name (``zygomatic_major_l``) and the jaw
angle in degrees, so the same targets drive any rigged face.

A user's table may start with ``extends = "targets"`` (a shipped table by name, or a path,
relative to the user's file): it then holds only what it changes.  A phoneme's keys replace
the same keys of the base table (``dominance`` group by group); channels and groups it names
replace or add to the base's; everything else is inherited::

    extends = "targets"
    [AA]
    jaw_deg = 18.0        # AA keeps its risorius and dominance from the shipped table
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

from visemes.datafiles import DataTable, load_table
from visemes.inventory import load_inventory


@dataclass(frozen=True)
class Channel:
    """An articulatory parameter: ``name``, ``neutral`` value, range ``[lo, hi]``, ``unit``."""

    name: str
    neutral: float
    lo: float
    hi: float
    unit: str


@dataclass(frozen=True)
class Target:
    """One phoneme's target.

    Attributes
    ----------
    symbol : str
        ARPAbet symbol (or ``"sil"``).
    values : Mapping[str, float]
        Every channel's target value (the neutral value where the table is silent).
    dominance : Mapping[str, float]
        Every channel's dominance in [0, 1].
    """

    symbol: str
    values: MappingProxyType
    dominance: MappingProxyType


@dataclass(frozen=True)
class TargetTable:
    """A whole target table: channels in column order, groups and per-phoneme targets."""

    name: str
    origin: str
    channels: tuple[Channel, ...]
    groups: MappingProxyType
    targets: MappingProxyType

    @property
    def channel_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.channels)

    def neutral(self) -> dict[str, float]:
        """The neutral (rest) value of every channel."""
        return {c.name: c.neutral for c in self.channels}

    def __getitem__(self, symbol: str) -> Target:
        return self.targets[symbol]


def _expand(name: str, channels: dict[str, Channel]) -> list[str]:
    """A bilateral name (``risorius``) stands for its ``_l`` and ``_r`` channels."""
    if name in channels:
        return [name]
    sides = [f"{name}_l", f"{name}_r"]
    return sides if all(s in channels for s in sides) else []


def _read_channels(table: DataTable) -> dict[str, Channel]:
    channels: dict[str, Channel] = {}
    for name, spec in table.section("channels").items():
        where = f"channels.{name}"
        if not isinstance(spec, dict):
            raise table.error(where, "must be a table with neutral, min, max, unit")
        lo = table.number(spec, "min", where)
        hi = table.number(spec, "max", where)
        if lo >= hi:
            raise table.error(where, f"min ({lo:g}) must be below max ({hi:g})")
        neutral = table.number(spec, "neutral", where, lo=lo, hi=hi)
        channels[name] = Channel(name, neutral, lo, hi, str(spec.get("unit", "")))
    return channels


def _resolve_base(table: DataTable, name_or_path: str | Path) -> str | Path:
    base = table.data["extends"]
    if not isinstance(base, str) or not base:
        raise table.error("extends", "must name a shipped table or a path to a .toml file")
    if "/" in base or base.endswith(".toml"):
        here = Path(str(name_or_path))
        return (here.parent / base) if here.is_file() else Path(base)
    return base


def _key(name_or_path) -> str:
    text = str(name_or_path)
    is_path = isinstance(name_or_path, Path) or "/" in text or text.endswith(".toml")
    return str(Path(text).resolve()) if is_path else text


def _merged(table: DataTable, name_or_path, seen: tuple) -> DataTable:
    """The table with its ``extends`` base merged in (module docstring)."""
    if "extends" not in table.data:
        return table
    base_name = _resolve_base(table, name_or_path)
    seen = (*seen, _key(name_or_path))
    if _key(base_name) in seen:
        raise table.error("extends", f"'{table.data['extends']}' extends itself (a cycle)")
    _load(base_name, seen)  # the base must be valid on its own; its errors cite its file
    base = _merged(load_table("visemes", base_name), base_name, seen)
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.data.items()}
    for name, value in table.data.items():
        if name == "extends":
            continue
        if name in ("channels", "groups", "meta") and isinstance(value, dict):
            data[name] = {**data.get(name, {}), **value}
        elif isinstance(value, dict) and isinstance(data.get(name), dict):
            entry = {**data[name], **value}
            if isinstance(value.get("dominance"), dict):
                entry["dominance"] = {**data[name].get("dominance", {}), **value["dominance"]}
            data[name] = entry
        else:
            data[name] = value
    if "name" not in table.data.get("meta", {}):
        data["meta"] = {**data.get("meta", {}), "name": Path(str(name_or_path)).stem}
    return DataTable(data, table.origin)


def load_targets(name_or_path: str | Path = "targets") -> TargetTable:
    """Load and validate a target table (by shipped name or path; ``extends`` allowed).

    Raises LipstimError (file and key) when a phoneme of the inventory has no target, a key
    names an unknown channel or group, or a value is outside its channel's range.
    """
    return _load(name_or_path, ())


def _load(name_or_path: str | Path, seen: tuple) -> TargetTable:
    table = _merged(load_table("visemes", name_or_path), name_or_path, seen)
    channels = _read_channels(table)
    groups: dict[str, tuple[str, ...]] = {}
    for group, members in table.section("groups").items():
        if not isinstance(members, list) or not all(m in channels for m in members):
            raise table.error(
                f"groups.{group}", f"must list channel names from: {', '.join(channels)}"
            )
        groups[group] = tuple(members)
    grouped = {m for ms in groups.values() for m in ms}
    if grouped != set(channels):
        missing = sorted(set(channels) - grouped)
        raise table.error("groups", f"channels in no group: {', '.join(missing)}")

    inventory = load_inventory()
    reserved = {"meta", "channels", "groups", "extends"}
    missing = [s for s in inventory if s not in table.data]
    if missing:
        raise table.error(missing[0], f"no target for phoneme(s) {', '.join(missing)}")
    targets: dict[str, Target] = {}
    for symbol, entry in table.data.items():
        if symbol in reserved:
            continue
        if symbol not in inventory:
            raise table.error(symbol, "not an ARPAbet phoneme of the inventory")
        values = {c.name: c.neutral for c in channels.values()}
        dominance = dict.fromkeys(channels, 0.5)
        for key, value in entry.items():
            if key == "dominance":
                for group, d in value.items():
                    if group not in groups:
                        raise table.error(
                            f"{symbol}.dominance.{group}",
                            f"unknown group; valid: {', '.join(groups)}",
                        )
                    d = table.number(value, group, f"{symbol}.dominance", lo=0.0, hi=1.0)
                    for member in groups[group]:
                        dominance[member] = d
                continue
            names = _expand(key, channels)
            if not names:
                raise table.error(
                    f"{symbol}.{key}", f"unknown channel; valid: {', '.join(channels)}"
                )
            for n in names:
                values[n] = table.number(entry, key, symbol, lo=channels[n].lo, hi=channels[n].hi)
        targets[symbol] = Target(symbol, MappingProxyType(values), MappingProxyType(dominance))
    meta = table.data.get("meta", {})
    return TargetTable(
        name=str(meta.get("name", Path(str(name_or_path)).stem)),
        origin=table.origin,
        channels=tuple(channels.values()),
        groups=MappingProxyType(groups),
        targets=MappingProxyType(targets),
    )
