"""The upper bounds on counts, durations and products, checked before any work starts.

Each is listed in ``docs/limits.md`` with what happens at it.  They are far above any
experiment's needs and below what would run for hours or exhaust memory on a workstation.
"""

from __future__ import annotations

from visemes.errors import LipstimError

#: The longest utterance (its last segment's end), seconds: an hour.
MAX_UTTERANCE_S = 3600.0
#: The most counterbalanced lists a set gets.
MAX_LISTS = 1000
#: The most steps on one continuum axis, and in a whole continuum.
MAX_STEPS_PER_AXIS = 101
MAX_STEPS = 1001
#: The most stimuli one design file makes (the product of its factors).
MAX_STIMULI = 100_000


def check_utterance(segments) -> None:
    """A one-line LipstimError if the last of ``segments`` (each with ``end`` in s) ends
    later than :data:`MAX_UTTERANCE_S` (or its end is not a number)."""
    end = max((float(s.end) for s in segments), default=0.0)
    if not end <= MAX_UTTERANCE_S:  # (NaN too)
        raise LipstimError(f"the utterance ends at {end:g} s, later than the {MAX_UTTERANCE_S:g} s "
                           "lipstim allows (docs/limits.md); split it into shorter stimuli")  # fmt: skip


def check_count(value: int, bound: int, what: str, how: str = "") -> int:
    """``value`` if it is at most ``bound``, else a one-line LipstimError that says the bound
    (and ``how`` to get past it, where that makes sense)."""
    if value > bound:
        more = f"; {how}" if how else ""
        raise LipstimError(f"{what} is {value}, more than the {bound} lipstim allows "
                           f"(docs/limits.md){more}")  # fmt: skip
    return value
