"""The architecture is what the folder tree says: one-way imports, no import cycles (counting
imports deferred into functions, inside one layer, which the import-linter layers do not
forbid), small modules, no work at import time."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

from conftest import ROOT, run_lipstim, run_python


def test_import_linter_contracts_hold():
    exe = shutil.which("lint-imports") or str(ROOT / ".venv/bin/lint-imports")
    proc = subprocess.run([exe], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "5 kept, 0 broken" in proc.stdout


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


PACKAGES = ("visemes", "coarticulation", "stimuli")
MAX_LINES = 600  # lines a module may have: about one concept


def modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = path
    return out


def import_graph(mods: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> the first-party modules it imports anywhere in its text."""
    graph = defaultdict(set)
    for name, path in mods.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                graph[name].update(a.name for a in node.names if a.name in mods)
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:  # relative: from the module's own package upward
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join([*up, base] if base else up)
                for a in node.names:
                    full = f"{base}.{a.name}"
                    if full in mods:
                        graph[name].add(full)
                    elif base in mods:
                        graph[name].add(base)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iteratively)."""
    index, low, stack, on, found = {}, {}, [], set(), []
    counter = 0
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on.add(start)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        found.append(sorted(comp))
    return found


def test_the_cycle_finder_finds_a_cycle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(graph) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycles():
    mods = modules()
    assert "stimuli.face.loader" in mods and len(mods) > 100
    graph = import_graph(mods)
    assert "stimuli.face.assemble" in graph["stimuli.face.loader"]  # the graph is read
    assert cycles(graph) == []


def test_no_module_over_600_lines():
    long = {name: n for name, path in modules().items()
            if (n := len(path.read_text().splitlines())) > MAX_LINES}  # fmt: skip
    assert long == {}
