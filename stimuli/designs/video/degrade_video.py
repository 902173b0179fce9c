"""Degrading stimulus videos: decode, apply a chain of degradations, re-encode.

``degrade_video("out/aba.mp4", "blurred/aba.mp4", [parse_spec("blur:sigma=3")])`` decodes
every frame with PyAV (:mod:`stimuli.designs.video.decode`), applies the specs in linear light
(:mod:`stimuli.designs.video.degrade_specs`) and writes H.264 through the project's one ffmpeg
writer (:class:`stimuli.encode.ffmpeg.VideoWriter`): the same exact frame rate and the same
number of frames, the same size unless a crop makes it smaller.

If the input has its sidecar beside it (``aba.json``), the output gets a complete stimulus
of its own: ``blurred/aba.json`` (the input's sidecar plus ``degradations``, ``derived_from``
and the new checksums, per-frame ``mean_luminance`` measured on the degraded frames), and
copies of the tracks and TextGrid under the new name.  The sidecar also supplies the
framing for ``auto`` parameters (face width, mouth box).

:func:`equalise_set` matches mean luminance and RMS contrast across a whole set.

Audio: when the caller gives the placed samples again (``audio=``, as :mod:`stimuli.batch`
does from the stimulus's WAV) they are muxed like
:func:`stimuli.designs.pipeline.stimulus.render_stimulus` muxes them; otherwise the input's audio
stream is copied into the output as it is (ffmpeg stream copy: the same packets and
timestamps, not re-encoded, so the audio-video offset is the input's to the sample), and the
sidecar's ``audio.carried`` says so; ``audio_offset_ms`` stays the input's.  ``webm=`` also
writes a VP9 WebM of the degraded frames (with a stream-copied MP4 audio it needs
``audio=``).  The input's PNG/EXR frames are not degraded: the output's sidecar lists none.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from fractions import Fraction
from pathlib import Path

import numpy as np

from stimuli.designs.video.decode import iter_frames, video_info
from stimuli.designs.video.degrade import light_stats
from stimuli.designs.video.degrade_specs import Chain, Spec, make_spec
from stimuli.designs.video.light import luminance, to_linear
from stimuli.encode.ffmpeg import X264_PRESET, VideoWriter
from stimuli.encode.files import sha256, write_atomic
from visemes.errors import LipstimError

TRANSFER = "bt709"  # what lipstim's videos are encoded with


def sidecar_of(video: str | Path) -> dict | None:
    """The sidecar beside a video (``NAME.json``), or None if there is none."""
    path = Path(video).with_suffix(".json")
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise LipstimError(f"{path}: not a valid sidecar ({exc}); re-render the stimulus") from None


def _fps(sidecar: dict | None, info) -> Fraction:
    if sidecar and "fps" in sidecar:
        return Fraction(sidecar["fps"])
    return info.fps


def _framing_source(sidecar):
    def get():
        if sidecar is None:
            return None
        from stimuli.designs.video.framing import framing_from_sidecar

        return framing_from_sidecar(sidecar)

    return get


def condition_name(specs: Sequence[Spec]) -> str:
    """A short condition label for a degradation chain: ``blur+invert`` (``intact`` if none)."""
    return "+".join(s.name for s in specs) or "intact"


def degrade_video(
    in_mp4: str | Path,
    out_mp4: str | Path,
    specs: Sequence[Spec],
    *,
    framing=None,
    condition: str | None = None,
    crf: int | None = None,
    preset: str = X264_PRESET,
    source_stats: tuple[float, float] | None = None,
    webm: str | Path | None = None,
    webm_crf: int = 31,
    audio: tuple[np.ndarray, int] | None = None,
    audio_codec: str = "aac",
    source_label: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict:
    """Degrade one video; returns the output's sidecar (also written as ``OUT.json``).

    Parameters
    ----------
    in_mp4, out_mp4 : input and output videos (different paths; the folder is created).
    specs : degradations in order (see :func:`stimuli.designs.video.degrade_specs.parse_spec`).
    framing : a :class:`~stimuli.designs.video.framing.Framing` for ``auto`` parameters (default:
        from the input's sidecar).
    condition : the label trial lists use (default: the degradation names, ``blur+oval``).
    crf, preset : H.264 settings (default: the input sidecar's crf, else 18; ``veryfast``).
    source_stats : (mean, rms) a per-stimulus ``equalise`` maps from (default: measured here
        in a first pass over the video).
    webm, webm_crf : also write this ``.webm`` (VP9 at ``webm_crf``, 0..63; Opus audio).
    audio, audio_codec : ``(int16 samples, rate)`` placed on the video's timeline
        (:func:`stimuli.encode.audio.place_audio`) to mux into the output(s), with ``aac`` or
        ``flac`` in the MP4; the input sidecar's ``audio`` record is then kept.
    source_label : what ``derived_from.video`` records instead of the input's path relative
        to the output (for an input that is not kept).
    progress : called as ``progress(frames_done, frames_total)`` after each frame.
    """
    in_mp4, out_mp4 = Path(in_mp4), Path(out_mp4)
    if out_mp4.suffix.lower() != ".mp4":
        raise LipstimError(f"output '{out_mp4}' must end in .mp4")
    if in_mp4.resolve() == out_mp4.resolve():
        raise LipstimError(f"degrading {in_mp4} onto itself; choose another output folder")
    if not in_mp4.is_file():
        raise LipstimError(f"no video {in_mp4}")
    out_mp4.parent.mkdir(parents=True, exist_ok=True)
    source = sidecar_of(in_mp4)
    info = video_info(in_mp4)
    fps = _fps(source, info)
    chain = Chain(
        specs,
        (info.width, info.height),
        TRANSFER,
        framing if framing is not None else _framing_source(source),
    )
    if chain.needs_source_stats:
        if source_stats is None:
            source_stats = light_stats(
                chain.before_equalise(f, n) for n, f in enumerate(iter_frames(in_mp4))
            )
        chain.set_source_stats(*source_stats)
    if crf is None:
        crf = int((source or {}).get("encoding", {}).get("crf", 18))
    lum = []
    count = 0
    webm = Path(webm) if webm is not None else None
    copy = in_mp4 if info.has_audio and audio is None else None
    if copy is not None and webm is not None:
        raise LipstimError(
            f"{in_mp4} has audio: a degraded WebM needs the placed audio samples (audio=...), "
            "or leave out the WebM"
        )
    with VideoWriter(
        out_mp4, chain.out_size, fps, crf=crf, preset=preset, webm=webm, webm_crf=webm_crf,
        audio=audio, audio_codec=audio_codec, audio_copy=copy,
    ) as video:  # fmt: skip
        for n, frame in enumerate(iter_frames(in_mp4)):
            out = chain.apply(frame, n)
            lum.append(round(float(luminance(to_linear(out, TRANSFER)).mean()), 6))
            video.write(out)
            count += 1
            if progress:
                progress(count, info.frame_count)
    if count != info.frame_count:
        raise LipstimError(
            f"{in_mp4}: decoded {count} frames, the container says {info.frame_count}"
        )
    extra = {"webm": webm, "audio": audio, "source_label": source_label}
    if webm is not None:
        extra["webm_encoding"] = video.targets[1].describe()
    return _write_sidecar(
        in_mp4, out_mp4, source, chain, fps, count, lum, condition, crf, info, extra
    )


def _write_sidecar(in_mp4, out_mp4, source, chain, fps, count, lum, condition, crf, info, extra):
    stem = out_mp4.with_suffix("")
    record = {
        "degradations": chain.records(),
        "clipped_fraction": round(chain.clipped_fraction(), 8),
        "frame_size": {"width": chain.out_size[0], "height": chain.out_size[1]},
    }
    rel = os.path.relpath(in_mp4.resolve(), out_mp4.parent.resolve())
    derived = {"video": extra["source_label"] or Path(rel).as_posix(), "sha256": sha256(in_mp4)}
    files = {"video": out_mp4.name}
    if extra["webm"] is not None:
        files["webm"] = extra["webm"].name
    if source is not None:
        sidecar = dict(source)
        for key in ("tracks", "textgrid"):
            name = source.get("files", {}).get(key)
            src = in_mp4.parent / name if name else None
            if src is not None and src.is_file():
                suffix = name[len(in_mp4.stem) :] if name.startswith(in_mp4.stem) else src.suffix
                files[key] = write_atomic(stem.with_name(stem.name + suffix), src.read_bytes()).name
        measures = dict(source.get("measures", {}))
        measures["mean_luminance"] = lum
        measures["mean_luminance_note"] = "measured on the degraded frames, linear light"
        sidecar["measures"] = measures
        if "degradations" in source:  # degrading a degraded stimulus: keep the history
            record["degradations"] = source["degradations"] + record["degradations"]
    else:
        sidecar = {
            "format": "lipstim-stimulus/1",
            "fps": f"{fps.numerator}/{fps.denominator}",
            "measures": {"mean_luminance": lum},
        }
    sidecar.update(record)
    sidecar["frame_count"] = count
    sidecar["duration_s"] = round(float(count / fps), 9)
    sidecar["derived_from"] = derived
    sidecar["condition"] = condition or condition_name(
        [Spec(r["name"]) for r in record["degradations"]]
    )
    sidecar.setdefault("encoding", {})
    sidecar["encoding"] = {**sidecar["encoding"], "crf": crf, "transfer": TRANSFER}
    sidecar.pop("frames", None)  # the input's frames are not degraded
    sidecar["encoding"].pop("frames", None)
    sidecar["encoding"].pop("webm", None)
    if extra["webm"] is not None:
        sidecar["encoding"]["webm"] = {"transfer": TRANSFER, **extra["webm_encoding"]}
    if extra["audio"] is not None:
        if not isinstance(sidecar.get("audio"), dict):
            samples, rate = extra["audio"]
            sidecar["audio"] = {"rate_hz": int(rate), "samples": len(samples), "source": "samples"}
    elif info.has_audio:
        audio = sidecar.get("audio")
        sidecar["audio"] = {
            **(audio if isinstance(audio, dict) else {}),
            "carried": {
                "from": derived["video"],
                "how": "stream copy: the input's audio packets and timestamps, not re-encoded",
            },
        }
    else:
        sidecar.pop("audio", None)
        sidecar.pop("audio_offset_ms", None)
    sidecar["files"] = files
    sidecar["sha256"] = {name: sha256(out_mp4.parent / name) for name in files.values()}
    write_atomic(
        stem.with_name(stem.name + ".json"), json.dumps(sidecar, indent=2, sort_keys=True) + "\n"
    )
    return sidecar


def equalise_set(
    videos: Sequence[str | Path],
    out_dir: str | Path,
    before: Sequence[Spec] = (),
    target_mean: float | None = None,
    target_rms: float | None = None,
    per: str = "stimulus",
    crf: int | None = None,
    condition: str | None = None,
    progress: Callable[[str, int, int], None] | None = None,
) -> dict:
    """Equalise mean luminance and RMS contrast across a set of videos.

    Each video is degraded by ``before`` (if any) and then mapped to the targets (default:
    the averages over the set) with ``equalise``, per stimulus (one mapping per video,
    keeping its changes over time) or per frame.  Outputs go to ``out_dir`` under the same
    names.  Writes ``out_dir/equalisation.json``: the targets, each input's statistics and
    each output's as measured on the decoded file.  Returns that record.  ``progress`` is
    called as ``progress(video_name, frames_done, frames_total)`` while each video is written.
    """
    out_dir = Path(out_dir)
    videos = [Path(v) for v in videos]
    if not videos:
        raise LipstimError("no videos to equalise")
    names = [v.name for v in videos]
    if len(set(names)) != len(names):
        raise LipstimError("two videos with the same file name; give each a distinct name")
    stats = []
    for v in videos:
        info = video_info(v)
        chain = Chain(
            list(before), (info.width, info.height), TRANSFER, _framing_source(sidecar_of(v))
        )
        frames = (chain.before_equalise(f, n) for n, f in enumerate(iter_frames(v)))
        if per == "stimulus":
            stats.append(light_stats(frames))
        else:
            each = np.array([light_stats(f) for f in frames])
            stats.append(tuple(each.mean(axis=0)))
    means, rmss = np.array(stats).T
    tm = float(means.mean()) if target_mean is None else float(target_mean)
    tr = float(rmss.mean()) if target_rms is None else float(target_rms)
    eq = make_spec("equalise", {"mean": tm, "rms": tr, "per": per}, "equalise_set")
    outputs = []
    for v, st in zip(videos, stats, strict=True):
        out = out_dir / v.name
        sc = degrade_video(
            v,
            out,
            [*before, eq],
            crf=crf,
            condition=condition,
            source_stats=st if per == "stimulus" else None,
            progress=(lambda d, t, name=v.name: progress(name, d, t)) if progress else None,
        )
        decoded = (to_linear(f, TRANSFER) for f in iter_frames(out))
        if per == "stimulus":
            achieved = light_stats(decoded)
        else:
            achieved = tuple(np.array([light_stats(f) for f in decoded]).mean(axis=0))
        outputs.append(
            {
                "video": v.name,
                "source_mean": round(st[0], 6),
                "source_rms": round(st[1], 6),
                "output_mean": round(achieved[0], 6),
                "output_rms": round(achieved[1], 6),
                "clipped_fraction": sc["clipped_fraction"],
            }
        )
    record = {
        "format": "lipstim-equalisation/1",
        "per": per,
        "target_mean": round(tm, 6),
        "target_rms": round(tr, 6),
        "target_mean_from": "given" if target_mean is not None else "set average",
        "target_rms_from": "given" if target_rms is not None else "set average",
        "before": [str(s) for s in before],
        "statistic": "mean relative luminance Y (BT.709 weights, linear light); RMS contrast = std(Y)/mean(Y)",
        "stimuli": outputs,
    }
    write_atomic(out_dir / "equalisation.json", json.dumps(record, indent=2) + "\n")
    return record
