"""The context parser and its rule table: the shipped rules, the format, its errors."""

from __future__ import annotations

import re
import textwrap

import pytest

from coarticulation.blending import make_tracks
from coarticulation.context import parse_context
from coarticulation.rules import load_rules
from visemes.errors import LipstimError
from visemes.parse import segments_from_input
from visemes.targets import load_targets

REQUIRED = {
    "weak-consonant-takes-neighbours-lips",
    "rounding-spreads-forward",
    "bilabials-close",
    "labiodentals-keep-lip-teeth-contact",
    "sibilants-raise-jaw",
    "jaw-follows-vowel-height",
}


@pytest.fixture(scope="module")
def targets():
    return load_targets()


@pytest.fixture(scope="module")
def rules(targets):
    return load_rules("rules", targets)


def shape_of(text, symbol, targets, rules, which=0):
    plan = parse_context(segments_from_input(text), targets, rules)
    return [s for s in plan.shapes if s.segment.symbol == symbol][which]


def test_shipped_rules_cover_the_issue_each_with_a_rationale(rules):
    names = {r.name for r in rules.rules}
    assert REQUIRED <= names
    for r in rules.rules:
        assert len(r.why) > 40, r.name


def test_weak_consonant_anticipates_more_than_it_carries_over(targets, rules):
    # /k/'s lips: blend of the flanking vowels' own lip targets, 0.35 previous + 0.65 next
    # (the weights in rules.toml); /i/ spreads (risorius 0.7), /a/ a little (0.1).
    k = shape_of("a/k/i", "K", targets, rules)
    assert k.values["risorius_l"] == pytest.approx(0.35 * 0.1 + 0.65 * 0.7)
    k = shape_of("i/k/a", "K", targets, rules)
    assert k.values["risorius_l"] == pytest.approx(0.35 * 0.7 + 0.65 * 0.1)
    assert k.rules[0] == "weak-consonant-takes-neighbours-lips"
    assert k.dominance["orbicularis_oris"] == 0.5


def test_rounding_spreads_forward_across_a_cluster(targets, rules):
    # "stew": no vowel before, so the blend takes /u/'s lips (orbicularis 1.0), and the
    # rounding rule copies /u/ again with weight 0.5: 0.5 * 1.0 + 0.5 * 1.0 = 1.0.
    for sym in ("S", "T"):
        s = shape_of("s/t/u", sym, targets, rules)
        assert "rounding-spreads-forward" in s.rules
        assert s.values["orbicularis_oris"] == pytest.approx(1.0)
    # /a s t u/: blend 0.35 * 0 + 0.65 * 1.0, then halfway to 1.0.
    s = shape_of("a/s/t/u", "S", targets, rules)
    assert s.values["orbicularis_oris"] == pytest.approx(0.5 * 0.65 + 0.5 * 1.0)
    # Not before an unrounded vowel, and not across a silence.
    assert "rounding-spreads-forward" not in shape_of("s/t/a", "S", targets, rules).rules
    segs = segments_from_input("a/s")
    plan = parse_context(segs, targets, rules)
    assert all("rounding-spreads-forward" not in s.rules for s in plan.shapes)


def test_bilabials_close_whatever_follows(targets, rules):
    for text in ("a/b/a", "u/b/u", "i/m/i", "a/p/u"):
        sym = text.split("/")[1].upper()
        b = shape_of(text, sym, targets, rules)
        assert b.values["jaw_deg"] == 0.0 and b.dominance["jaw_deg"] == 1.0
        assert "bilabials-close" in b.rules
        assert "jaw-follows-vowel-height" not in b.rules
    # /w/ is bilabial but a glide: it is not closed.
    assert "bilabials-close" not in shape_of("a/w/a", "W", targets, rules).rules


def test_jaw_follows_vowel_height_and_sibilants_keep_theirs(targets, rules):
    # /k/ own jaw 4 deg: 0.5 * 4 + 0.25 * 14 + 0.25 * 14 between /a/s, with /i/ (3 deg) less.
    assert shape_of("a/k/a", "K", targets, rules).values["jaw_deg"] == pytest.approx(9.0)
    assert shape_of("i/k/i", "K", targets, rules).values["jaw_deg"] == pytest.approx(3.5)
    s = shape_of("a/s/a", "S", targets, rules)
    assert s.values["jaw_deg"] == targets["S"].values["jaw_deg"]
    assert s.dominance["jaw_deg"] == 1.0 and "jaw-follows-vowel-height" not in s.rules
    sh = shape_of("a/sh/a", "SH", targets, rules)
    assert sh.values["jaw_deg"] == targets["SH"].values["jaw_deg"]


def test_labiodentals_are_not_blended_away(targets, rules):
    f = shape_of("u/f/u", "F", targets, rules)
    assert {c: f.values[c] for c in targets.channel_names} == dict(targets["F"].values)
    assert f.dominance["orbicularis_oris"] == 1.0 and f.dominance["jaw_deg"] == 1.0


def test_vowels_and_silence_keep_their_own_targets(targets, rules):
    plan = parse_context(segments_from_input("a/k/u"), targets, rules)
    for s in plan.shapes:
        if s.segment.symbol in ("sil", "AA", "UW"):
            own = dict(targets[s.segment.symbol].values)
            assert {c: s.values[c] for c in own} == own
            assert s.rules == ()


def test_applied_rules_are_recorded_in_the_tracks(targets):
    tracks = make_tracks(segments_from_input("a/k/u"))
    assert tracks.params["rules"].endswith("rules.toml")
    k = [t for t in tracks.params["segment_targets"] if t["symbol"] == "K"][0]
    assert k["rules"][:2] == ["weak-consonant-takes-neighbours-lips", "rounding-spreads-forward"]
    assert set(k["values"]) == set(tracks.channels)


def write(tmp_path, body: str):
    p = tmp_path / "my-rules.toml"
    p.write_text(textwrap.dedent(body))
    return p


def test_extra_channels_come_from_the_rule_table(tmp_path, targets):
    p = write(
        tmp_path,
        """
        [channels.lip_funnel]
        neutral = 0.0
        min = 0.0
        max = 1.0
        unit = "activation"
        group = "funnel"
        dominance = 0.5

        [[rules]]
        name = "bilabials-funnel"
        why = "A test-only channel: a bilabial sets it."
        group = "funnel"
        when.cur = { place = "bilabial", kind = ["stop", "nasal"] }
        set = { lip_funnel = 1.0 }
        dominance = 1.0
        """,
    )
    rules = load_rules(p, targets)
    assert rules.channel_names == (*targets.channel_names, "lip_funnel")
    tracks = make_tracks(segments_from_input("a/b/a"), fps="100", rules=rules)
    assert tracks.channels[-1] == "lip_funnel"
    b = next(s for s in tracks.segments if s.symbol == "B")
    closure = tracks.channel("lip_funnel")
    inside = (tracks.times >= b.start) & (tracks.times <= b.end)
    assert (closure[inside] == 1.0).all()
    assert closure[0] == 0.0 and closure[-1] == 0.0
    # Only this table's rules ran: the jaw keeps /b/'s own target (0), no vowel-height blend.
    assert tracks.params["rules"] == str(p)


def test_not_means_not_all_of(tmp_path, targets):
    p = write(
        tmp_path,
        """
        [[rules]]
        name = "open-non-sibilant-fricatives"
        why = "A test rule: every fricative except the alveolar ones gets the jaw at 5."
        group = "jaw"
        when.cur = { kind = "fricative", not = { place = "alveolar" } }
        set = { jaw_deg = 5.0 }
        """,
    )
    rules = load_rules(p, targets)
    assert shape_of("a/f/a", "F", targets, rules).values["jaw_deg"] == 5.0
    assert shape_of("a/sh/a", "SH", targets, rules).values["jaw_deg"] == 5.0
    assert shape_of("a/s/a", "S", targets, rules).values["jaw_deg"] == 2.0
    assert shape_of("a/t/a", "T", targets, rules).values["jaw_deg"] == 3.0


def test_missing_sources_drop_out(tmp_path, targets):
    p = write(
        tmp_path,
        """
        [[rules]]
        name = "lips-from-previous-vowel"
        why = "A test rule: the lips are the previous vowel's, where there is one."
        group = "lips"
        when.cur = { symbol = "K" }
        blend = { prev_vowel = 1.0 }
        """,
    )
    rules = load_rules(p, targets)
    assert shape_of("k/u", "K", targets, rules).rules == ()  # no previous vowel: unchanged
    k = shape_of("u/k/a", "K", targets, rules)
    assert k.values["orbicularis_oris"] == 1.0 and k.rules == ("lips-from-previous-vowel",)


RULE = """
[[rules]]
name = "r"
why = "A rationale long enough to count as one sentence."
group = "lips"
when.cur = { place = "bilabial" }
dominance = 1.0
"""


@pytest.mark.parametrize(
    ("old", "new", "key", "message"),
    [
        ("when.cur", "when.after", "when.after", "unknown neighbour; valid: cur, prev, next"),
        ("place =", "manner =", "when.cur.manner", "unknown condition; valid: symbol, kind"),
        ('"bilabial"', '"labial"', "when.cur.place", "'labial' is not a place; valid: alveolar"),
        ('group = "lips"', 'group = "brows"', "group", "unknown group; valid: jaw, lips"),
        ('why = "A rationale long enough to count as one sentence."', "", "why", "rationale"),
        ("dominance = 1.0", "dominance = 2.0", "dominance", "outside the allowed range"),
        ("dominance = 1.0", "", "(r)", "does nothing; give an action"),
        ("dominance = 1.0", "blend = { after = 1.0 }", "blend.after", "unknown source"),
        ("dominance = 1.0", "set = { buccinator = 1.0 }", "set.buccinator", "not a channel"),
        ("dominance = 1.0", "set = { jaw_deg = 1.0 }", "set.jaw_deg", "not a channel"),
        ("dominance = 1.0", "copy = 'next'", "weight", "missing"),
        ("dominance = 1.0", "blend = { next = 1.0 }\nweight = 0.5", "weight", "only a copy"),
        ('group = "lips"', 'group = "lips"\nchannels = ["jaw_deg"]', "(r)", "exactly one of"),
        ('name = "r"', 'name = "r"\ncolour = 1', "colour", "unknown key"),
    ],
)
def test_rule_errors_name_the_file_and_key(tmp_path, targets, old, new, key, message):
    assert old in RULE
    p = write(tmp_path, RULE.replace(old, new, 1))
    with pytest.raises(LipstimError) as err:
        load_rules(p, targets)
    text = str(err.value)
    assert text.startswith(f"{p}: key 'rules[0]")
    assert key in text and message in text, text
    assert "\n" not in text


def test_table_level_errors(tmp_path, targets):
    p = write(tmp_path, RULE + RULE)
    with pytest.raises(LipstimError, match=re.escape("duplicate rule name")):
        load_rules(p, targets)
    p = write(tmp_path, "[colours]\nx = 1\n")
    with pytest.raises(LipstimError, match="key 'colours': unknown section"):
        load_rules(p, targets)
    p = write(tmp_path, "[channels.jaw_deg]\nneutral = 0\nmin = 0\nmax = 1\ngroup = 'jaw'\n")
    with pytest.raises(LipstimError, match="key 'channels.jaw_deg': already a channel"):
        load_rules(p, targets)
    p = write(tmp_path, "[channels.tongue_tip]\nneutral = 0\nmin = 0\nmax = 1\n")
    with pytest.raises(LipstimError, match="key 'channels.tongue_tip.group': missing"):
        load_rules(p, targets)
    with pytest.raises(LipstimError, match="no shipped table named 'nope' in coarticulation"):
        load_rules("nope", targets)
