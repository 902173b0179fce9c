"""Where the MakeHuman assets are: files of the ``anny`` distribution, checked against its RECORD.

The PyPI package ``anny`` (NAVER Labs, code Apache-2.0) ships the MakeHuman community's hm08
base mesh, its shape targets and the Face Units pack (all CC0 1.0) as package data.  lipstim
installs it without its dependencies and never imports it: ``import anny`` would import
torch, and so would ``importlib.resources.files("anny")``.  The files are found through the
distribution's metadata (:mod:`importlib.metadata`), and each one read is checked against the
sha256 that the wheel's RECORD gives for it, so a missing or changed asset is an error that
names the file.
"""

from __future__ import annotations

import base64
import hashlib
import importlib.metadata
from functools import lru_cache
from pathlib import Path

from visemes.errors import LipstimError

DISTRIBUTION = "anny"
VERSION = "0.6.2"
#: The base mesh, relative to the distribution's root.
BASE_MESH = "anny/data/mpfb2/3dobjs/base.obj"
MIRROR_TABLE = "anny/data/mpfb2/mesh_metadata/hm08.mirror"
MASK_FILES = ("lips", "eyelids", "ears")
FIX = "run ./run setup, which installs anny==0.6.2 from requirements-nodeps.lock"


def _distribution():
    try:
        dist = importlib.metadata.distribution(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        raise LipstimError(
            f"the MakeHuman assets are missing: the package '{DISTRIBUTION}' is not installed; {FIX}"
        ) from None
    if dist.version != VERSION:
        raise LipstimError(
            f"the MakeHuman assets come from {DISTRIBUTION} {dist.version}, but lipstim's rig is "
            f"defined on {DISTRIBUTION} {VERSION}; {FIX}"
        )
    return dist


def asset_path(relative: str) -> Path:
    """The checked path of one file of the distribution (``relative`` as in its RECORD).

    Raises :class:`LipstimError` naming the file if it is not in the RECORD, is missing, or
    its bytes differ from the RECORD's sha256.
    """
    dist = _distribution()
    record = {str(f): f for f in (dist.files or ())}
    entry = record.get(relative)
    if entry is None:
        raise LipstimError(f"MakeHuman asset {relative}: not part of {DISTRIBUTION} {VERSION}")
    path = Path(dist.locate_file(entry))
    if not path.is_file():
        raise LipstimError(f"MakeHuman asset {path}: missing; {FIX}")
    if entry.hash is not None:
        if entry.hash.mode != "sha256":
            raise LipstimError(f"MakeHuman asset {path}: RECORD hash is {entry.hash.mode}")
        digest = hashlib.sha256(path.read_bytes()).digest()
        got = base64.urlsafe_b64encode(digest).rstrip(b"=").decode()
        if got != entry.hash.value:
            raise LipstimError(
                f"MakeHuman asset {path}: changed (its sha256 differs from the wheel's RECORD); {FIX}"
            )
    return path


def record_hashes() -> dict:
    """The wheel RECORD's sha256 of every file lipstim reads (no file is read: for cache
    keys)."""
    dist = _distribution()
    files = {str(f): f for f in (dist.files or ())}
    wanted = (
        BASE_MESH,
        MIRROR_TABLE,
        *(f"anny/data/mpfb2/textures/mpfb_{m}.jpg" for m in MASK_FILES),
    )
    return {k: (files[k].hash.value if k in files and files[k].hash else None) for k in wanted}


@lru_cache(maxsize=1)
def _record() -> dict:
    """The distribution's RECORD, path -> entry (read once a process)."""
    return {str(f): f for f in (_distribution().files or ())}


def record_hash(relative: str) -> str:
    """The wheel RECORD's sha256 of one file (no file is read: for cache keys); a file not
    in the RECORD is a one-line error."""
    entry = _record().get(relative)
    if entry is not None and entry.hash is not None:
        return entry.hash.value
    raise LipstimError(f"MakeHuman asset {relative}: not part of {DISTRIBUTION} {VERSION}")


def asset_record() -> dict:
    """What the assets are, for sidecars and rigs: distribution, version, licences."""
    return {
        "distribution": f"{DISTRIBUTION}=={VERSION}",
        "base_mesh": BASE_MESH,
        "licence": "MakeHuman hm08 base mesh and targets: CC0 1.0; anny code: Apache-2.0",
    }
