"""ARPAbet <-> IPA: the convention of visemes/notation.py, checked against hand-written IPA."""

from __future__ import annotations

import itertools

import pytest

from visemes.errors import LipstimError
from visemes.inventory import load_inventory
from visemes.notation import format_arpabet, from_ipa, ipa_symbol, parse_arpabet, to_ipa

# The inventory's IPA, written out by hand (General American, CMUdict's 39 phonemes).
HAND_IPA = {
    "AA": "ɑ", "AE": "æ", "AH": "ʌ", "AO": "ɔ", "AW": "aʊ", "AY": "aɪ", "EH": "ɛ", "ER": "ɝ",
    "EY": "eɪ", "IH": "ɪ", "IY": "i", "OW": "oʊ", "OY": "ɔɪ", "UH": "ʊ", "UW": "u",
    "B": "b", "CH": "tʃ", "D": "d", "DH": "ð", "F": "f", "G": "ɡ", "HH": "h", "JH": "dʒ",
    "K": "k", "L": "l", "M": "m", "N": "n", "NG": "ŋ", "P": "p", "R": "ɹ", "S": "s",
    "SH": "ʃ", "T": "t", "TH": "θ", "V": "v", "W": "w", "Y": "j", "Z": "z", "ZH": "ʒ",
}  # fmt: skip


def _forms():
    """Every phoneme with every stress it can carry."""
    out = []
    for sym, ph in load_inventory().items():
        if sym == "sil":
            continue
        out += [(sym, s) for s in (0, 1, 2)] if ph.is_vowel else [(sym, None)]
    return out


@pytest.mark.parametrize("symbol", sorted(HAND_IPA))
def test_every_symbol_has_its_ipa(symbol):
    ph = load_inventory()[symbol]
    assert ph.ipa == HAND_IPA[symbol]
    if ph.is_vowel:
        expected_unstressed = {"AH": "ə", "ER": "ɚ"}.get(symbol, HAND_IPA[symbol])
        assert ipa_symbol(symbol, 1) == "ˈ" + HAND_IPA[symbol]
        assert ipa_symbol(symbol, 2) == "ˌ" + HAND_IPA[symbol]
        assert ipa_symbol(symbol, 0) == expected_unstressed
    else:
        assert ipa_symbol(symbol) == HAND_IPA[symbol]


@pytest.mark.parametrize(
    "form", _forms(), ids=lambda f: f"{f[0]}{f[1] if f[1] is not None else ''}"
)
def test_every_symbol_round_trips(form):
    assert from_ipa(to_ipa([form])) == [form]


def test_every_pair_of_symbols_round_trips():
    # 69 forms -> 4761 ordered pairs; the only ones that need a "." are listed by hand below.
    forms = _forms()
    dotted = set()
    for a, b in itertools.product(forms, forms):
        ipa = to_ipa([a, b])
        assert from_ipa(ipa) == [a, b], (a, b, ipa)
        if "." in ipa:
            dotted.add((a[0], b[0]))
    assert dotted == {("T", "SH"), ("D", "ZH"), ("AO", "IH"), ("AA", "IH"), ("AA", "UH"),
                      ("AH", "UH")}  # fmt: skip


def test_hand_written_words():
    assert to_ipa("S P IY1 CH") == "spˈitʃ"
    assert to_ipa("AH0 B AW1 T") == "əbˈaʊt"
    assert to_ipa("B ER1 D ER0") == "bˈɝdɚ"
    assert to_ipa("N AH1 T SH EH2 L") == "nˈʌt.ʃˌɛl"  # nutshell, not nu-CH-ell
    assert to_ipa("D R AO1 IH0 NG") == "dɹˈɔ.ɪŋ"  # drawing, not OY
    assert from_ipa("dɹˈɔ.ɪŋ") == parse_arpabet("D R AO1 IH0 NG")


def test_stress_mark_before_the_syllable_or_before_the_vowel():
    speech = [("S", None), ("P", None), ("IY", 1), ("CH", None)]
    assert from_ipa("ˈspiːtʃ") == speech  # IPA Handbook: mark at the syllable's start
    assert from_ipa("spˈiːtʃ") == speech  # espeak-ng: mark before the vowel
    assert from_ipa("/ˈspiːtʃ/") == speech
    assert from_ipa("[spˈi.tʃ]") == speech
    # lipreading: ˈlɪpˌɹidɪŋ -> L IH1 P R IY2 D IH0 NG; unmarked vowels are unstressed
    assert format_arpabet(from_ipa("ˈlɪpˌɹidɪŋ")) == "L IH1 P R IY2 D IH0 NG"


def test_variants_ties_and_diacritics():
    assert from_ipa("t͡ʃ") == [("CH", None)]
    assert from_ipa("d͡ʒ") == [("JH", None)]
    assert format_arpabet(from_ipa("ˈbʌʔn̩")) == "B AH1 T AH0 N"  # glottal stop, syllabic n
    assert format_arpabet(from_ipa("ˈsɪɾi")) == "S IH1 T IY0"  # flap as T (CMUdict "city")
    assert format_arpabet(from_ipa("ˈbɝdɚ")) == "B ER1 D ER0"
    assert format_arpabet(from_ipa("ˈbɜ˞d")) == "B ER1 D"
    assert format_arpabet(from_ipa("ˈtʰɑːp")) == "T AA1 P"  # aspiration and length dropped
    assert format_arpabet(from_ipa("ɡ")) == format_arpabet(from_ipa("g")) == "G"
    assert format_arpabet(from_ipa("ˈbɒθ")) == "B AA1 TH"
    assert format_arpabet(from_ipa("ɫ")) == "L"
    assert format_arpabet(from_ipa("ˈbɒtl̩")) == "B AA1 T AH0 L"
    assert format_arpabet(from_ipa("ɹ̩")) == "ER0"


def test_mfa_diphthong_labels_only_as_whole_labels():
    assert from_ipa("aj", unmarked=None, label=True) == [("AY", None)]
    assert from_ipa("ow", unmarked=None, label=True) == [("OW", None)]
    # In running IPA, "awa" is a + w + a (the VCV a/w/a), not a diphthong.
    assert from_ipa("awa") == [("AA", 0), ("W", None), ("AA", 0)]
    # A forced aligner's IPA has no stress: unknown, not unstressed.
    assert from_ipa("ɑ", unmarked=None, label=True) == [("AA", None)]


def test_ipa_errors_name_the_character_and_position():
    with pytest.raises(LipstimError, match=r"'ʘ' \(character 3 of 'spʘ'\) is not an IPA symbol"):
        from_ipa("spʘ")
    with pytest.raises(LipstimError, match=r"two stress marks \(characters 1 and 2"):
        from_ipa("ˈˌa")
    with pytest.raises(LipstimError, match=r"stress mark at character 3 of 'spˈ' has no vowel"):
        from_ipa("spˈ")
    with pytest.raises(LipstimError, match="no phonemes"):
        from_ipa(" . ")


def test_arpabet_validation():
    assert parse_arpabet("s p iy1 ch") == [("S", None), ("P", None), ("IY", 1), ("CH", None)]
    with pytest.raises(LipstimError, match=r"'QQ' \(position 2 of 'AA1 QQ'\) is not an ARPAbet"):
        parse_arpabet("AA1 QQ")
    with pytest.raises(LipstimError, match=r"'B1' \(position 1 of 'B1'\): only vowels"):
        parse_arpabet("B1")
    with pytest.raises(LipstimError, match="silence"):
        to_ipa([("sil", None)])
