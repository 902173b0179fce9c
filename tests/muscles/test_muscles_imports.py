"""The muscle package imports only numpy, scipy and the standard library, and nothing else of
lipstim (it is the lowest stage of ``stimuli``)."""

import ast
import subprocess
import sys
from pathlib import Path

PKG = Path(__file__).resolve().parents[2] / "stimuli" / "muscles"
ALLOWED = {"numpy", "scipy", "__future__"} | set(sys.stdlib_module_names)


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
            bad += [f"{path.name}: {n}" for n in names if n.split(".")[0] not in ALLOWED]
    assert not bad, bad


def test_import_pulls_in_no_heavy_or_sibling_packages():
    code = (
        "import sys, stimuli.muscles; "
        "print(sorted({m.split('.')[0] for m in sys.modules} & "
        "{'matplotlib', 'trimesh', 'pyrender', 'OpenGL', 'coarticulation', 'visemes'}))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=PKG.parents[1], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "[]"
