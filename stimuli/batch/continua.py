"""Continuum steps as batch factors: the ``[continuum]`` table and the ``step`` keys.

::

    [continuum]
    from = "b"                 # the first endpoint (shorthand or ARPAbet consonant)
    to = "d"                   # the second (leave it out to sweep one token)
    context = "a_a"            # optional: else each stimulus's vowel, v_v
    steps = 7                  # per axis: 7, or [5, 3] / "5x3" with a sweep
    spacing = "linear"         # or aperture, width, protrusion, jaw (the first axis)
    sweep = "lip_rounding=0:1" # optional, one or two (a list): NAME=LO:HI

    [factors]
    step = "all"               # or [1, 4, 7]; sweep_step / sweep2_step for sweep axes

The table is read as ``lipstim continuum FROM TO --context --steps --spacing --sweep`` reads
its arguments, with the same functions, and every value is checked when the design is read
(errors cite the file and ``continuum.KEY``).  Each axis has its step key: ``step`` for the
consonant axis (FROM to TO), then ``sweep_step`` and ``sweep2_step`` for the sweeps, in the
order written; every axis needs its key, as a factor (``"all"`` for every step) or a fixed
setting.  The steps are planned by :func:`stimuli.designs.sets.continuum.plan_continuum`, once per
vowel context and per fps, blending method, speaking rate and (for a metric spacing) face;
each stimulus is one planned step, rendered by :class:`stimuli.batch.recipes.ContinuumStep`.
Its id starts with the step's name (``aba-ada_s2``, the placeholder ``{continuum}``).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from stimuli.batch.params import STEP_KEYS
from visemes.datafiles import DataTable
from visemes.errors import LipstimError

SECTION = "continuum"
KEYS = ("from", "to", "context", "steps", "spacing", "sweep")


@dataclass(frozen=True)
class ContinuumDesign:
    """A checked ``[continuum]`` table: endpoints, context (None: from each vowel), step
    counts, spacing, sweeps (``NAME=LO:HI``), and the step key of each axis."""

    table: DataTable
    first: str
    second: str | None
    context: str | None
    counts: tuple[int, ...]
    spacing: str
    sweeps: tuple[str, ...]
    axis_keys: tuple[str, ...]
    plans: dict = field(default_factory=dict, compare=False)  # planned once per key

    @property
    def steps(self) -> dict[str, int]:
        """Step key -> that axis's count (what the ``step`` parsers check against)."""
        return dict(zip(self.axis_keys, self.counts, strict=True))

    def plan(self, context: str, settings):
        """The planned continuum in ``context`` for ``settings`` (cached): endpoints made
        with its fps, method and rate, spaced on its face for a metric spacing."""
        from stimuli.designs.sets.continuum import plan_continuum

        face = settings.face if self.spacing != "linear" else None
        key = (context, settings.fps, settings.method, settings.rate, face)
        if key not in self.plans:
            try:
                self.plans[key] = plan_continuum(
                    self.first, self.second, Path("."), settings, context=context,
                    steps=self.counts, spacing=self.spacing, sweeps=self.sweeps,
                )  # fmt: skip
            except LipstimError as exc:
                where = f"{SECTION}.spacing" if self.spacing != "linear" else SECTION
                raise self.table.error(where, f"in context {context}: {exc}") from None
        return self.plans[key]

    def recipe(self, values: Mapping[str, Any], settings):
        """(the step's :class:`~stimuli.batch.recipes.ContinuumStep`, its name) for one design
        row (``values``: its levels and fixed settings)."""
        from stimuli.batch.recipes import ContinuumStep

        context = self.context or f"{values.get('vowel', 'a')}_{values.get('vowel', 'a')}"
        plan = self.plan(context, settings)
        index = tuple(values[k] - 1 for k in self.axis_keys)
        step = next(s for s in plan.steps if s.index == index)
        return ContinuumStep(plan, step), step.name


def read_continuum(table: DataTable, section: Any) -> ContinuumDesign | None:
    """``[continuum]`` -> :class:`ContinuumDesign` (None without the table); every value is
    checked here, with errors that cite the file and key."""
    from coarticulation.rules import track_channels
    from stimuli.designs.sets.continuum import MAX_AXES, parse_steps
    from stimuli.designs.sets.continuum_spacing import spacings
    from stimuli.designs.sets.continuum_tracks import parse_context, parse_sweep, phoneme

    if section is None:
        return None
    if not isinstance(section, Mapping):
        raise table.error(SECTION, 'must be a table, e.g. [continuum] with from = "b", to = "d"')
    for key in section:
        if key not in KEYS:
            raise table.error(f"{SECTION}.{key}", f"unknown key; allowed: {', '.join(KEYS)}")

    def checked(key, func, *args):
        try:
            return func(*args)
        except LipstimError as exc:  # the library's messages name the command's options
            message = re.sub(r"--(sweep|steps|context|spacing) ", "", str(exc))
            raise table.error(f"{SECTION}.{key}", message) from None

    def text(key, required=False):
        value = section.get(key)
        if value is None and not required:
            return None
        if not isinstance(value, str) or not value.strip():
            raise table.error(f"{SECTION}.{key}", f"must be a string, got {value!r}")
        return value.strip()

    if "from" not in section:
        raise table.error(f"{SECTION}.from", 'missing: the first endpoint, e.g. from = "b"')
    first, second = text("from", True), text("to")
    a = checked("from", phoneme, first, False, "first consonant")
    if second is not None and checked("to", phoneme, second, False, "second consonant") == a:
        raise table.error(f"{SECTION}.to", f"is the same consonant as from ({first})")
    context = text("context")
    if context is not None:
        checked("context", parse_context, context)
    sweeps = section.get("sweep", [])
    sweeps = [sweeps] if isinstance(sweeps, str) else sweeps
    if not isinstance(sweeps, list) or not all(isinstance(s, str) for s in sweeps):
        raise table.error(
            f"{SECTION}.sweep", 'must be "NAME=LO:HI" or a list of them, e.g. "lip_rounding=0:1"'
        )
    channels = None
    for i, sweep in enumerate(sweeps):
        channels = channels or track_channels()
        if checked(f"sweep[{i}]", parse_sweep, sweep, channels).name in [
            parse_sweep(s, channels).name for s in sweeps[:i]
        ]:
            raise table.error(f"{SECTION}.sweep[{i}]", "sweeps the same dimension twice")
    n_axes = (second is not None) + len(sweeps)
    if n_axes == 0:
        raise table.error(
            SECTION, 'has one endpoint and no sweep: give to = "d" or sweep = "NAME=LO:HI"'
        )
    if n_axes > MAX_AXES:
        raise table.error(
            SECTION,
            f"has {n_axes} axes; a continuum has at most {MAX_AXES} (from, to and one sweep, or "
            "from and two sweeps)",
        )
    if "steps" not in section:
        raise table.error(f"{SECTION}.steps", "missing: the number of steps, e.g. steps = 7")
    steps = section["steps"]
    if isinstance(steps, bool) or not isinstance(steps, int | str | list):
        raise table.error(f"{SECTION}.steps", f'must be N, [N, M] or "NxM", got {steps!r}')
    if isinstance(steps, list) and not all(
        isinstance(v, int) and not isinstance(v, bool) for v in steps
    ):
        raise table.error(f"{SECTION}.steps", f"must be whole numbers, got {steps!r}")
    counts = checked("steps", parse_steps, steps, n_axes)
    spacing = section.get("spacing", "linear")
    valid = spacings()
    if spacing not in valid:
        raise table.error(
            f"{SECTION}.spacing", f"unknown spacing {spacing!r}; valid: {', '.join(valid)}"
        )
    axis_keys = (("step",) if second is not None else ()) + tuple(STEP_KEYS[1 : 1 + len(sweeps)])
    return ContinuumDesign(table, first, second, context, counts, spacing, tuple(sweeps), axis_keys)


def check_step_keys(table: DataTable, cd: ContinuumDesign | None, factors, fixed) -> None:
    """Each axis needs its step key (a factor or a setting); a step key of an axis the
    continuum does not have is refused by its parser already."""
    if cd is None:
        return
    for key, n in cd.steps.items():
        if key not in factors and key not in fixed:
            raise table.error(
                "factors",
                f'the continuum\'s axis needs {key}: write {key} = "all" (or a list of '
                f"steps 1..{n}) under [factors], or one step under [settings]",
            )
