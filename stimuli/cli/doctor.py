"""``lipstim doctor``: what a user needs to know when something is wrong."""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from importlib import metadata


def _gl_report(backend: str) -> tuple[bool, str]:
    """Create a real context in a child process (a process binds one GL platform)."""
    code = (
        "from stimuli.render.renderer import FaceRenderer\n"
        "from stimuli.face.mesh import Part\n"
        "import numpy as np\n"
        "p = Part('t', np.array([[0,0,0],[10,0,0],[0,10,0]],float), np.array([[0,1,2]]),"
        " np.ones((3,3))*0.5, {})\n"
        f"r = FaceRenderer({{'t': p}}, size=(32, 32), backend='{backend}')\n"
        "print(r.gl_renderer, '|', r.gl_version)\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("PYOPENGL_PLATFORM", "LIPSTIM_GL")}
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    if proc.returncode == 0:
        return True, proc.stdout.strip().splitlines()[-1]
    lines = (proc.stderr or proc.stdout).strip().splitlines()
    return False, lines[-1] if lines else f"exit status {proc.returncode}"


def run_doctor(print_line) -> int:
    """Print the report; returns 0 if everything needed works, else 1."""
    from stimuli.render.platform import choose_backend, egl_probe, osmesa_probe

    problems = []
    print_line(f"python      {sys.version.split()[0]} ({sys.executable})")
    from stimuli.designs.pipeline.sidecar import PACKAGES

    for name in (p for p in PACKAGES if p != "lipstim"):
        try:
            version = metadata.version(name)
        except metadata.PackageNotFoundError:
            version = "MISSING"
            problems.append(f"Python package {name} is missing: run ./run setup")
        print_line(f"{name:<15} {version}")

    print_line("")
    print_line(
        f"OpenGL backends (override with --gl or $LIPSTIM_GL; now: {os.environ.get('LIPSTIM_GL', 'auto')})"
    )
    for backend, probe in (("egl", egl_probe), ("osmesa", osmesa_probe)):
        reason = probe()
        if reason is None:
            ok, detail = _gl_report(backend)
        else:
            ok, detail = False, reason
        print_line(f"  {backend:<7} {'ok' if ok else 'UNAVAILABLE'}: {detail}")
        if not ok:
            problems.append(f"{backend}: {detail}")
    try:
        env_backup = os.environ.get("PYOPENGL_PLATFORM")
        auto = None if "OpenGL" in sys.modules else _auto_choice(choose_backend, env_backup)
        print_line(f"  auto    -> {auto or 'n/a'}")
    except Exception as exc:  # reported, not raised: doctor must always finish
        print_line(f"  auto    -> none ({exc})")

    print_line("")
    try:
        from stimuli.encode.ffmpeg import ffmpeg_exe, ffmpeg_version

        exe = ffmpeg_exe()
        encoders = subprocess.run(
            [exe, "-hide_banner", "-encoders"], capture_output=True, text=True
        ).stdout
        has_x264 = " libx264 " in encoders
        print_line(f"ffmpeg      {ffmpeg_version()}")
        print_line(f"            {exe}")
        print_line(f"  libx264   {'ok' if has_x264 else 'MISSING'}")
        if not has_x264:
            problems.append("the ffmpeg binary has no libx264 encoder")
        for name, use in (("libvpx-vp9", "--webm video"), ("libopus", "--webm audio")):
            found = f" {name} " in encoders
            print_line(f"  {name:<9} {'ok' if found else 'MISSING (' + use + ' unavailable)'}")
    except Exception as exc:
        print_line(f"ffmpeg      MISSING ({exc})")
        problems.append("ffmpeg: run ./run setup")

    espeak = shutil.which("espeak-ng")
    if espeak:
        ver = subprocess.run([espeak, "--version"], capture_output=True, text=True).stdout.strip()
        print_line(f"espeak-ng   {ver}")
    else:
        print_line("espeak-ng   MISSING (apt-get install espeak-ng)")
        problems.append("espeak-ng is missing: apt-get install espeak-ng")
    mbrola = shutil.which("mbrola")
    print_line(
        f"mbrola      {'found: ' + mbrola if mbrola else 'not installed (optional; see docs/setup.md)'}"
    )

    print_line("")
    if problems:
        print_line(f"{len(problems)} problem(s):")
        for p in problems:
            print_line(f"  - {p}")
        return 1
    print_line("everything lipstim needs is working")
    return 0


def _auto_choice(choose_backend, previous):
    chosen = choose_backend("auto")
    # doctor only reports the choice; do not leave this process bound to it.
    if previous is None:
        os.environ.pop("PYOPENGL_PLATFORM", None)
    else:
        os.environ["PYOPENGL_PLATFORM"] = previous
    return chosen


def add_parsers(sub, common) -> dict:
    """Add ``doctor`` to ``sub``; return name -> handler."""
    sub.add_parser(
        "doctor",
        parents=[common],
        help="check the installation",
        description="Report the OpenGL backends and renderer, ffmpeg and its encoder, espeak-ng "
        "and the key package versions, and say how to fix what is missing.",
        epilog="example:\n  lipstim doctor\n  LIPSTIM_GL=osmesa lipstim doctor",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    return {"doctor": _doctor}


def _doctor(args) -> int:
    status = run_doctor(print)
    if status:  # the report (stdout) lists the problems; one line on stderr says it failed
        print(
            "lipstim: error: lipstim is not ready; see the problems listed above", file=sys.stderr
        )
    return status
