"""The muscle package imports only numpy, scipy and the standard library, and of lipstim only
``visemes.errors`` (its errors are :class:`LipstimError` s; that module imports nothing): it
is the lowest stage of ``stimuli``."""

import ast
import subprocess
import sys
from pathlib import Path

PKG = Path(__file__).resolve().parents[3] / "stimuli" / "muscles"
ALLOWED = {"numpy", "scipy", "__future__"} | set(sys.stdlib_module_names)
FIRST_PARTY = {"visemes.errors"}  # a leaf: the standard library only


def test_only_numpy_scipy_stdlib():
    bad = []
    for path in sorted(PKG.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module or ""]
            else:
                continue
            bad += [f"{path.name}: {n}" for n in names
                    if n.split(".")[0] not in ALLOWED and n not in FIRST_PARTY]  # fmt: skip
    assert not bad, bad


def test_import_pulls_in_no_heavy_or_sibling_packages():
    code = (
        "import sys, stimuli.muscles; "
        "print(sorted({m.split('.')[0] for m in sys.modules} & "
        "{'matplotlib', 'trimesh', 'pyrender', 'OpenGL', 'coarticulation'}), "
        "sorted(m for m in sys.modules if m.startswith('visemes')))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=PKG.parents[1], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "[] ['visemes', 'visemes.errors']"
