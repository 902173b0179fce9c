"""The stimulus spec: one stimulus to make, immutable, as every command hands it to the runner.

A design file's row, a VCV token, a continuum step, a McGurk pair and ``lipstim say``'s one
utterance are all a :class:`StimulusSpec`: where its files go (``folder``/``id`` below the
output folder), what it says (``text``, or a ``recipe`` for stimuli that are more than a text:
:mod:`stimuli.batch.recipes`), how it is rendered (``settings``, a frozen
:class:`~stimuli.designs.pipeline.stimulus.Settings`) and what is made from the render (a degradation
chain).  :func:`stimuli.batch.runner.run_specs` renders any list of them; its render key
(:func:`stimuli.batch.key.render_key`) covers every field that determines the files' bytes.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from stimuli.designs.pipeline.stimulus import Settings


@dataclass(frozen=True)
class StimulusSpec:
    """One stimulus: where it goes, what it says and how it is rendered.

    ``annotation``: records a set adds to the stimulus's sidecar after rendering (a VCV
    token's ``design`` record: set, token, repetition); they name the stimulus's place in its
    set, change no rendered byte and are not in the render key: a kept stimulus whose sidecar
    holds other annotations gets them rewritten, without rendering.  ``copy_of``: the id of an
    earlier spec with the same text and settings whose files this one copies under its own
    names (identical repetitions; rendering is deterministic, so a copy is what a render would
    give).  ``legacy``: computes the key the previous version recorded in the sidecar's
    ``resume`` record, so a folder it wrote is kept without rendering again
    (:mod:`stimuli.batch.legacy`); called only for such a folder.
    """

    id: str
    folder: str  # POSIX path below the output folder, "" for the top
    text: str
    levels: dict[str, Any]  # the factor levels of this stimulus (design keys -> values)
    settings: Settings
    degradation: tuple = ()  # the Specs applied to the rendered video, in order; () for none
    condition: str | None = None  # the degradation level's name (None when undegraded)
    recipe: Any = None  # a continuum step, spoken token or McGurk pair (stimuli.batch.recipes)
    annotation: Mapping[str, Any] | None = None
    copy_of: str | None = None
    legacy: Callable[[], str] | None = field(default=None, compare=False, repr=False)

    @property
    def stem(self) -> str:
        """``folder/id`` (or ``id``): the output path without suffix, below the output folder."""
        return f"{self.folder}/{self.id}" if self.folder else self.id
