"""Phone labels written by forced aligners and by hand (TextGrid intervals, segment lists).

A file's labels are read in one notation, decided once per file: **ARPAbet** if any label has
an ASCII capital or digit (IPA has neither: ``AA1``, ``B``, and ``QQ1`` is then reported as a
bad ARPAbet symbol) or if every label is an ARPAbet symbol in lower case (``aa1``, ``b``);
otherwise **IPA** (the Montreal Forced Aligner's ``english_mfa`` labels such as ``tʃ``, ``ɑː``,
``aj``, ``ɾ``, and lower-case ASCII such as ``a``).  Deciding per file keeps ``b`` and ``d``
from being read one way in one row and another way in the next.

Silence: an empty label and ``sil``, ``sp``, ``pau``, ``<sil>``, ``<p:>``, ``#``, ``_`` (any
case) are silence.  ``spn`` (MFA's "spoken noise": a word the aligner could not pronounce)
is reported separately, so that the caller can refuse it or read it as silence.

ARPAbet labels keep their stress digit; a vowel without one, and every IPA vowel (MFA's IPA
has no stress), has stress None (unknown).
"""

from __future__ import annotations

from visemes.errors import LipstimError
from visemes.notation import Phonemes, arpabet_token, from_ipa, is_arpabet_token
from visemes.segments import SILENCE

SILENCE_LABELS = frozenset({"", "sil", "sp", "pau", "<sil>", "<p:>", "#", "_", "silence"})
NOISE_LABELS = frozenset({"spn"})
SPN_POLICIES = ("error", "silence")


def is_silence_label(label: str) -> bool:
    """True for the silence labels listed in the module docstring."""
    return label.strip().lower() in SILENCE_LABELS


def is_noise_label(label: str) -> bool:
    """True for ``spn`` (spoken noise)."""
    return label.strip().lower() in NOISE_LABELS


class LabelReader:
    """Reads the labels of one file in the notation its labels share.

    Parameters
    ----------
    labels : iterable of str
        Every label of the tier or file (used only to choose the notation).
    """

    def __init__(self, labels):
        speech = [
            lab.strip() for lab in labels if not is_silence_label(lab) and not is_noise_label(lab)
        ]
        if any(any(c.isascii() and (c.isupper() or c.isdigit()) for c in lab) for lab in speech):
            self.notation = "arpabet"  # IPA has no capitals or digits
        elif all(all(is_arpabet_token(t) for t in lab.split()) for lab in speech):
            self.notation = "arpabet"
        else:
            self.notation = "ipa"

    def read(self, label: str, where: str) -> Phonemes:
        """``label`` -> ``[(symbol, stress), ...]``; silence gives ``[("sil", None)]``.

        ``where`` (file and line) starts the error message for an unknown symbol.
        """
        text = label.strip()
        if is_silence_label(text):
            return [(SILENCE, None)]
        if is_noise_label(text):
            raise LipstimError(f"{where}: 'spn' must be handled by the caller")
        if self.notation == "arpabet":
            try:
                return [arpabet_token(t) for t in text.split()]
            except LipstimError as exc:
                raise LipstimError(f"{where}: label '{text}': {exc}") from None
        return from_ipa(text, unmarked=None, where=f"{where}: label '{text}': ", label=True)
