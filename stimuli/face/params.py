"""Reading a face TOML: presets that extend another, numbers with ranges, unknown-key checks.

A built-in face file may start with ``extends = "default"``: its tables are merged over the
named file's (key by key, recursively), so a preset lists only what differs.  Every number is
read through :class:`Section`, which checks its range and cites the file and the dotted key
when it is missing or wrong; after a face is built, :func:`check_unused` reports keys nobody
read (a typo such as ``nose.lenght`` is an error, not a silent default).
"""

from __future__ import annotations

from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from visemes.datafiles import DataTable, load_table
from visemes.errors import LipstimError

PACKAGE = "stimuli.face"
#: Shipped tables under stimuli/face/data that are not faces.
NOT_FACES = ("expressions", "talker_looks", "talker_rig", "talker_shapes")


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def face_names() -> list[str]:
    """The shipped faces' names (``stimuli/face/data/*.toml`` less the tables that are not
    faces), sorted."""
    data = resources.files(PACKAGE).joinpath("data")
    names = (p.name.removesuffix(".toml") for p in data.iterdir() if p.name.endswith(".toml"))
    return sorted(n for n in names if n not in NOT_FACES)


def load_face_table(name_or_path: str | Path) -> DataTable:
    """A face TOML with its ``extends`` chain merged (at most 4 deep)."""
    text = str(name_or_path)
    if not isinstance(name_or_path, Path) and "/" not in text and not text.endswith(".toml"):
        if text not in face_names():
            raise LipstimError(f"unknown face '{text}'; valid: {', '.join(face_names())} (or give "
                               "a path to a face or rig .toml)")  # fmt: skip
    table = load_table(PACKAGE, name_or_path)
    data, origins = dict(table.data), [table.origin]
    for _ in range(4):
        parent = data.pop("extends", None)
        if parent is None:
            break
        if not isinstance(parent, str):
            raise table.error("extends", "must be the name of a shipped face or a path")
        if isinstance(name_or_path, Path) or "/" in str(name_or_path):
            here = Path(str(name_or_path)).parent
            cand = here / f"{parent}.toml"
            parent_ref: str | Path = cand if cand.is_file() and "/" not in parent else parent
        else:
            parent_ref = parent
        base = load_table(PACKAGE, parent_ref)
        origins.append(base.origin)
        data = _merge(base.data, data)
    else:
        raise table.error("extends", "chain deeper than 4 files")
    origin = origins[0] if len(origins) == 1 else f"{origins[0]} (over {', '.join(origins[1:])})"
    return DataTable(data, origin)


def list_presets() -> list[tuple[str, str]]:
    """(name, description) of every shipped face, sorted by name."""
    out = []
    for name in face_names():
        table = load_face_table(name)
        meta = table.data.get("meta", {})
        out.append((name, str(meta.get("description", ""))))
    return out


class Section:
    """One table of a face TOML, read number by number with ranges; remembers what was read.

    ``sec.f("length", 10, 80)`` -> float (error citing ``file: key 'nose.length'``),
    ``sec.vec("colour", 3)`` -> ndarray, ``sec.sub("primitives")`` -> Section.
    """

    def __init__(self, table: DataTable, path: str, data: Mapping[str, Any], used: set):
        self.table, self.path, self.data, self._used = table, path, data, used

    def key(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def has(self, key: str) -> bool:
        return key in self.data

    def f(self, key: str, lo: float | None = None, hi: float | None = None, default=None) -> float:
        self._used.add(self.key(key))
        return self.table.number(self.data, key, self.path, lo=lo, hi=hi, default=default)

    def i(self, key: str, lo: int, hi: int) -> int:
        value = self.f(key, lo, hi)
        if value != int(value):
            raise self.table.error(self.key(key), f"must be a whole number, got {value:g}")
        return int(value)

    def vec(self, key: str, n: int, lo: float | None = None, hi: float | None = None) -> np.ndarray:
        self._used.add(self.key(key))
        value = self.data.get(key)
        if not (isinstance(value, list) and len(value) == n):
            raise self.table.error(self.key(key), f"must be a list of {n} numbers")
        for k, v in enumerate(value):
            if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
                raise self.table.error(f"{self.key(key)}[{k}]", f"must be a number, got {v!r}")
            if (lo is not None and v < lo) or (hi is not None and v > hi):
                raise self.table.error(f"{self.key(key)}[{k}]", f"{v:g} outside [{lo}, {hi}]")
        return np.asarray(value, dtype=np.float64)

    def s(self, key: str, choices: tuple[str, ...] | None = None, default=None) -> str:
        self._used.add(self.key(key))
        value = self.data.get(key, default)
        if not isinstance(value, str) or (choices and value not in choices):
            valid = f"; valid: {', '.join(choices)}" if choices else ""
            raise self.table.error(self.key(key), f"must be a string{valid}, got {value!r}")
        return value

    def sub(self, key: str) -> Section:
        self._used.add(self.key(key))
        value = self.data.get(key)
        if not isinstance(value, Mapping):
            raise self.table.error(self.key(key), "missing or not a table")
        return Section(self.table, self.key(key), value, self._used)

    def items(self):
        """(name, Section) for every sub-table (e.g. the muscles)."""
        for name, value in self.data.items():
            if isinstance(value, Mapping):
                yield name, self.sub(name)


class Reader:
    """Sections of one face table, sharing the record of keys read."""

    def __init__(self, table: DataTable):
        self.table = table
        self.used: set[str] = set()

    def __getitem__(self, name: str) -> Section:
        value = self.table.data.get(name)
        if not isinstance(value, Mapping):
            raise self.table.error(name, "missing or not a table")
        self.used.add(name)
        return Section(self.table, name, value, self.used)

    def has(self, name: str) -> bool:
        return isinstance(self.table.data.get(name), Mapping)


def check_unused(reader: Reader, skip: tuple[str, ...] = ("meta",)) -> None:
    """Raise LipstimError for the first key of the table that nothing read (a typo)."""

    def walk(node: Mapping[str, Any], path: str):
        for key, value in node.items():
            dotted = f"{path}.{key}" if path else key
            if path == "" and key in skip:
                continue
            if isinstance(value, Mapping):
                if dotted not in reader.used:
                    yield dotted
                else:
                    yield from walk(value, dotted)
            elif dotted not in reader.used:
                yield dotted

    unused = list(walk(reader.table.data, ""))
    if unused:
        raise LipstimError(
            f"{reader.table.origin}: key '{unused[0]}': unknown (nothing reads it; check the "
            f"spelling against docs/faces.md){'' if len(unused) == 1 else f'; also {len(unused) - 1} more'}"
        )
