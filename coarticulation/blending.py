"""Blending methods, registered by name and chosen with ``method=``.

:func:`make_tracks` runs the context parser (:mod:`coarticulation.context`) over the timed
segments, then the chosen method turns the per-segment shapes into :class:`Tracks` sampled at
exact frame times.  An unknown method or keyword is an error that lists the valid ones.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from fractions import Fraction
from pathlib import Path

from coarticulation import cohen_massaro1993, waters_parke
from coarticulation.context import parse_context
from coarticulation.rules import RuleSet, load_rules
from coarticulation.timebase import DEFAULT_FPS, frame_count, frame_times, parse_fps
from coarticulation.tracks import Tracks
from visemes.errors import LipstimError
from visemes.limits import check_utterance
from visemes.segments import SILENCE, Segment
from visemes.targets import TargetTable, load_targets

DEFAULT_METHOD = "waters-parke"


def methods() -> dict[str, tuple[Callable, tuple[str, ...]]]:
    """Registered methods: name -> (blend function, accepted keyword names)."""
    return {
        "waters-parke": (waters_parke.blend, waters_parke.PARAMS),
        "cohen-massaro-1993": (cohen_massaro1993.blend, cohen_massaro1993.PARAMS),
    }


def make_tracks(
    segments: list[Segment],
    fps: str | Fraction = DEFAULT_FPS,
    method: str = DEFAULT_METHOD,
    targets: TargetTable | None = None,
    rules: str | Path | RuleSet = "rules",
    **params,
) -> Tracks:
    """Timed segments -> :class:`Tracks` at ``fps``, covering the last segment's end.

    Parameters
    ----------
    segments : list of Segment, contiguous, in time order.
    fps : frame rate (``"30"``, ``"30000/1001"`` ...).
    method : a registered blending method (see :func:`methods`).
    targets : a target table (default: the shipped one).
    rules : a context rule table by name or path, or one already loaded (default: the
        shipped ``rules``).
    **params : the method's parameters (override its TOML defaults).

    The tracks' ``params`` record the method's parameters, the tables used, and every
    segment's target values, dominances and the rules that made them.
    """
    registry = methods()
    if method not in registry:
        raise LipstimError(f"unknown blending method '{method}'; valid: {', '.join(registry)}")
    check_utterance(segments)  # before any frame is made
    func, accepted = registry[method]
    unknown = sorted(set(params) - set(accepted))
    if unknown:
        raise LipstimError(
            f"method '{method}' has no parameter {', '.join(unknown)}; valid: {', '.join(accepted)}"
        )
    if not segments:
        raise LipstimError("no segments to make tracks from")
    fps = parse_fps(fps)
    targets = targets or load_targets()
    ruleset = rules if isinstance(rules, RuleSet) else load_rules(rules, targets)
    n = frame_count(segments[-1].end, fps)
    times = frame_times(n, fps)
    segments = list(segments)
    if segments[-1].symbol == SILENCE:
        # The lead-out silence runs to the end of the last frame, so the phonemes span
        # exactly the video: n / fps seconds (to the microsecond).
        last = segments[-1]
        segments[-1] = replace(last, end=max(last.end, round(float(n / fps), 6)))
    plan = parse_context(segments, targets, ruleset)
    values, used = func(plan, times, fps, **params)
    used = {
        **used,
        "targets": targets.origin,
        "rules": ruleset.origin,
        "segment_targets": plan.record(),
    }
    return Tracks(fps, plan.channel_names, values, segments, method, used)
