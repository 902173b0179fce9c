"""From a design to work: input hashes, render groups and the tasks that make them.

A **group** is every stimulus of a design with the same input text and settings: they differ
only in their ``degradation`` level.  One task renders the group's stimulus once and derives
each degraded version from that render, so adding degradation levels costs no extra render.
The group's undegraded stimulus (its ``none`` level), if the design has one, is the
*source*: when it is finished and only degraded versions are left to make, the task carries
its files and the worker renders nothing.

Each stimulus's **input hash** covers everything its files depend on: its stem, input text,
every ``Settings`` field but the OpenGL platform, the face table's sha256, the audio file's
sha256, the sha256 of a blink table given by path (with natural blinks), the software
versions and, for a degraded version, its chain (every spec as checked), its level name,
the degradations table's sha256 and its source's stem.  A
continuum step, spoken token or McGurk pair adds its recipe's record
(:mod:`stimuli.batch.recipes`: the continuum's endpoints, spacing and every axis's alphas,
the step; the speech source, voice, espeak-ng version and landmarks table's sha256; the
pair, offset and alignment) and the sha256 of the files it reads (a recording's WAV and
TextGrid).  Keys are added only where used, so an undegraded, silent stimulus hashes as it
did before these existed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass

from stimuli.batch.design import Design, StimulusSpec
from stimuli.batch.folder import BatchFolder
from stimuli.batch.sources import degradations_table_sha256, file_sha256
from stimuli.batch.worker import Member, Task, face_digest

HASH_FORMAT = "lipstim-batch-input/1"


def input_hash(
    spec: StimulusSpec, digests: dict, versions: dict, source_stem: str | None = None
) -> str:
    """sha256 of everything that determines a stimulus's files.

    ``digests`` holds the sha256 of the face table (``face``), of the audio WAV (``audio``,
    None without audio), of a blink table given by path (``blink_table``, None for the
    shipped one or without blinks) and of the recipe's input files (``files``, path ->
    sha256);
    ``source_stem`` is the stem of the undegraded stimulus a
    degraded one is derived from (None if the design does not keep it).  The OpenGL platform
    choice (``gl``) is left out: it changes how, not what, is drawn (the default
    anti-aliasing is byte-identical on EGL and OSMesa).
    """
    settings = dataclasses.asdict(spec.settings)
    settings.pop("gl", None)
    payload = {
        "format": HASH_FORMAT,
        "stem": spec.stem,
        "text": spec.text,
        "settings": settings,
        "face_sha256": digests["face"],
        "software": versions,
    }
    if digests.get("audio") is not None:
        payload["audio_sha256"] = digests["audio"]
    if digests.get("blink_table") is not None:
        payload["blink_table_sha256"] = digests["blink_table"]
    if spec.recipe is not None:
        payload["recipe"] = spec.recipe.record()
        if digests.get("files"):
            payload["recipe_files_sha256"] = digests["files"]
    if spec.degradation:
        payload["degradation"] = {
            "chain": [str(s) for s in spec.degradation],
            "condition": spec.condition,
            "table_sha256": degradations_table_sha256(),
            "source_stem": source_stem,
        }
    blob = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=list)
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class Group:
    """Stimuli sharing one render: indices into ``design.stimuli``, in design order."""

    members: tuple[int, ...]
    source: int | None  # the undegraded one, if the design has it


def groups(design: Design) -> list[Group]:
    """The design's render groups, in the order of their first stimulus."""
    found: dict[str, list[int]] = {}
    for i, spec in enumerate(design.stimuli):
        settings = dataclasses.asdict(spec.settings)
        recipe = spec.recipe.record() if spec.recipe is not None else None
        key = json.dumps([spec.text, settings, recipe], sort_keys=True, default=list)
        found.setdefault(key, []).append(i)
    out = []
    for members in found.values():
        clean = [i for i in members if not design.stimuli[i].degradation]
        # two undegraded stimuli with the same settings (only their names differ): each is
        # its own render, and the degraded versions come from the first
        out.append(Group(tuple(i for i in members if i not in clean[1:]), (clean or [None])[0]))
        out += [Group((i,), i) for i in clean[1:]]
    out.sort(key=lambda g: g.members[0])
    return out


def input_digests(design: Design) -> list[dict]:
    """Per stimulus, the sha256 of its face table, audio file, blink table file and recipe's
    input files (each file read once)."""
    cache: dict[tuple[str, str], str] = {}

    def digest(kind: str, path: str) -> str:
        if (kind, path) not in cache:
            cache[kind, path] = face_digest(path) if kind == "face" else file_sha256(path)
        return cache[kind, path]

    out = []
    for spec in design.stimuli:
        s = spec.settings
        audio = str(s.audio) if s.audio is not None else None
        row = {"face": digest("face", s.face), "audio": digest("audio", audio) if audio else None}
        if s.blinks != "none" and ("/" in s.blink_table or s.blink_table.endswith(".toml")):
            row["blink_table"] = digest("file", s.blink_table)
        if spec.recipe is not None:
            row["files"] = {p: digest("file", p) for p in spec.recipe.input_files()}
        out.append(row)
    return out


def stimulus_hashes(design: Design, versions: dict) -> tuple[list[str], list[Group], list[dict]]:
    """(input hash per stimulus, render groups, input digests per stimulus)."""
    digests = input_digests(design)
    found = groups(design)
    hashes: list[str | None] = [None] * len(design.stimuli)
    for g in found:
        source_stem = design.stimuli[g.source].stem if g.source is not None else None
        for i in g.members:
            spec = design.stimuli[i]
            stem = source_stem if spec.degradation else None
            hashes[i] = input_hash(spec, digests[i], versions, stem)
    return hashes, found, digests


def source_files(folder: BatchFolder, spec: StimulusSpec) -> dict[str, bytes]:
    """A finished undegraded stimulus's video, sidecar, tracks and TextGrid, by name (what a
    degradation reads), from the output folder."""
    sidecar_path = folder.target(f"{spec.stem}.json")
    sidecar = json.loads(sidecar_path.read_bytes())
    names = [sidecar["files"][k] for k in ("video", "tracks", "textgrid") if k in sidecar["files"]]
    return {n: (sidecar_path.parent / n).read_bytes() for n in [*names, sidecar_path.name]}


def make_tasks(
    design: Design,
    versions: dict,
    todo: set[int],
    hashes: list[str],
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
        first = design.stimuli[make[0]]
        source = design.stimuli[g.source] if g.source is not None else None
        files = None
        if source is not None and g.source not in todo and folder is not None:
            files = source_files(folder, source)
        members = tuple(
            Member(
                design.stimuli[i].id,
                design.stimuli[i].stem,
                hashes[i],
                design.stimuli[i].degradation,
                design.stimuli[i].condition,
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
