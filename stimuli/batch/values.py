"""What every design-value check shares: the error a value parser raises and the pattern a
file or folder name must match.  Both :mod:`stimuli.batch.params` and
:mod:`stimuli.batch.sources` check values with them (neither imports the other's caller)."""

from __future__ import annotations

import re

SAFE_PART = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+-]*$")  # a file or folder name


class Bad(ValueError):
    """A value that a parser rejects; the message says what is allowed."""
