"""The architecture is what the folder tree says: one-way imports, no work at import time."""

from __future__ import annotations

import shutil
import subprocess
import sys

from conftest import ROOT, run_lipstim, run_python


def test_import_linter_contracts_hold():
    exe = shutil.which("lint-imports") or str(ROOT / ".venv/bin/lint-imports")
    proc = subprocess.run([exe], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "2 kept, 0 broken" in proc.stdout


def test_top_level_layout():
    for name in (
        "pyproject.toml",
        "README.md",
        "LICENSE",
        "run",
        ".ci/run",
        "requirements.lock",
        "visemes",
        "coarticulation",
        "stimuli",
        "tests",
        "docs",
        "benchmarks",
    ):
        assert (ROOT / name).exists(), name
    for stage in ("muscles", "face", "render", "encode", "designs", "batch", "cli"):
        assert (ROOT / "stimuli" / stage / "__init__.py").is_file(), stage


def test_importing_packages_loads_no_heavy_dependency():
    code = (
        "import sys, visemes, coarticulation, stimuli, stimuli.cli.main\n"
        "heavy = [m for m in ('OpenGL', 'pyrender', 'OpenImageIO', 'colour', 'av', 'praatio')"
        " if m in sys.modules]\n"
        "print(heavy)"
    )
    proc = run_python(code)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


def test_help_teaches_by_example():
    proc = run_lipstim("--help")
    assert proc.returncode == 0
    assert "lipstim say a/b/a -o out/aba.mp4" in proc.stdout
    for cmd in ("say", "demo", "phonemes", "tracks", "doctor"):
        sub = run_lipstim(cmd, "--help")
        assert sub.returncode == 0, cmd
        assert "example" in sub.stdout, cmd


def test_python_m_stimuli_is_the_command():
    proc = subprocess.run(
        [sys.executable, "-m", "stimuli", "--version"], capture_output=True, text=True
    )
    assert proc.returncode == 0 and proc.stdout.startswith("lipstim ")
