"""Reading a user's input file, bounded: a regular file of at most a stated size, or a one-line
error naming it.

Every input a researcher names (TOML tables, TextGrids, segment files, tracks files) is read
through :func:`read_input`.  A FIFO, a device (``/dev/zero``) or a folder is refused before it
is opened, so nothing blocks or reads without end; a file over its kind's bound is refused
with the bound and the way past it.  :func:`parse_guard` turns the parsers' own limits (deep
nesting, numbers of thousands of digits) into the same kind of error.  The bounds are listed
in ``docs/limits.md``.
"""

from __future__ import annotations

import os
import stat
from contextlib import contextmanager
from pathlib import Path

from visemes.errors import LipstimError

MIB = 1024 * 1024
#: The largest input file of each kind, bytes.  An hour of 60 fps tracks with 40 channels is
#: about 150 MiB of CSV; a TextGrid of an hour's phones and words is a few MiB.
LIMITS = {
    "table": 8 * MIB,  # TOML: faces, rigs, talkers, designs, rules, targets
    "textgrid": 64 * MIB,
    "segments": 64 * MIB,
    "tracks": 512 * MIB,
}


def read_input(path: str | Path, kind: str) -> bytes:
    """The bytes of input file ``path`` of ``kind`` (a key of :data:`LIMITS`).

    Raises LipstimError (one line, naming the file) if it cannot be read, is not a regular
    file, or is larger than the kind's bound."""
    path = Path(path)
    limit = LIMITS[kind]
    try:
        st = os.stat(path)
    except OSError as exc:
        raise LipstimError(f"{path}: cannot read ({exc.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        what = "a folder" if stat.S_ISDIR(st.st_mode) else "a FIFO, socket or device"
        raise LipstimError(f"{path}: is {what}, not a file; give a regular file")
    if st.st_size > limit:
        raise LipstimError(
            f"{path}: {st.st_size / MIB:.1f} MiB is more than a {kind} file may be "
            f"({limit // MIB} MiB, docs/limits.md); split it"
        )
    try:
        with open(path, "rb") as fh:
            raw = fh.read(limit + 1)
    except OSError as exc:
        raise LipstimError(f"{path}: cannot read ({exc.strerror})") from None
    if len(raw) > limit:  # it grew after the check
        raise LipstimError(f"{path}: more than a {kind} file may be ({limit // MIB} MiB)")
    return raw


@contextmanager
def parse_guard(origin: str, what: str):
    """Inside it, a parser's RecursionError (nesting too deep) or ValueError from Python's
    integer-string limit becomes a one-line LipstimError naming ``origin``."""
    try:
        yield
    except RecursionError:
        raise LipstimError(f"{origin}: not valid {what}: nested too deeply") from None
    except ValueError as exc:
        if "digits" not in str(exc):
            raise
        raise LipstimError(f"{origin}: not valid {what}: a number with too many digits") from None
