"""Numbers spelled out as English words, the way an American talker reads them aloud.

Cardinals are read in full, without "and" (101 -> "one hundred one", 1987 -> "one thousand
nine hundred eighty seven"; write "nineteen eighty seven" yourself for a year).  Compound
tens are separate words ("forty two"), as CMUdict lists them.  Decimals are read digit by digit
after "point" (3.14 -> "three point one four"); ordinals 1st 2nd 3rd 4th ... become "first",
"second", "third", "fourth".
"""

from __future__ import annotations

import re
from types import MappingProxyType

from visemes.errors import LipstimError

_ONES = (
    "zero one two three four five six seven eight nine ten eleven twelve thirteen fourteen "
    "fifteen sixteen seventeen eighteen nineteen"
).split()
_TENS = "_ _ twenty thirty forty fifty sixty seventy eighty ninety".split()
_SCALES = ("", "thousand", "million", "billion", "trillion")
_ORDINAL_WORDS = MappingProxyType(
    {
        "one": "first",
        "two": "second",
        "three": "third",
        "five": "fifth",
        "eight": "eighth",
        "nine": "ninth",
        "twelve": "twelfth",
    }
)
MAX_NUMBER = 10**15 - 1
NUMBER_TOKEN = r"^(\d{1,3}(?:,\d{3})+|\d+)(?:\.(\d+))?$"
ORDINAL_TOKEN = r"^(\d+)(st|nd|rd|th)$"


def _below_thousand(n: int) -> list[str]:
    words = []
    hundreds, rest = divmod(n, 100)
    if hundreds:
        words += [_ONES[hundreds], "hundred"]
    if rest >= 20:
        tens, ones = divmod(rest, 10)
        words.append(_TENS[tens])
        if ones:
            words.append(_ONES[ones])
    elif rest or not words:
        words.append(_ONES[rest])
    return words


def int_to_words(n: int) -> list[str]:
    """A whole number as a list of English words.

    Parameters
    ----------
    n : int
        ``-MAX_NUMBER <= n <= MAX_NUMBER`` (below a quadrillion).

    Examples
    --------
    >>> int_to_words(42)
    ['forty', 'two']
    >>> int_to_words(1_000_001)
    ['one', 'million', 'one']
    """
    if isinstance(n, bool) or not isinstance(n, int):
        raise TypeError(f"expected an int, got {type(n).__name__}")
    if abs(n) > MAX_NUMBER:
        raise LipstimError(f"the number {n} is too large to read out; spell it out in words")
    if n < 0:
        return ["minus", *int_to_words(-n)]
    if n == 0:
        return ["zero"]
    groups = []
    while n:
        n, group = divmod(n, 1000)
        groups.append(group)
    words: list[str] = []
    for scale in range(len(groups) - 1, -1, -1):
        if groups[scale]:
            words += _below_thousand(groups[scale])
            if _SCALES[scale]:
                words.append(_SCALES[scale])
    return words


def ordinal_to_words(n: int) -> list[str]:
    """An ordinal (1 -> ``["first"]``, 21 -> ``["twenty", "first"]``, 100 -> ``["one",
    "hundredth"]``)."""
    words = int_to_words(n)
    last = words[-1]
    if last in _ORDINAL_WORDS:
        words[-1] = _ORDINAL_WORDS[last]
    elif last.endswith("y"):
        words[-1] = last[:-1] + "ieth"
    else:
        words[-1] = last + "th"
    return words


def number_token_to_words(token: str) -> list[str] | None:
    """Words for a number as written in text (``"42"``, ``"1,000"``, ``"3.5"``, ``"21st"``),
    or None if ``token`` is not one."""
    m = re.match(ORDINAL_TOKEN, token, re.IGNORECASE)
    if m:
        return ordinal_to_words(int(m.group(1)))
    m = re.match(NUMBER_TOKEN, token)
    if not m:
        return None
    words = int_to_words(int(m.group(1).replace(",", "")))
    if m.group(2):
        words.append("point")
        words += [_ONES[int(d)] for d in m.group(2)]
    return words
