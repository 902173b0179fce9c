"""Validation report: does each stimulus show the articulation it is meant to?

Per stimulus, from its sidecar, its tracks CSV and the face the sidecar names
(:mod:`.validate_measures` poses the face at every frame and measures aperture, width,
protrusion, jaw, incisor gap, lip-to-incisor distance and tongue tip), it checks:

* **segment rules** from ``stimuli/designs/data/validation.toml``
  (:mod:`.validate_rules`): bilabial closure reached, open vowels open, labiodental contact,
  the tongue tip showing on /θ ð/, rounding, ...: for each matching phoneme, the smallest or
  largest value of a measure over the frames inside it (frame n at n / fps belongs to a
  phoneme when start <= n / fps < end) against an absolute bound or a reference (the rest
  pose, the neighbouring unrounded vowel);
* **tracks rules**: a measure against the tracks channel that drives it at every frame
  (``jaw_follows_tracks``: the face's jaw opens as far as the tracks ask), which catches a
  face or rig that cannot do what the tracks ask;
* for a continuum step that is not a pure token (``continuum.pure_token`` false in its
  sidecar: ambiguous by design) the segment rules are informational: a miss is a warning,
  never a failure (the tracks rules and integrity still fail);
* **integrity**: frame count = tracks rows = measures length; duration = frames / fps; the
  phonemes tile [0, duration]; each output's sha256 matches the sidecar; the re-posed face's
  aperture matches the sidecar's recorded ``measures.lip_aperture_mm``.

For every phoneme the record also holds its **targets**: at the frame nearest the
phoneme's midpoint, every measure and every tracks channel (the target after
coarticulation), the jaw as measured next to the jaw the tracks ask for.

Without a face or tracks (a hand-made or older sidecar) the aperture rules use the sidecar's
``measures.lip_aperture_mm``, the bilabial rule falls back to the tracks' ``lip_closure``
channel, and the other rules are reported as not checked.

:func:`write_report` writes ``validation.json`` (every check with its value, threshold, frames
and verdict), ``validation.txt`` (the same, readable, flags first) and, per stimulus,
``review/NAME.measures.csv`` (every measure at every frame).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path

import numpy as np

from stimuli.designs.quality.validate_measures import (
    StimulusMeasures,
    frames_in,
    measure_stimulus,
    measures_csv,
    nearest_midpoint,
)
from stimuli.designs.quality.validate_rules import Condition, Rule, Rules, load_rules
from stimuli.encode.files import sha256, write_atomic
from visemes.errors import LipstimError

__all__ = ["load_rules", "report_text", "validate_set", "validate_stimulus", "write_report"]

STATUS_ORDER = {"pass": 0, "warning": 1, "fail": 2}
MEASURES_DIR = "review"


def _check(rule: Rule, cond: Condition, seg, frames, values, source, limit, reference=None):
    pick = np.argmin if cond.statistic == "min" else np.argmax
    at = int(frames[int(pick(values[frames]))])
    value = float(values[at])
    out = {
        "rule": rule.name,
        "kind": "segment",
        "phoneme": seg["symbol"],
        "start": seg["start"],
        "end": seg["end"],
        "frames": [int(frames[0]), int(frames[-1])],
        "measure": cond.measure,
        "statistic": cond.statistic,
        "value": round(value, 4),
        "frame": at,
        "bound": cond.bound,
        "threshold": round(limit, 4),
        "unit": cond.unit,
        "source": source,
        "passed": bool(cond.passes(value, limit)),
        "severity": rule.severity,
        "message": rule.message,
    }
    if reference is not None:
        out["reference"] = reference
    return out


def _unchecked(rule: Rule, seg, detail: str, cond: Condition | None = None) -> dict:
    out = {
        "rule": rule.name,
        "kind": "segment",
        "phoneme": seg["symbol"],
        "start": seg["start"],
        "end": seg["end"],
        "passed": None,
        "severity": rule.severity,
        "detail": detail,
    }
    if cond is not None:
        out["measure"] = cond.measure
    return out


def _integrity(sidecar: dict, folder: Path, tracks_rows: int | None) -> list[dict]:
    out = []

    def add(name, ok, detail):
        out.append(
            {"rule": name, "kind": "integrity", "passed": bool(ok), "severity": "fail",
             "detail": detail}
        )  # fmt: skip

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


def _consistency(posed: StimulusMeasures, recorded, tolerance: float) -> dict:
    diff = np.abs(posed.values["lip_aperture_mm"] - recorded)
    k = int(np.argmax(diff))
    ok = float(diff[k]) <= tolerance
    return {
        "rule": "measures_match_sidecar",
        "kind": "integrity",
        "passed": bool(ok),
        "severity": "fail",
        "detail": f"face '{posed.face}' re-posed from the tracks: lip aperture within "
        f"{float(diff[k]):.4f} mm of the sidecar's at every frame (largest at frame {k}; "
        f"allowed {tolerance:g} mm)"
        + ("" if ok else "; the face or lipstim changed since rendering: render again"),
    }


def _phone(inventory, symbol: str):
    return inventory.get(re.sub(r"\d$", "", symbol))


def _reference(cond, rule, i, segs, values, posed, inventory, fps, n) -> tuple[float, dict]:
    """The reference value of a relative condition, and what it was."""
    rest = {"what": "rest pose", "value": round(posed.rest[cond.measure], 4)}
    if cond.reference == "rest":
        return posed.rest[cond.measure], rest
    found = []
    for step in (-1, 1):
        j = i + step
        while 0 <= j < len(segs):
            seg = segs[j]
            phone = _phone(inventory, seg["symbol"])
            frames = frames_in(seg["start"], seg["end"], fps, n)
            if (
                phone is not None
                and phone.is_vowel
                and not phone.rounded
                and not rule.matches(phone)
                and len(frames)
            ):
                k = nearest_midpoint(frames, seg["start"], seg["end"], fps)
                found.append((float(values[k]), seg["symbol"], k))
                break
            j += step
    if not found:
        return posed.rest[cond.measure], rest
    pick = min if cond.bound == "at_most" else max  # the stricter neighbour
    value, symbol, k = pick(found)
    return value, {"what": f"{symbol} at frame {k} (its midpoint)", "value": round(value, 4)}


def _targets(seg, frames, posed: StimulusMeasures, fps) -> dict:
    k = nearest_midpoint(frames, seg["start"], seg["end"], fps)
    measured = {m: round(float(v[k]), 4) for m, v in posed.values.items()}
    tracks = {c: round(float(v[k]), 4) for c, v in posed.tracks.items()}
    out = {
        "phoneme": seg["symbol"],
        "start": seg["start"],
        "end": seg["end"],
        "frame": k,
        "measured": measured,
        "tracks": tracks,
    }
    if "jaw_deg" in measured:
        out["jaw_deg"] = {"measured": measured["jaw_deg"], "tracks": tracks.get("jaw_deg", 0.0)}
    return out


def _segment_checks(rules: Rules, sidecar, posed, why, recorded, tracks, inventory) -> tuple:
    """The segment rules' checks and the per-phoneme targets of one stimulus: measures from
    the posed face (``posed``), else the sidecar's recorded aperture, else the tracks'
    closure channel for the bilabial rule; anything else is "not checked" (``why``)."""
    fps, n = Fraction(sidecar["fps"]), int(sidecar["frame_count"])
    segs = sidecar.get("phonemes", [])
    checks, targets = [], []
    for i, seg in enumerate(segs):
        phone = _phone(inventory, seg["symbol"])
        if phone is None or seg["symbol"] == "sil":
            continue
        frames = frames_in(seg["start"], seg["end"], fps, n)
        if posed is not None and len(frames):
            targets.append(_targets(seg, frames, posed, fps))
        for rule in rules.rules:
            if not rule.matches(phone):
                continue
            if len(frames) == 0:
                c = _unchecked(
                    rule, seg, "no frame falls inside this phoneme; raise the frame rate"
                )
                checks.append({**c, "passed": False, "severity": "warning"})
                continue
            for cond in rule.conditions:
                if posed is not None and cond.measure in posed.values:
                    values = posed.values[cond.measure]
                    source = f"posed face '{posed.face}'"
                elif cond.measure == "lip_aperture_mm" and recorded is not None:
                    values, source = recorded, "measures.lip_aperture_mm"
                else:
                    values = None
                if values is not None and cond.reference is not None and posed is None:
                    values = None  # a reference needs the face (rest pose, other frames)
                if values is not None:
                    ref_value, ref = None, None
                    if cond.reference is not None:
                        ref_value, ref = _reference(
                            cond, rule, i, segs, values, posed, inventory, fps, n
                        )
                        ref["margin"] = cond.value
                    limit = cond.limit(ref_value)
                    checks.append(_check(rule, cond, seg, frames, values, source, limit, ref))
                elif (
                    rule.name == "bilabial_closure"
                    and tracks is not None
                    and (rules.closure_channel in tracks.channels)
                ):
                    checks.append(_closure_fallback(rule, rules, seg, frames, tracks))
                else:
                    reason = _posed_reason(posed, cond.measure, why)
                    checks.append(_unchecked(rule, seg, f"not checked: {reason}", cond))
    return checks, targets


def _posed_reason(posed, measure: str, why: str | None) -> str:
    if posed is not None and measure in posed.unavailable:
        return posed.unavailable[measure]
    return f"{measure} not measured ({why or 'no posed face'})"


def _closure_fallback(rule, rules: Rules, seg, frames, tracks) -> dict:
    closure = tracks.channel(rules.closure_channel)
    at = int(frames[int(np.argmax(closure[frames]))])
    value = float(closure[at])
    return {
        "rule": rule.name,
        "kind": "segment",
        "phoneme": seg["symbol"],
        "start": seg["start"],
        "end": seg["end"],
        "frames": [int(frames[0]), int(frames[-1])],
        "measure": rules.closure_channel,
        "statistic": "max",
        "value": round(value, 4),
        "frame": at,
        "bound": "at_least",
        "threshold": rules.closure_at_least,
        "unit": "activation",
        "source": f"tracks.{rules.closure_channel}",
        "passed": bool(value >= rules.closure_at_least),
        "severity": rule.severity,
        "message": rule.message,
    }


def _tracks_checks(rules: Rules, posed: StimulusMeasures | None, why: str | None) -> list:
    out = []
    for t in rules.tracks_rules:
        base = {"rule": t.name, "kind": "tracks", "measure": t.measure, "channel": t.channel,
                "severity": t.severity, "message": t.message}  # fmt: skip
        if posed is None or t.measure not in posed.values:
            out.append({**base, "passed": None, "detail": "not checked: " + _posed_reason(
                posed, t.measure, why)})  # fmt: skip
            continue
        measured = posed.values[t.measure]
        track = posed.tracks.get(t.channel, np.zeros_like(measured))
        diff = np.abs(measured - track)
        k = int(np.argmax(diff))
        out.append(
            {
                **base,
                "statistic": "max |measure - channel| over every frame",
                "value": round(float(diff[k]), 4),
                "frame": k,
                "frames": [0, len(diff) - 1],
                "measured": round(float(measured[k]), 4),
                "track": round(float(track[k]), 4),
                "bound": "at_most",
                "threshold": t.tolerance,
                "unit": t.unit,
                "source": f"posed face '{posed.face}' vs tracks.{t.channel}",
                "passed": bool(diff[k] <= t.tolerance),
            }
        )
    return out


def _read_sidecar(path: Path) -> dict:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise LipstimError(f"cannot read sidecar {path}: {exc}") from None


def _validate(path: Path, rules: Rules, face=None) -> tuple[dict, StimulusMeasures | None]:
    from coarticulation.tracks import Tracks
    from visemes.inventory import load_inventory

    sidecar = _read_sidecar(path)
    inventory = load_inventory()
    fps = Fraction(sidecar["fps"])
    n_frames = int(sidecar["frame_count"])
    recorded = sidecar.get("measures", {}).get("lip_aperture_mm")
    recorded = np.asarray(recorded, dtype=float) if recorded is not None else None
    if recorded is not None and len(recorded) != n_frames:
        recorded = None  # the integrity check reports the length
    tracks = None
    tracks_name = sidecar.get("files", {}).get("tracks")
    if tracks_name and (path.parent / tracks_name).is_file():
        tracks = Tracks.from_csv(path.parent / tracks_name, fps=fps)
    posed, why = None, None
    try:
        posed = measure_stimulus(sidecar, path.parent, face=face)
    except LipstimError as exc:
        why = str(exc)
    checks, targets = _segment_checks(rules, sidecar, posed, why, recorded, tracks, inventory)
    informational = _informational(sidecar)
    if informational:
        for c in checks:
            c["severity"] = "warning"
    checks += _tracks_checks(rules, posed, why)
    checks += _integrity(sidecar, path.parent, tracks.n_frames if tracks is not None else None)
    if posed is not None and recorded is not None and "lip_aperture_mm" in posed.values:
        checks.append(_consistency(posed, recorded, rules.aperture_tolerance_mm))
    status = "pass"
    for c in checks:
        if c["passed"] is False:
            level = "fail" if c["severity"] == "fail" else "warning"
            if STATUS_ORDER[level] > STATUS_ORDER[status]:
                status = level
    video = sidecar.get("files", {}).get("video", path.with_suffix(".mp4").name)
    if posed is not None:
        measures = {
            "face": posed.face,
            "face_ref": posed.face_ref,
            "frames": n_frames,
            "columns": list(posed.values),
            "rest": {k: round(v, 4) for k, v in posed.rest.items()},
            "unavailable": posed.unavailable,
        }
    else:
        measures = {"not_measured": why}
    record = {
        "stimulus": video,
        "sidecar": path.name,
        "input": sidecar.get("input", ""),
        "condition": sidecar.get("condition", ""),
        "status": status,
        "articulatory_rules": "informational" if informational else "required",
        "measures": measures,
        "targets": targets,
        "checks": checks,
    }
    return record, posed


def validate_stimulus(sidecar_path: str | Path, rules: Rules | None = None, face=None) -> dict:
    """Check one stimulus; returns its record (``status``: pass, warning or fail).

    ``face`` (a :class:`~stimuli.face.face.Face`) replaces the face the sidecar names."""
    return _validate(Path(sidecar_path), rules or load_rules(), face)[0]


def _informational(sidecar: dict) -> bool:
    """True for a continuum step that is not a pure token (an interpolated or swept one):
    its articulation is ambiguous by design, so the segment rules only warn."""
    record = sidecar.get("continuum")
    return isinstance(record, dict) and record.get("pure_token") is False


MARKS = {True: "ok  ", None: "--  "}


def _mark(c: dict) -> str:
    if c["passed"] is False:
        return "FAIL" if c["severity"] == "fail" else "warn"
    return MARKS[c["passed"]]


def _line(c: dict) -> str:
    mark = _mark(c)
    if "value" in c and c["kind"] == "tracks":
        return (
            f"  {mark}  {c['rule']:<22} every frame: max |{c['measure']} - tracks "
            f"{c['channel']}| {c['value']:.3f} {c['unit']} at frame {c['frame']} "
            f"(needs <= {c['threshold']:g})"
        )
    if "value" in c:
        op = "<=" if c["bound"] == "at_most" else ">="
        need = f"{op} {c['threshold']:g}"
        if "reference" in c:
            ref, sign = c["reference"], "-" if c["bound"] == "at_most" else "+"
            need = (
                f"{op} {c['threshold']:.2f} = {ref['what']} {ref['value']:.2f} {sign} "
                f"{ref['margin']:g}"
            )
        what = f"{c['statistic']} {c['measure']}"
        return (
            f"  {mark}  {c['rule']:<22} {c['phoneme']:<4} {c['start']:.3f}-{c['end']:.3f} s "
            f"(frames {c['frames'][0]}-{c['frames'][1]}): {what} {c['value']:.2f} {c['unit']} "
            f"at frame {c['frame']} (needs {need})"
        )
    where = f" {c['phoneme']:<4} {c['start']:.3f}-{c['end']:.3f} s" if "phoneme" in c else ""
    return f"  {mark}  {c['rule']:<22}{where}: {c['detail']}"


def flags(report: dict) -> list[str]:
    """One line per failed check of the report (failures first, then warnings)."""
    out = []
    for level in ("fail", "warning"):
        for st in report["stimuli"]:
            for c in st["checks"]:
                if c["passed"] is False and c["severity"] == level:
                    where = f" /{c['phoneme']}/ at {c['start']:.3f} s" if "phoneme" in c else ""
                    why = c.get("message") or c.get("detail", "")
                    out.append(f"  {level.upper():<7} {st['stimulus']}{where}: {c['rule']}: {why}")
    return out


def _by_face(stimuli: list[dict]) -> list[str]:
    """A summary line per talker, when a set has more than one (a design's ``face`` factor)."""
    counts: dict[str, dict[str, int]] = {}
    for st in stimuli:
        face = st["measures"].get("face")
        if face is not None:
            row = counts.setdefault(str(face), {"pass": 0, "warning": 0, "fail": 0})
            row[st["status"]] = row.get(st["status"], 0) + 1
    if len(counts) < 2:
        return []
    rows = [f"  {face}: {c['pass']} pass, {c['warning']} with warnings, {c['fail']} fail"
            for face, c in counts.items()]  # fmt: skip
    return ["by talker:", *rows, ""]


def report_text(report: dict) -> str:
    """``validation.txt``: a summary line, the flags, then each stimulus and its checks."""
    s = report["summary"]
    lines = [
        f"lipstim validation: {s['stimuli']} stimuli: {s['pass']} pass, {s['warning']} with "
        f"warnings, {s['fail']} fail",
        f"rules: {report['rules']['table']}",
        "",
    ]
    lines += _by_face(report["stimuli"])
    flagged = flags(report)
    if flagged:
        lines += ["flags:", *flagged, ""]
    for st in report["stimuli"]:
        note = (
            "  [continuum step: segment rules are informational]"
            if st.get("articulatory_rules") == "informational"
            else ""
        )
        lines.append(f"{st['stimulus']}  {st['status'].upper()}  ({st['input']}){note}")
        if "file" in st["measures"]:
            lines.append(f"  measures: {st['measures']['file']} (face '{st['measures']['face']}')")
        elif "not_measured" in st["measures"]:
            lines.append(f"  measures: not taken: {st['measures']['not_measured']}")
        shown = [c for c in st["checks"] if c.get("kind") in ("segment", "tracks")]
        integrity = [c for c in st["checks"] if c.get("kind") == "integrity"]
        lines += [_line(c) for c in shown]
        bad = [c for c in integrity if not c["passed"]]
        if bad:
            lines += [_line(c) for c in bad]
        else:
            lines.append(
                f"  ok    integrity: {len(integrity)} checks (frames, duration, checksums, "
                "measures)"
            )
        lines.append("")
    return "\n".join(lines)


def _run(sidecar_paths, rules, face) -> tuple[dict, list]:
    rules = rules or load_rules()
    done = [_validate(Path(p), rules, face) for p in sidecar_paths]
    stimuli = [record for record, _ in done]
    counts = {k: sum(s["status"] == k for s in stimuli) for k in ("pass", "warning", "fail")}
    report = {
        "format": "lipstim-validation/2",
        "rules": rules.describe(),
        "summary": {"stimuli": len(stimuli), **counts},
        "stimuli": stimuli,
    }
    return report, done


def validate_set(sidecar_paths: Sequence[str | Path], rules: Rules | None = None, face=None):
    """Validate every stimulus; returns the report (nothing written)."""
    return _run(sidecar_paths, rules, face)[0]


def write_report(sidecar_paths: Sequence[str | Path], out_dir: str | Path, rules=None, face=None):
    """Validate, then write ``out_dir/validation.json``, ``out_dir/validation.txt`` and
    ``out_dir/review/NAME.measures.csv`` per measured stimulus; returns the report."""
    out_dir = Path(out_dir)
    report, done = _run(sidecar_paths, rules, face)
    if any(posed is not None for _, posed in done):
        (out_dir / MEASURES_DIR).mkdir(parents=True, exist_ok=True)
    for path, (record, posed) in zip(sidecar_paths, done, strict=True):
        if posed is None:
            continue
        sidecar = _read_sidecar(Path(path))
        name = f"{MEASURES_DIR}/{Path(path).stem}.measures.csv"
        write_atomic(out_dir / name, measures_csv(posed, sidecar.get("phonemes", [])))
        record["measures"] = {"file": name, **record["measures"]}
    write_atomic(out_dir / "validation.json", json.dumps(report, indent=2) + "\n")
    write_atomic(out_dir / "validation.txt", report_text(report) + "\n")
    return report
