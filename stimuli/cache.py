"""lipstim's disk cache of derived arrays: results that are slow to compute (or need a slow
import) and always the same for the same inputs.

The cache lives in ``$LIPSTIM_CACHE``, else ``$XDG_CACHE_HOME/lipstim``, else
``~/.cache/lipstim``, one folder per kind (``detail/`` for level-of-detail reductions,
``colour/`` for transfer tables).  An entry is one ``.npy`` file named by its key, which the
caller makes from every input of the computation (a hash, versions included).  A file that
cannot be read, or that its ``valid`` check rejects, is computed again and replaced; a
cache that cannot be written (full, read-only) is skipped.  Either way the result is the
same array, cached or not, and a partial file is never left under an entry's name.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np


def cache_root() -> Path:
    """``$LIPSTIM_CACHE``, else ``$XDG_CACHE_HOME/lipstim``, else ``~/.cache/lipstim``."""
    root = os.environ.get("LIPSTIM_CACHE")
    if not root:
        xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        root = str(Path(xdg) / "lipstim")
    return Path(root)


def cached_array(
    kind: str,
    key: str,
    compute: Callable[[], np.ndarray],
    valid: Callable[[np.ndarray], bool],
) -> np.ndarray:
    """``compute()`` through the disk cache entry ``KIND/KEY.npy`` (no pickles: plain
    arrays only).  ``valid(array)`` says whether a cached array may be used."""
    path = cache_root() / kind / f"{key}.npy"
    try:
        array = np.load(path, allow_pickle=False)
        if valid(array):
            return array
    except (OSError, ValueError):
        pass
    array = compute()
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            np.save(f, array, allow_pickle=False)
        os.replace(tmp, path)
    except OSError:  # full or read-only: no cache this time, and no partial file left
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
    return array
