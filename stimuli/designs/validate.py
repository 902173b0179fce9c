"""Validation report: does each stimulus show the articulation it is meant to?

Per stimulus, from its sidecar (phonemes, fps, frame count, per-frame
``measures.lip_aperture_mm``) and its tracks CSV, it checks:

* **articulatory rules** from ``stimuli/designs/data/validation.toml`` (bilabial closure
  reached, open vowels open, lingual consonants not closing the lips, ...): for each
  matching phoneme, the smallest or largest lip aperture over the frames inside it
  against a threshold;
* for a continuum step that is not a pure token (``continuum.pure_token`` false in its
  sidecar: ambiguous by design) the articulatory rules are informational: a miss is a
  warning, never a failure;
* **integrity**: frame count = tracks rows = measures length; duration = frames / fps; the
  phonemes tile [0, duration]; each output's sha256 matches the sidecar.

Without ``lip_aperture_mm`` (an older sidecar) the bilabial rule falls back to the tracks'
``lip_closure`` channel and the other aperture rules are reported as not checked.

:func:`write_report` writes ``validation.json`` (every check with its value, threshold,
frames and verdict) and ``validation.txt`` (the same, readable).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

from stimuli.encode.files import sha256, write_atomic
from visemes.datafiles import load_table
from visemes.errors import LipstimError

SEVERITIES = ("fail", "warning")
STATUS_ORDER = {"pass": 0, "warning": 1, "fail": 2}


@dataclass(frozen=True)
class Rule:
    """One articulatory rule: which phonemes, which statistic of the aperture, threshold."""

    name: str
    statistic: str  # "min" or "max" over the phoneme's frames
    bound: str  # "at_most" or "at_least"
    threshold_mm: float
    severity: str
    places: tuple[str, ...] = ()
    kinds: tuple[str, ...] = ()
    heights: tuple[str, ...] = ()
    phonemes: tuple[str, ...] = ()

    def matches(self, phone) -> bool:
        return (
            (not self.places or phone.place in self.places)
            and (not self.kinds or phone.kind in self.kinds)
            and (not self.heights or phone.height in self.heights)
            and (not self.phonemes or phone.symbol in self.phonemes)
        )

    def passes(self, value: float) -> bool:
        return value <= self.threshold_mm if self.bound == "at_most" else value >= self.threshold_mm


@dataclass(frozen=True)
class Rules:
    origin: str
    rules: tuple[Rule, ...]
    closure_channel: str
    closure_at_least: float

    def describe(self) -> dict:
        return {
            "table": self.origin,
            "rules": {
                r.name: {
                    "select": {
                        k: list(getattr(r, k))
                        for k in ("places", "kinds", "heights", "phonemes")
                        if getattr(r, k)
                    },
                    "statistic": f"{r.statistic} lip_aperture_mm",
                    r.bound + "_mm": r.threshold_mm,
                    "severity": r.severity,
                }
                for r in self.rules
            },
        }


def load_rules(name_or_path: str | Path = "validation") -> Rules:
    """The rules table (shipped by name, or a path to your own)."""
    table = load_table("stimuli.designs", name_or_path)
    rules = []
    for name, r in table.section("rules").items():
        where = f"rules.{name}"
        if not isinstance(r, Mapping):
            raise table.error(where, "must be a table")
        if r.get("statistic") not in ("min", "max"):
            raise table.error(f"{where}.statistic", 'must be "min" or "max"')
        bounds = [b for b in ("at_most_mm", "at_least_mm") if b in r]
        if len(bounds) != 1:
            raise table.error(where, "needs exactly one of at_most_mm or at_least_mm")
        severity = r.get("severity", "fail")
        if severity not in SEVERITIES:
            raise table.error(f"{where}.severity", f"must be one of {', '.join(SEVERITIES)}")
        select = {}
        for key in ("places", "kinds", "heights", "phonemes"):
            value = r.get(key, [])
            if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
                raise table.error(f"{where}.{key}", "must be a list of strings")
            select[key] = tuple(value)
        if not any(select.values()):
            raise table.error(where, "selects no phonemes; give places, kinds, heights or phonemes")
        rules.append(
            Rule(
                name,
                r["statistic"],
                bounds[0].removesuffix("_mm"),
                table.number(r, bounds[0], where, lo=0.0, hi=100.0),
                severity,
                **select,
            )
        )
    fb = table.section("tracks_fallback")
    return Rules(
        table.origin,
        tuple(rules),
        str(fb.get("closure_channel", "lip_closure")),
        table.number(fb, "closure_at_least", "tracks_fallback", lo=0.0, hi=1.0),
    )


def _frames_in(start: float, end: float, fps: Fraction, n_frames: int) -> np.ndarray:
    n = np.arange(n_frames)
    t = n * fps.denominator / fps.numerator
    return n[(t >= start - 1e-9) & (t < end - 1e-9)]


def _check(rule, seg, frames, values, source, unit="mm", threshold=None, passes=None) -> dict:
    value = float(values[frames].min() if rule.statistic == "min" else values[frames].max())
    threshold = rule.threshold_mm if threshold is None else threshold
    ok = rule.passes(value) if passes is None else passes(value)
    return {
        "rule": rule.name,
        "phoneme": seg["symbol"],
        "start": seg["start"],
        "end": seg["end"],
        "frames": [int(frames[0]), int(frames[-1])],
        "statistic": rule.statistic,
        "value": round(value, 4),
        "bound": rule.bound,
        "threshold": threshold,
        "unit": unit,
        "source": source,
        "passed": bool(ok),
        "severity": rule.severity,
    }


def _integrity(sidecar: dict, folder: Path, tracks_rows: int | None) -> list[dict]:
    out = []

    def add(name, ok, detail):
        out.append({"rule": name, "passed": bool(ok), "severity": "fail", "detail": detail})

    n = int(sidecar.get("frame_count", -1))
    fps = Fraction(sidecar.get("fps", "0"))
    if fps > 0:
        dur = float(n / fps)
        add(
            "duration",
            math.isclose(float(sidecar.get("duration_s", -1)), dur, abs_tol=1e-6),
            f"duration_s {sidecar.get('duration_s')} vs frame_count / fps = {dur:.9f}",
        )
        phones = sidecar.get("phonemes", [])
        if phones:
            gaps = [abs(a["end"] - b["start"]) for a, b in zip(phones, phones[1:], strict=False)]
            tiled = (
                abs(phones[0]["start"]) < 1e-6
                and abs(phones[-1]["end"] - dur) < 1e-6
                and all(g < 1e-6 for g in gaps)
            )
            add(
                "phonemes_tile",
                tiled,
                f"phonemes from {phones[0]['start']} to {phones[-1]['end']} s",
            )
    if tracks_rows is not None:
        add("tracks_rows", tracks_rows == n, f"{tracks_rows} tracks rows, frame_count {n}")
    for key, values in sidecar.get("measures", {}).items():
        if isinstance(values, list):
            add(
                f"measures_length:{key}", len(values) == n, f"{len(values)} values, frame_count {n}"
            )
    for name, digest in sidecar.get("sha256", {}).items():
        path = folder / name
        ok = path.is_file() and sha256(path) == digest
        add(f"sha256:{name}", ok, "matches" if ok else "missing or changed since it was written")
    return out


def validate_stimulus(sidecar_path: str | Path, rules: Rules | None = None) -> dict:
    """Check one stimulus; returns its record (``status``: pass, warning or fail)."""
    from coarticulation.tracks import Tracks
    from visemes.inventory import load_inventory

    rules = rules or load_rules()
    path = Path(sidecar_path)
    try:
        sidecar = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise LipstimError(f"cannot read sidecar {path}: {exc}") from None
    inventory = load_inventory()
    fps = Fraction(sidecar["fps"])
    n_frames = int(sidecar["frame_count"])
    aperture = sidecar.get("measures", {}).get("lip_aperture_mm")
    aperture = np.asarray(aperture, dtype=float) if aperture is not None else None
    tracks = None
    tracks_name = sidecar.get("files", {}).get("tracks")
    if tracks_name and (path.parent / tracks_name).is_file():
        tracks = Tracks.from_csv(path.parent / tracks_name, fps=fps)
    checks = []
    for seg in sidecar.get("phonemes", []):
        phone = inventory.get(re.sub(r"\d$", "", seg["symbol"]))
        if phone is None or seg["symbol"] == "sil":
            continue
        frames = _frames_in(seg["start"], seg["end"], fps, n_frames)
        for rule in rules.rules:
            if not rule.matches(phone):
                continue
            if len(frames) == 0:
                checks.append(
                    {
                        "rule": rule.name,
                        "phoneme": seg["symbol"],
                        "start": seg["start"],
                        "end": seg["end"],
                        "passed": False,
                        "severity": "warning",
                        "detail": "no frame falls inside this phoneme; raise the frame rate",
                    }
                )
            elif aperture is not None and len(aperture) == n_frames:
                checks.append(_check(rule, seg, frames, aperture, "measures.lip_aperture_mm"))
            elif (
                rule.name == "bilabial_closure"
                and tracks is not None
                and rules.closure_channel in tracks.channels
            ):
                closure = tracks.channel(rules.closure_channel)
                fallback = Rule(rule.name, "max", "at_least", 0.0, rule.severity)
                checks.append(
                    _check(
                        fallback,
                        seg,
                        frames,
                        closure,
                        f"tracks.{rules.closure_channel}",
                        unit="activation",
                        threshold=rules.closure_at_least,
                        passes=lambda v: v >= rules.closure_at_least,
                    )
                )
            else:
                checks.append(
                    {
                        "rule": rule.name,
                        "phoneme": seg["symbol"],
                        "start": seg["start"],
                        "end": seg["end"],
                        "passed": None,
                        "severity": rule.severity,
                        "detail": "not checked: the sidecar has no measures.lip_aperture_mm",
                    }
                )
    informational = _informational(sidecar)
    if informational:
        for c in checks:
            c["severity"] = "warning"
    checks += _integrity(sidecar, path.parent, tracks.n_frames if tracks is not None else None)
    status = "pass"
    for c in checks:
        if c["passed"] is False:
            level = "fail" if c["severity"] == "fail" else "warning"
            if STATUS_ORDER[level] > STATUS_ORDER[status]:
                status = level
    video = sidecar.get("files", {}).get("video", path.with_suffix(".mp4").name)
    return {
        "stimulus": video,
        "sidecar": path.name,
        "input": sidecar.get("input", ""),
        "condition": sidecar.get("condition", ""),
        "status": status,
        "articulatory_rules": "informational" if informational else "required",
        "checks": checks,
    }


def _informational(sidecar: dict) -> bool:
    """True for a continuum step that is not a pure token (an interpolated or swept one):
    its articulation is ambiguous by design, so the articulatory rules only warn."""
    record = sidecar.get("continuum")
    return isinstance(record, dict) and record.get("pure_token") is False


def _line(c: dict) -> str:
    mark = {True: "ok  ", False: "FAIL" if c["severity"] == "fail" else "warn", None: "--  "}[
        c["passed"]
    ]
    if "value" in c:
        op = "<=" if c["bound"] == "at_most" else ">="
        what = "min" if c["statistic"] == "min" else "max"
        return (
            f"  {mark}  {c['rule']:<22} {c['phoneme']:<4} {c['start']:.3f}-{c['end']:.3f} s "
            f"(frames {c['frames'][0]}-{c['frames'][1]}): {what} {c['value']:.2f} {c['unit']} "
            f"(needs {op} {c['threshold']:g})"
        )
    where = f" {c['phoneme']:<4} {c['start']:.3f}-{c['end']:.3f} s" if "phoneme" in c else ""
    return f"  {mark}  {c['rule']:<22}{where}: {c['detail']}"


def report_text(report: dict) -> str:
    """``validation.txt``: a summary line, then each stimulus and its checks."""
    s = report["summary"]
    lines = [
        f"lipstim validation: {s['stimuli']} stimuli: {s['pass']} pass, {s['warning']} with "
        f"warnings, {s['fail']} fail",
        f"rules: {report['rules']['table']}",
        "",
    ]
    for st in report["stimuli"]:
        note = (
            "  [continuum step: articulatory rules are informational]"
            if st.get("articulatory_rules") == "informational"
            else ""
        )
        lines.append(f"{st['stimulus']}  {st['status'].upper()}  ({st['input']}){note}")
        articulatory = [c for c in st["checks"] if "phoneme" in c]
        integrity = [c for c in st["checks"] if "phoneme" not in c]
        lines += [_line(c) for c in articulatory]
        bad = [c for c in integrity if not c["passed"]]
        if bad:
            lines += [_line(c) for c in bad]
        else:
            lines.append(
                f"  ok    integrity: {len(integrity)} checks (frames, duration, checksums)"
            )
        lines.append("")
    return "\n".join(lines)


def validate_set(sidecar_paths: Sequence[str | Path], rules: Rules | None = None) -> dict:
    """Validate every stimulus; returns the report (not written)."""
    rules = rules or load_rules()
    stimuli = [validate_stimulus(p, rules) for p in sidecar_paths]
    counts = {k: sum(s["status"] == k for s in stimuli) for k in ("pass", "warning", "fail")}
    return {
        "format": "lipstim-validation/1",
        "rules": rules.describe(),
        "summary": {"stimuli": len(stimuli), **counts},
        "stimuli": stimuli,
    }


def write_report(sidecar_paths: Sequence[str | Path], out_dir: str | Path, rules=None) -> dict:
    """Validate and write ``out_dir/validation.json`` and ``out_dir/validation.txt``."""
    out_dir = Path(out_dir)
    report = validate_set(sidecar_paths, rules)
    write_atomic(out_dir / "validation.json", json.dumps(report, indent=2) + "\n")
    write_atomic(out_dir / "validation.txt", report_text(report) + "\n")
    return report
