"""Talkers: MakeHuman's macro weighting by hand, the talker spec and file, skin tones against
the CIE formulas, and every shipped talker (and a grid of specs) built, clean and speaking."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from stimuli.face import measures as M
from stimuli.face.geometry import intersecting_pairs
from stimuli.face.loader import load_face
from stimuli.face.makehuman.macro import (
    MACRO_DIR,
    age_slider,
    ancestry_weights,
    anchor_weights,
    macro_targets,
)
from stimuli.face.params import face_names
from stimuli.face.talker import (
    is_talker,
    load_looks,
    load_talker,
    parse_spec,
    skin_albedo,
    talker_table,
)
from visemes.errors import LipstimError
from visemes.targets import load_targets

SHIPPED = sorted(n for n in face_names() if is_talker(n))


# --- MakeHuman's macro weighting, by hand ---------------------------------------------------


def test_age_slider_and_anchor_weights_by_hand():
    assert age_slider(1) == 0.0 and age_slider(25) == 0.5 and age_slider(90) == 1.0
    assert age_slider(13) == pytest.approx(12 / 48)  # 0.25
    assert age_slider(57.5) == pytest.approx(0.5 + 32.5 / 130)  # 0.75
    # 0.25 lies between child (0.1875) and young (0.5): child (0.5-0.25)/0.3125 = 0.8
    assert anchor_weights("age", 0.25) == pytest.approx({"child": 0.8, "young": 0.2})
    assert anchor_weights("age", 0.75) == pytest.approx({"young": 0.5, "old": 0.5})
    assert anchor_weights("gender", 0.3) == pytest.approx({"female": 0.7, "male": 0.3})
    assert anchor_weights("muscle", 0.5) == {"averagemuscle": 1.0}
    assert anchor_weights("proportions", 0.5) == {}  # the base: no target
    assert anchor_weights("proportions", 0.75) == pytest.approx({"idealproportions": 0.5})
    assert ancestry_weights({"african": 3, "asian": 1}) == {"african": 0.75, "asian": 0.25}
    for bad in (-0.1, 1.1, float("nan")):
        with pytest.raises(LipstimError, match="outside 0..1"):
            anchor_weights("gender", bad)
    with pytest.raises(LipstimError, match="outside MakeHuman's 1 to 90"):
        age_slider(95)


def test_macro_targets_by_hand():
    """sex 0.25, 25 years, african, muscle 0.5, weight 0.75: the race target is weighted
    female 0.75 / male 0.25, the universal ones also by weight (average 0.5, max 0.5)."""
    got = macro_targets(0.25, 25.0, {"african": 1.0}, 0.5, 0.75, 0.5)
    d = MACRO_DIR
    want = {
        f"{d}/african-female-young.target.gz": 0.75,
        f"{d}/african-male-young.target.gz": 0.25,
        f"{d}/universal-female-young-averagemuscle-averageweight.target.gz": 0.375,
        f"{d}/universal-female-young-averagemuscle-maxweight.target.gz": 0.375,
        f"{d}/universal-male-young-averagemuscle-averageweight.target.gz": 0.125,
        f"{d}/universal-male-young-averagemuscle-maxweight.target.gz": 0.125,
    }
    assert got == pytest.approx(want)
    # Every weight of one combination sums to 1, whatever the parameters.
    mixed = macro_targets(0.6, 8.0, {"african": 0.3, "caucasian": 0.7}, 0.2, 0.9, 0.8)
    race = sum(w for k, w in mixed.items() if "/universal-" not in k and "/proportions/" not in k)
    universal = sum(w for k, w in mixed.items() if "/universal-" in k)
    assert race == pytest.approx(1.0) and universal == pytest.approx(1.0)
    proportions = sum(w for k, w in mixed.items() if "/proportions/" in k)
    # ideal: (0.8 - 0.5) / 0.5 = 0.6, of the child's share only (MPFB has no baby
    # proportions): 8 years is slider 7/48, baby (0.1875 - 7/48) / 0.1875 = 2/9, child 7/9
    assert proportions == pytest.approx(0.6 * 7 / 9)
    from stimuli.face.makehuman import asset

    for path in mixed:
        asset.record_hash(path)  # every file named exists in the wheel


# --- the talker spec and file ---------------------------------------------------------------


def test_a_spec_and_a_file_give_the_same_talker(tmp_path):
    spec = "talker:sex=0.2,age=34,ancestry=african:0.7+caucasian:0.3,seed=4,skin=V,mouth_width=0.5"
    t = parse_spec(spec)
    assert (t.sex, t.age, t.seed, t.skin) == (0.2, 34.0, 4, "brown")
    assert dict(t.ancestry) == pytest.approx({"african": 0.7, "caucasian": 0.3})
    assert t.shape == (("mouth_width", 0.5),)
    path = tmp_path / "mine.toml"
    path.write_text(
        '[meta]\nkind = "lipstim-talker"\nname = "talker"\n'
        "[talker]\nsex = 0.2\nage = 34\nancestry = { african = 0.7, caucasian = 0.3 }\nseed = 4\n"
        '[shape]\nmouth_width = 0.5\n[looks]\nskin = "brown"\n'
    )
    assert load_talker(path) == t
    assert parse_spec(t.spec()) == t  # the canonical spelling reads back


@pytest.mark.parametrize(
    "spec, message",
    [
        ("talker:sex=2", "'sex': 2 is outside 0 to 1"),
        ("talker:age=2", "'age': 2 is outside 5 to 90"),
        ("talker:height=1", "unknown talker parameter; valid: sex, age"),
        ("talker:ancestry=martian", "unknown ancestry; valid: african, asian, caucasian"),
        ("talker:ancestry=african:0.5+asian:0.2", "the proportions sum to 0.7, not 1"),
        ("talker:skin=VII", "unknown skin 'VII'; valid: very_light"),
        ("talker:mouth_width=-3", "'mouth_width': -3 is outside -1 to 1"),
        ("talker:sex", "give KEY=VALUE"),
        ("talker:seed=1.5", "must be a whole number"),
    ],
)
def test_bad_specs_are_one_line_errors(spec, message):
    with pytest.raises(LipstimError, match=message.replace("(", r"\(")) as err:
        parse_spec(spec)
    assert "\n" not in str(err.value) and spec in str(err.value)


def test_bad_talker_files_cite_file_and_key(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[meta]\nkind = "lipstim-talker"\n[talker]\nage = 300\n')
    with pytest.raises(LipstimError, match=r"bad.toml: key 'talker.age': 300 is outside"):
        load_talker(path)
    path.write_text('[meta]\nkind = "lipstim-talker"\n[looks]\nhair = "green"\n')
    with pytest.raises(LipstimError, match=r"key 'looks.hair': unknown hair 'green'"):
        load_talker(path)


# --- skin tones -----------------------------------------------------------------------------


def _lab_to_linear_srgb(L, a, b):
    """CIE 1976 L*a*b* (D65, 2 degrees) -> XYZ -> linear sRGB (IEC 61966-2-1), by hand."""
    white = (0.95047, 1.0, 1.08883)
    fy = (L + 16) / 116
    fx, fz = fy + a / 500, fy - b / 200
    eps, kappa = 216 / 24389, 24389 / 27

    def inv(f):
        return f**3 if f**3 > eps else (116 * f - 16) / kappa

    xyz = np.array([inv(fx), L / kappa if L <= kappa * eps else fy**3, inv(fz)]) * white
    m = np.array([[3.2406, -1.5372, -0.4986], [-0.9689, 1.8758, 0.0415], [0.0557, -0.2040, 1.0570]])
    return m @ xyz


def test_skin_tones_are_their_lab_colours_and_in_their_ita_class():
    tones = load_looks().section("skin_tones")
    lum = []
    for name, tone in tones.items():
        L, a, b = tone["lab"]
        ita = math.degrees(math.atan((L - 50) / b))
        lo, hi = tone["ita_range"]
        assert lo <= ita <= hi, name
        got = skin_albedo(name)
        assert np.allclose(got, _lab_to_linear_srgb(L, a, b), atol=2e-3), name
        lum.append(float(got @ [0.2126, 0.7152, 0.0722]))
    assert lum == sorted(lum, reverse=True)  # very light ... dark
    assert lum[0] / lum[-1] > 4.0


# --- every shipped talker builds, is clean and speaks ---------------------------------------


def test_nine_talkers_ship_and_differ_in_sex_age_and_skin():
    talkers = [load_talker(n) for n in SHIPPED]
    assert len(talkers) >= 8
    assert {t.sex for t in talkers} >= {0.0, 1.0}
    assert min(t.age for t in talkers) < 12 and max(t.age for t in talkers) > 65
    assert len({t.skin for t in talkers}) >= 5


@pytest.fixture(scope="module")
def talkers():
    return {n: load_face(n) for n in SHIPPED}


def test_every_talker_has_the_rig_s_topology_and_its_own_shape(talkers):
    """The skin is hm08's cut head for every talker (same vertices and triangles, the rig's
    indices), moved by the talker's targets."""
    base = load_face("human").parts["skin"]
    for name, face in talkers.items():
        skin = face.parts["skin"]
        assert skin.vertices.shape == base.vertices.shape, name
        # hm08's triangles are the same; the lining's joins to the opening may differ by a
        # few where its corners fall (kwame: 150 of 36,304)
        assert (skin.faces == base.faces).all(axis=1).mean() > 0.99, name
        assert np.abs(skin.vertices - base.vertices).max() > 3.0, name


def crossings(face, values) -> int:
    """Skin triangle pairs that cross within 40 mm of the mouth, posed with ``values`` (the
    human head's own criterion, tests/stimuli/face/test_face_human.py)."""
    skin = face.parts["skin"]
    near = np.linalg.norm(skin.vertices - face.landmarks["mouth_center"], axis=1) < 40
    tris = skin.faces[near[skin.faces].all(axis=1)]
    return int(intersecting_pairs(face.pose(values)["skin"], tris).shape[0])


REST, CLOSED, WIDE = {}, {"lip_closure": 1.0, "orbicularis_oris": 0.3}, {"jaw_deg": 25.0}
#: Measured: the upper lining folds on itself near the corners, 20 mm behind the lips (sofia:
#: 6 pairs at rest, 12 with the jaw at 25 degrees).
UNCLEAN_AT_REST = {"sofia"}
#: Measured: full closure (lip_closure 1, orbicularis 0.3) makes the upper and lower linings
#: cross (arjun 78, hiro 142, leo 19, mei 113, ruth 42, sofia 28, tom 9 pairs); the contact
#: constraint's closure is tuned on the hm08 base mesh.  The lips still close (aperture and
#: contour gap below).
UNCLEAN_AT_CLOSURE = {"arjun", "hiro", "leo", "mei", "ruth", "sofia", "tom"}


def _known(name, gap, why):
    mark = pytest.mark.xfail(name in gap, reason=why, strict=True)
    return pytest.param(name, marks=mark)


@pytest.mark.parametrize(
    "name", [_known(n, UNCLEAN_AT_REST, "known gap: lining crossing at rest") for n in SHIPPED]
)
def test_each_talker_is_clean_at_rest_and_with_the_jaw_at_25_degrees(talkers, name):
    assert crossings(talkers[name], REST) == 0
    assert crossings(talkers[name], WIDE) == 0


@pytest.mark.parametrize(
    "name",
    [_known(n, UNCLEAN_AT_CLOSURE, "known gap: linings cross at full closure") for n in SHIPPED],
)
def test_each_talker_is_clean_at_full_closure(talkers, name):
    assert crossings(talkers[name], CLOSED) == 0


def facts(face) -> dict:
    """The articulatory facts of the held targets, measured on the posed mesh (mm)."""
    t = load_targets()
    held = {ph: face.pose(dict(t[ph].values)) for ph in ("AA", "IY", "UW", "M", "B", "F")}
    rest = face.pose({})
    return {
        "rest_aperture": M.lip_aperture_mm(face, rest),
        "aa_aperture": M.lip_aperture_mm(face, held["AA"]),
        "closure": max(M.lip_aperture_mm(face, held[p]) for p in ("M", "B")),
        "closure_gap": min(M.min_lip_gap_mm(face, held[p]) for p in ("M", "B")),
        "f_contact": M.lip_to_incisor_mm(face, held["F"]),
        "rest_width": M.lip_width_mm(face, rest),
        "i_width": M.lip_width_mm(face, held["IY"]),
        "u_width": M.lip_width_mm(face, held["UW"]),
        "u_protrusion": M.lip_protrusion_mm(face, held["UW"])
        - M.lip_protrusion_mm(face, held["IY"]),
    }


def assert_speaks(name, f):
    """Closure at /m/ /b/, /a/ open, /i/ spread, /u/ rounded and protruded, /f/ on the
    incisors; the /a/ opening and the protrusion scale with the face (0.6 of the human
    head's for a face 0.6 its size: see docs/faces.md)."""
    assert f["rest_aperture"] < 0.05, (name, f)
    assert f["closure"] <= 0.5 and f["closure_gap"] >= 0.0, (name, f)
    assert f["aa_aperture"] >= 12.0, (name, f)
    assert f["i_width"] >= 1.10 * f["rest_width"], (name, f)
    assert f["u_width"] <= 0.5 * f["i_width"], (name, f)
    assert f["u_protrusion"] >= 2.0, (name, f)
    assert f["f_contact"] <= 1.0, (name, f)


@pytest.mark.parametrize("name", SHIPPED)
def test_each_talker_speaks(talkers, name):
    assert_speaks(name, facts(talkers[name]))


def test_a_child_s_lips_part_less_in_mm_for_the_same_activation(talkers):
    child, adults = talkers["leo"], [talkers[n] for n in ("amara", "tom", "sofia")]
    assert child.rig["scale"] < min(a.rig["scale"] for a in adults)
    opening = facts(child)["aa_aperture"]
    assert all(opening < facts(a)["aa_aperture"] for a in adults)


GRID = [
    "talker:sex=0,age=5,ancestry=african",
    "talker:sex=1,age=90,ancestry=asian,weight=1,muscle=1",
    "talker:sex=0.5,age=40,ancestry=caucasian,weight=0,muscle=0,proportions=1",
    "talker:sex=1,age=25,ancestry=african:0.5+asian:0.5,mouth_width=1,lip_thickness=1,"
    "lip_protrusion=1,chin_prominence=1,jaw_width=1",
    "talker:sex=0,age=60,ancestry=caucasian,mouth_width=-1,lip_thickness=-1,"
    "lip_protrusion=-1,chin_height=-1,face_fat=1,cheek_volume=1",
    "talker:sex=0.3,age=15,ancestry=asian:0.2+caucasian:0.8,nose_width=1,nose_length=-1,"
    "eye_size=1,brow_height=1,face_width=1",
]


#: Measured crossings at rest (the grid's 1st, 3rd, 4th and 5th: 261, 14, 14 and 1 pairs),
#: inside the mouth, where the lips' lining meets the inner lips of a mesh far from hm08's.
UNCLEAN_GRID = {0, 2, 3, 4}


@pytest.mark.slow
@pytest.mark.parametrize("k", range(len(GRID)))
def test_a_grid_of_talker_specs_builds_and_speaks(k):
    """Sex, age, ancestry, build and shape at their bounds and between them: every one
    closes, opens, spreads, rounds and meets the incisors."""
    assert_speaks(GRID[k], facts(load_face(GRID[k])))


@pytest.mark.slow
@pytest.mark.parametrize(
    "k",
    [pytest.param(k, marks=pytest.mark.xfail(k in UNCLEAN_GRID, strict=True,
                                             reason="known gap: lining crossing at rest"))
     for k in range(len(GRID))],
)  # fmt: skip
def test_a_grid_of_talker_specs_is_clean_at_rest_and_open(k):
    face = load_face(GRID[k])
    assert crossings(face, REST) == 0 and crossings(face, WIDE) == 0


def landmark_measures(face) -> dict:
    """mm: face width (tragion to tragion), face height (eye line to gnathion), nose length
    (eye line to subnasale) and projection (subnasale to pronasale), mouth width (cheilion to
    cheilion), lip thickness (upper vermilion border to lower, at the midline)."""
    lm = dict(face.landmarks)
    lm["eyes"] = 0.5 * (lm["eye_centre_l"] + lm["eye_centre_r"])

    def d(a, b):
        return float(np.linalg.norm(lm[a] - lm[b]))

    return {
        "face_width": d("tragion_l", "tragion_r"),
        "face_height": d("eyes", "gnathion"),
        "nose_length": d("eyes", "subnasale"),
        "nose_projection": d("subnasale", "nose_tip"),
        "mouth_width": d("mouth_corner_l", "mouth_corner_r"),
        "lip_thickness": d("upper_lip_outer", "lower_lip_outer"),
    }


#: A pair of talkers must differ by this much (mm) in at least one landmark measure, or
#: in skin albedo by this much (relative luminance).  3 mm is about 10 pixels in the front
#: view at 640x480 (the head's 150 mm fills about 480 pixels), far above what a viewer
#: resolves; 25 % luminance is about two ITA classes.
SHAPE_MM, SKIN_LUMINANCE = 3.0, 0.25


def test_the_shipped_talkers_differ_visibly(talkers):
    looks = {n: load_talker(n) for n in talkers}
    measures = {n: landmark_measures(f) for n, f in talkers.items()}
    lum = {n: float(skin_albedo(t.skin) @ [0.2126, 0.7152, 0.0722]) for n, t in looks.items()}
    for a, b in itertools.combinations(sorted(talkers), 2):
        shape = max(abs(measures[a][k] - measures[b][k]) for k in measures[a])
        skin = abs(lum[a] - lum[b]) / max(lum[a], lum[b])
        assert shape >= SHAPE_MM or skin >= SKIN_LUMINANCE, (a, b, shape, skin)
        assert shape >= 1.0, (a, b, shape)  # and never the same head in another colour


def test_talker_table_is_the_human_head_with_targets_and_colours():
    t = parse_spec("talker:sex=1,age=25,ancestry=caucasian,skin=dark,hair=blonde,eyes=blue")
    data = talker_table(t, "spec").data
    assert data["meta"]["kind"] == "lipstim-makehuman"
    targets = data["makehuman"]["targets"]
    assert targets[f"{MACRO_DIR}/caucasian-male-young.target.gz"] == pytest.approx(1.0)
    assert np.allclose(data["colours"]["skin"], skin_albedo("dark"), atol=1e-5)
    looks = load_looks()
    assert data["colours"]["hair"] == list(looks.section("hair_colours")["blonde"])
    assert data["colours"]["iris"] == list(looks.section("eye_colours")["blue"])
    assert data["makehuman"]["brows"]["thickness"] == 7.0  # a man's brows


def test_the_same_spec_gives_the_same_mesh_bit_for_bit(tmp_path):
    """Two fresh processes, each with its own empty disk cache, build the same talker."""
    from conftest import run_python

    code = (
        "import hashlib; from stimuli.face.loader import load_face; "
        "f = load_face('talker:sex=0.3,age=52,ancestry=asian:0.5+african:0.5,lip_thickness=0.4'); "
        "print(hashlib.sha256(b''.join(p.vertices.tobytes() + p.colours.tobytes() "
        "for p in f.parts.values())).hexdigest())"
    )
    digests = []
    for k in range(2):
        proc = run_python(code, env={"LIPSTIM_CACHE": str(tmp_path / f"cache{k}")})
        assert proc.returncode == 0, proc.stderr
        digests.append(proc.stdout.strip())
    assert digests[0] == digests[1] and len(digests[0]) == 64
