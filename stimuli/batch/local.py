"""Running a list of stimulus jobs on this machine, one after another, with progress.

Each stimulus's files are written atomically by the stages below, so an interrupted run
leaves only finished files (and hidden ``.partial-*`` names that are removed on failure).
"""

from __future__ import annotations

from collections.abc import Callable

from stimuli.designs.stimulus import Settings, render_stimulus
from stimuli.designs.vcv import Job
from stimuli.face.loader import load_face


def run_jobs(
    jobs: list[Job],
    settings: Settings,
    on_frame: Callable[[str, int, int], None] | None = None,
) -> list[dict]:
    """Render every job with one face and return their sidecars, in job order.

    ``on_frame(job_name, done, total)`` is called after every frame.
    """
    face = load_face(settings.face)
    sidecars = []
    for job in jobs:

        def progress(done, total, name=job.out.name):
            if on_frame:
                on_frame(name, done, total)

        sidecars.append(render_stimulus(job.text, job.out, settings, face=face, progress=progress))
    return sidecars
