"""VCV (a/b/a) stimulus sets: one stimulus per consonant x vowel."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from visemes.shorthand import parse_shorthand


@dataclass(frozen=True)
class Job:
    """One stimulus to render: its input text and output video path."""

    text: str
    out: Path


def vcv_jobs(consonants: list[str], vowels: list[str], out_dir: str | Path) -> list[Job]:
    """Jobs named ``aba.mp4`` (vowel, consonant, vowel in shorthand letters), in the order
    vowel-major, consonant-minor.  Each token is validated before anything renders."""
    out_dir = Path(out_dir)
    jobs = []
    for v in vowels:
        for c in consonants:
            text = f"{v}/{c}/{v}"
            parse_shorthand(text)  # raises a one-line error for an unknown letter
            jobs.append(Job(text, out_dir / f"{v}{c}{v}.mp4"))
    return jobs
