"""Loading and validating the TOML tables that researchers edit.

Every table (phoneme inventory, durations, viseme targets, coarticulation parameters, face
rigs, view presets) is a TOML file shipped inside its package and loadable either by *name*
(the file ``data/NAME.toml`` of that package) or by *path*.  Errors cite the file and the
dotted key, so a user can fix their own table from the message alone.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

from visemes.errors import LipstimError
from visemes.inputfiles import parse_guard, read_input


class DataTable:
    """A parsed TOML table with its origin, for error messages.

    Parameters
    ----------
    data : mapping
        The parsed TOML document.
    origin : str
        Where it came from (a file path, or ``package:data/NAME.toml``).
    """

    def __init__(self, data: Mapping[str, Any], origin: str):
        self.data = data
        self.origin = origin

    def error(self, key: str, problem: str) -> LipstimError:
        """A :class:`LipstimError` naming this file and ``key``."""
        return LipstimError(f"{self.origin}: key '{key}': {problem}")

    def number(
        self,
        table: Mapping[str, Any],
        key: str,
        where: str,
        lo: float | None = None,
        hi: float | None = None,
        default: float | None = None,
    ) -> float:
        """Read a finite number from ``table[key]``, checking ``lo <= value <= hi``."""
        dotted = f"{where}.{key}" if where else key
        if key not in table:
            if default is not None:
                return float(default)
            raise self.error(dotted, "missing; it must be a number")
        value = table[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(dotted, f"must be a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise self.error(dotted, f"must be finite, got {value!r}")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise self.error(dotted, f"{value:g} is outside the allowed range [{lo}, {hi}]")
        return value

    def section(self, key: str, where: str = "") -> Mapping[str, Any]:
        """Read a sub-table, which must exist."""
        table = self.data if not where else self._lookup(where)
        dotted = f"{where}.{key}" if where else key
        value = table.get(key)
        if not isinstance(value, Mapping):
            raise self.error(dotted, "missing or not a table")
        return value

    def _lookup(self, dotted: str) -> Mapping[str, Any]:
        node: Any = self.data
        for part in dotted.split("."):
            node = node[part]
        return node


def load_table(package: str, name_or_path: str | Path) -> DataTable:
    """Load a TOML table by name (shipped in ``package/data``) or by filesystem path.

    Parameters
    ----------
    package : str
        The package that ships the named tables, e.g. ``"visemes"``.
    name_or_path : str or Path
        A bare name such as ``"default"`` (no slash, no ``.toml``) or a path to a file.

    Raises
    ------
    LipstimError
        If the file does not exist, cannot be read, or is not valid TOML (with the line).
    """
    text_name = str(name_or_path)
    is_path = isinstance(name_or_path, Path) or "/" in text_name or text_name.endswith(".toml")
    if is_path:
        path = Path(name_or_path)
        origin = str(path)
        raw = read_input(path, "table")
    else:
        resource = resources.files(package).joinpath("data", f"{text_name}.toml")
        origin = f"{package}:data/{text_name}.toml"
        if not resource.is_file():
            names = sorted(
                p.name.removesuffix(".toml")
                for p in resources.files(package).joinpath("data").iterdir()
                if p.name.endswith(".toml")
            )
            raise LipstimError(
                f"no shipped table named '{text_name}' in {package}; valid names: "
                f"{', '.join(names)} (or give a path to a .toml file)"
            )
        raw = resource.read_bytes()
    try:
        with parse_guard(origin, "TOML"):
            data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise LipstimError(f"{origin}: not UTF-8 text; save the file as UTF-8") from None
    except tomllib.TOMLDecodeError as exc:
        raise LipstimError(f"{origin}: invalid TOML: {exc}") from None
    return DataTable(data, origin)
