"""Blending methods, registered by name and chosen with ``method=``.

Every method takes timed segments and a target table and returns :class:`Tracks` sampled at
exact frame times.  An unknown method or keyword is an error that lists the valid ones.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from fractions import Fraction

from coarticulation import waters_parke
from coarticulation.timebase import frame_count, frame_times, parse_fps
from coarticulation.tracks import Tracks
from visemes.errors import LipstimError
from visemes.segments import SILENCE, Segment
from visemes.targets import TargetTable, load_targets


def methods() -> dict[str, tuple[Callable, tuple[str, ...]]]:
    """Registered methods: name -> (blend function, accepted keyword names)."""
    return {"waters-parke": (waters_parke.blend, waters_parke.PARAMS)}


def make_tracks(
    segments: list[Segment],
    fps: str | Fraction = "30",
    method: str = "waters-parke",
    targets: TargetTable | None = None,
    **params,
) -> Tracks:
    """Timed segments -> :class:`Tracks` at ``fps``, covering the last segment's end.

    Parameters
    ----------
    segments : list of Segment, contiguous, in time order.
    fps : frame rate (``"30"``, ``"30000/1001"`` ...).
    method : a registered blending method (see :func:`methods`).
    targets : a target table (default: the shipped one).
    **params : the method's parameters (override its TOML defaults).
    """
    registry = methods()
    if method not in registry:
        raise LipstimError(f"unknown blending method '{method}'; valid: {', '.join(registry)}")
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
    n = frame_count(segments[-1].end, fps)
    times = frame_times(n, fps)
    segments = list(segments)
    if segments[-1].symbol == SILENCE:
        # The lead-out silence runs to the end of the last frame, so the phonemes span
        # exactly the video: n / fps seconds (to the microsecond).
        last = segments[-1]
        segments[-1] = replace(last, end=max(last.end, round(float(n / fps), 6)))
    values, used = func(segments, targets, times, fps, **params)
    used = {"targets": targets.origin, **used}
    return Tracks(fps, targets.channel_names, values, segments, method, used)
