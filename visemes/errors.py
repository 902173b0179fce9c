"""The one exception type for user errors, shared by every stage.

A :class:`LipstimError` carries a one-line message that says what is wrong, where (file,
line, key or position) and how to fix it.  The command line prints it without a traceback
and exits with status 1.  It lives in ``visemes`` because that is the most upstream package:
every other stage may import it without breaking the one-way import rule.
"""

from __future__ import annotations


class LipstimError(Exception):
    """A problem with the user's input or environment, reported in one line."""
