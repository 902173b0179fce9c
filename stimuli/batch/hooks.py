"""What a finished batch hands on: the trial-list hook.

HOOK: after a batch in which every stimulus is finished, :func:`run_trial_list_hook` calls
``HOOK_MODULE.HOOK_FUNCTION(out_dir, sidecars, **options)``; by default that is
:func:`write_set_trial_lists` below, which hands the set to
:func:`stimuli.designs.quality.trials.write_trial_lists` (conditions.csv, timeline.json, stimuli.csv,
and ``lists = N`` counterbalanced lists with ``seed``).  ``sidecars`` is
the list of every stimulus's sidecar dict, in design order, each with one extra key
``"batch"``: ``{"id", "stem", "levels", "files"}`` (``stem`` and ``files`` relative to
``out_dir``), so a trial-list writer knows each stimulus's factor levels and paths.
``options`` is the design's ``[outputs.trial_lists]`` table, if it is a table.

The default writer adds the stimulus's ``id`` and one column per factor of the design (its
level, as written in the design: ``64x48`` for a size) to every CSV and to each jsPsych
trial's ``data``; the ``condition`` column is the degradation level (``intact`` for none).
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Callable
from pathlib import Path

HOOK_MODULE = "stimuli.batch.hooks"
HOOK_FUNCTION = "write_set_trial_lists"
DEFAULT_HOOK = ("stimuli.batch.hooks", "write_set_trial_lists")
TRIAL_LIST_OPTIONS = ("lists", "seed")


def level_text(value) -> str | int | float:
    """A factor level as a trial-list cell: ``[64, 48]`` -> ``64x48``, 1.5 -> 1.5."""
    if isinstance(value, list | tuple):
        return "x".join(map(str, value))
    return value


def write_set_trial_lists(out_dir: Path, sidecars: list[dict], **options) -> None:
    """The default hook: the set's trial lists, through :mod:`stimuli.designs.quality.trials`."""
    from stimuli.designs.quality.trials import load_stimulus, write_trial_lists
    from visemes.errors import LipstimError

    unknown = sorted(set(options) - set(TRIAL_LIST_OPTIONS))
    if unknown:
        raise LipstimError(
            f"outputs.trial_lists: unknown option {', '.join(unknown)}; "
            f"valid: {', '.join(TRIAL_LIST_OPTIONS)}"
        )
    stimuli = [load_stimulus(Path(out_dir) / f"{s['batch']['stem']}.json") for s in sidecars]
    columns = [
        {"id": s["batch"]["id"]} | {k: level_text(v) for k, v in s["batch"]["levels"].items()}
        for s in sidecars
    ]
    write_trial_lists(stimuli, out_dir, columns=columns, **options)


def trial_list_writer() -> Callable | None:
    """The trial-list writer, imported lazily, or None where this version has none."""
    try:
        spec = importlib.util.find_spec(HOOK_MODULE)
    except ModuleNotFoundError:
        return None
    if spec is None:
        return None
    return getattr(importlib.import_module(HOOK_MODULE), HOOK_FUNCTION, None)


def run_trial_list_hook(out_dir: Path, sidecars: list[dict], option: bool | dict) -> str:
    """Call the trial-list writer; returns what happened, for the report and summary."""
    if option is False:
        return "off (outputs.trial_lists = false)"
    writer = trial_list_writer()
    if writer is None:
        return f"not available in this version (no {HOOK_MODULE}.{HOOK_FUNCTION})"
    options = option if isinstance(option, dict) else {}
    writer(Path(out_dir), sidecars, **options)
    return "written"
