"""From specs to work: render groups and the tasks that make them.

A **group** is every stimulus with the same input text, settings and recipe: they differ only
in their ``degradation`` level, or are copies (``copy_of``) of the first.  One task renders
the group's stimulus once and derives each degraded version and each copy from that render,
so adding degradation levels or identical repetitions costs no extra render.  The group's
undegraded stimulus (its ``none`` level), if there is one, is the *source*: when it is
finished and only degraded versions or copies are left to make, the task carries its files
and the worker renders nothing.  Each stimulus's key is :func:`stimuli.batch.key.render_key`.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from dataclasses import dataclass

from stimuli.batch.folder import BatchFolder
from stimuli.batch.key import input_digests, render_key
from stimuli.batch.spec import StimulusSpec
from stimuli.batch.worker import Member, Task


@dataclass(frozen=True)
class Group:
    """Stimuli sharing one render: indices into the specs, in their order."""

    members: tuple[int, ...]
    source: int | None  # the undegraded one, if there is one


def groups(specs: Sequence[StimulusSpec]) -> list[Group]:
    """The render groups, in the order of their first stimulus."""
    found: dict[str, list[int]] = {}
    for i, spec in enumerate(specs):
        settings = dataclasses.asdict(spec.settings)
        recipe = spec.recipe.record() if spec.recipe is not None else None
        key = json.dumps([spec.text, settings, recipe], sort_keys=True, default=str)
        found.setdefault(key, []).append(i)
    out = []
    for members in found.values():
        clean = [i for i in members if not specs[i].degradation]
        first = (clean or [None])[0]
        first_id = specs[first].id if first is not None else None
        copies = {i for i in clean[1:] if specs[i].copy_of is not None}
        for i in copies:
            if specs[i].copy_of != first_id:
                raise ValueError(f"{specs[i].id} copies {specs[i].copy_of}, not {first_id}")
        # two undegraded stimuli with the same settings that are not copies (only their names
        # differ): each is its own render, and the degraded versions come from the first
        alone = [i for i in clean[1:] if i not in copies]
        out.append(Group(tuple(i for i in members if i not in alone), first))
        out += [Group((i,), i) for i in alone]
    out.sort(key=lambda g: g.members[0])
    return out


def stimulus_keys(
    specs: Sequence[StimulusSpec], versions: dict
) -> tuple[list[str], list[Group], list[dict]]:
    """(render key per stimulus, render groups, input digests per stimulus)."""
    digests = input_digests(list(specs))
    found = groups(specs)
    keys: list[str | None] = [None] * len(specs)
    for g in found:
        source_stem = specs[g.source].stem if g.source is not None else None
        for i in g.members:
            stem = source_stem if specs[i].degradation else None
            keys[i] = render_key(specs[i], digests[i], versions, stem)
    return keys, found, digests


def source_files(folder: BatchFolder, spec: StimulusSpec) -> dict[str, bytes]:
    """A finished undegraded stimulus's files (video, WebM, tracks, TextGrid, audio: its
    sidecar's ``files``, not its frames), with the sidecar, by name (what a degradation or a
    copy reads), from the output folder."""
    sidecar_path = folder.target(f"{spec.stem}.json")
    sidecar = json.loads(sidecar_path.read_bytes())
    names = list(sidecar["files"].values())
    return {n: (sidecar_path.parent / n).read_bytes() for n in [*names, sidecar_path.name]}


def make_tasks(
    specs: Sequence[StimulusSpec],
    versions: dict,
    todo: set[int],
    keys: list[str],
    found: list[Group],
    digests: list[dict],
    folder: BatchFolder | None = None,
    gl: str | None = None,
    staging: str | None = None,
) -> list[tuple[Task, list[int]]]:
    """One task per group with a stimulus in ``todo`` (indices), with the indices it makes.

    A group whose source is finished (not in ``todo``) gets the source's files from
    ``folder`` instead of a render."""
    tasks = []
    for g in found:
        make = [i for i in g.members if i in todo]
        if not make:
            continue
        first = specs[make[0]]
        source = specs[g.source] if g.source is not None else None
        files = None
        if source is not None and g.source not in todo and folder is not None:
            files = source_files(folder, source)
        members = tuple(
            Member(
                specs[i].id,
                specs[i].stem,
                keys[i],
                specs[i].degradation,
                specs[i].condition,
                dict(specs[i].annotation) if specs[i].annotation else None,
                specs[i].copy_of is not None and not specs[i].degradation,
            )
            for i in make
        )
        task = Task(
            id=first.id,
            text=first.text,
            settings=dataclasses.replace(first.settings, gl=gl),
            members=members,
            digests=digests[make[0]],
            versions=versions,
            source_stem=source.stem if source is not None else None,
            source_files=files,
            staging=staging,
            recipe=first.recipe,
        )
        tasks.append((task, make))
    return tasks
