"""Looking at a set: contact sheets, track plots and an HTML index page.

* :func:`contact_sheet`: one PNG per stimulus, a row of key frames, one per phoneme, each
  the frame on screen at the phoneme's midpoint (frame ``floor(mid * fps)``, since frame n
  is shown from n / fps to (n + 1) / fps), labelled with the phoneme, the time and the frame
  number (Pillow), converted from the video's BT.709 code values to sRGB through linear light
  (frames narrower than 160 px, e.g. mouth crops, are enlarged by whole pixels);
* :func:`track_plot`: the jaw angle, the active muscle tracks and the measured lip aperture
  against time, over the phoneme tier (matplotlib, its Agg canvas only: no pyplot state);
* :func:`index_page`: ``index.html`` with every video embedded (``<video controls
  preload="auto">``, relative paths), a table of the stimuli, and links to the trial lists,
  the review images and the validation report.  A small script writes the duration the
  browser reads from each file into the page (``data-browser-duration``), beside the
  sidecar's ``duration_s``; ``tools/browser_check.py`` reads it back from headless Chromium.

Every file goes through :func:`stimuli.encode.frames.write_png` or
:func:`stimuli.encode.files.write_atomic`.
"""

from __future__ import annotations

import html
import math
import os
from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path

import numpy as np

from stimuli.designs.video.decode import frames_at
from stimuli.designs.video.light import to_code, to_linear
from stimuli.encode.files import write_atomic
from stimuli.encode.frames import write_png

REVIEW_DIR = "review"
TILE_MAX_WIDTH = 320  # larger frames are scaled down to this
TILE_MIN_WIDTH = 160  # smaller ones are enlarged by whole pixels to at least this


def key_frames(sidecar: dict) -> list[tuple[int, dict]]:
    """``(frame, phoneme)`` for each phoneme: the frame on screen at its midpoint."""
    fps = Fraction(sidecar["fps"])
    last = int(sidecar["frame_count"]) - 1
    out = []
    for seg in sidecar.get("phonemes", []):
        mid = Fraction(str(seg["start"])) / 2 + Fraction(str(seg["end"])) / 2
        out.append((min(max(math.floor(mid * fps), 0), last), seg))
    return out


def _font(size: int):
    from PIL import ImageFont

    return ImageFont.load_default(size=size)


def contact_sheet(video: str | Path, sidecar: dict, out_png: str | Path) -> Path:
    """Write the key-frame contact sheet of one stimulus; returns its path."""
    from PIL import Image, ImageDraw

    keys = key_frames(sidecar)
    if not keys:  # a video without phonemes (degraded with no sidecar beside it): the
        # first, middle and last frames
        last = max(int(sidecar.get("frame_count", 1)) - 1, 0)
        fps = float(Fraction(sidecar.get("fps", "30")))
        keys = [(n, {"symbol": f"frame {n}", "start": n / fps, "end": n / fps})
                for n in sorted({0, last // 2, last})]  # fmt: skip
    frames = frames_at(video, [n for n, _ in keys])
    h, w = next(iter(frames.values())).shape[:2]
    if w < TILE_MIN_WIDTH:  # small (cropped) frames: whole-pixel enlargement, room for labels
        k = math.ceil(TILE_MIN_WIDTH / w)
        tw, th, resample = w * k, h * k, Image.Resampling.NEAREST
    else:
        scale = min(1.0, TILE_MAX_WIDTH / w)
        tw, th = max(1, round(w * scale)), max(1, round(h * scale))
        resample = Image.Resampling.LANCZOS
    label_h = 20
    font = _font(13)
    title_h = label_h + 4
    pad = 4
    sheet = Image.new(
        "RGB", (pad + len(keys) * (tw + pad), title_h + th + 2 * label_h + pad), "white"
    )
    draw = ImageDraw.Draw(sheet)
    title = f"{Path(video).name}   {sidecar.get('input', '')}   {sidecar.get('fps', '')} fps"
    draw.text((pad, 2), title, fill="black", font=font)
    for i, (n, seg) in enumerate(keys):
        srgb = to_code(to_linear(frames[n], "bt709"), "srgb")
        tile = Image.fromarray(srgb)
        if (tw, th) != (w, h):
            tile = tile.resize((tw, th), resample)
        x = pad + i * (tw + pad)
        sheet.paste(tile, (x, title_h))
        draw.text((x + 2, title_h + th + 2), seg["symbol"], fill="black", font=font)
        when = f"{0.5 * (seg['start'] + seg['end']):.3f} s  frame {n}"
        draw.text((x + 2, title_h + th + 2 + label_h), when, fill="dimgray", font=font)
    meta = {
        "lipstim:stimulus": Path(video).name,
        "lipstim:key_frames": ",".join(str(n) for n, _ in keys),
        "lipstim:phonemes": ",".join(seg["symbol"] for _, seg in keys),
    }
    return write_png(out_png, np.asarray(sheet), meta)


TALKER_GRID = "talkers.png"


def talker_grid(stimuli: Sequence, out_png: str | Path) -> Path | None:
    """Write the talker x phoneme grid of a set with more than one face (a design's ``face``
    factor): a row per talker, a column per consonant, each cell the frame on screen at the
    consonant's midpoint in that talker's first stimulus of it.  Returns None (and writes
    nothing) for a set of one face."""
    from PIL import Image, ImageDraw

    cells: dict[tuple[str, str], tuple] = {}
    for s in stimuli:
        face = str(s.sidecar.get("model", {}).get("face", ""))
        symbol = str(s.consonant).upper()
        for n, seg in key_frames(s.sidecar):
            if seg["symbol"].rstrip("012") == symbol and (face, symbol) not in cells:
                cells[face, symbol] = (s.video, n, seg)
    faces = list(dict.fromkeys(f for f, _ in cells))
    symbols = list(dict.fromkeys(sym for _, sym in cells))
    if len(faces) < 2 or not symbols:
        return None
    tiles = {}
    for key, (video, n, _) in cells.items():
        frame = frames_at(video, [n])[n]
        tile = Image.fromarray(to_code(to_linear(frame, "bt709"), "srgb"))
        scale = min(1.0, TILE_MAX_WIDTH / tile.width)
        if tile.width < TILE_MIN_WIDTH:
            scale = math.ceil(TILE_MIN_WIDTH / tile.width)
        tiles[key] = tile.resize((round(tile.width * scale), round(tile.height * scale)))
    tw, th = next(iter(tiles.values())).size
    pad, label_w, head_h = 4, 90, 20
    font = _font(13)
    sheet = Image.new("RGB", (label_w + len(symbols) * (tw + pad), head_h + len(faces) * (th + pad)),
                      "white")  # fmt: skip
    draw = ImageDraw.Draw(sheet)
    for j, sym in enumerate(symbols):
        draw.text((label_w + j * (tw + pad) + 2, 2), f"/{sym}/", fill="black", font=font)
    for i, face in enumerate(faces):
        y = head_h + i * (th + pad)
        draw.text((2, y + th // 2 - 7), face, fill="black", font=font)
        for j, sym in enumerate(symbols):
            if (face, sym) in tiles:
                sheet.paste(tiles[face, sym], (label_w + j * (tw + pad), y))
    meta = {"lipstim:talkers": ",".join(faces), "lipstim:phonemes": ",".join(symbols)}
    return write_png(out_png, np.asarray(sheet), meta)


def _read_tracks(path: Path, fps: Fraction):
    from coarticulation.tracks import Tracks

    return Tracks.from_csv(path, fps=fps)


def track_plot(sidecar: dict, tracks_csv: str | Path | None, out_png: str | Path) -> Path:
    """Plot a stimulus's tracks and lip aperture over its phoneme tier; returns the path."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fps = Fraction(sidecar["fps"])
    aperture = sidecar.get("measures", {}).get("lip_aperture_mm")
    tracks = _read_tracks(Path(tracks_csv), fps) if tracks_csv else None
    panels = ["jaw", "muscles"] if tracks is not None else []
    if aperture is not None:
        panels.append("aperture")
    fig = Figure(figsize=(9, 1.9 * len(panels) + 1.0), dpi=100)
    FigureCanvasAgg(fig)
    ratios = [3] * len(panels) + [1]
    axes = fig.subplots(len(panels) + 1, 1, sharex=True, gridspec_kw={"height_ratios": ratios})
    axes = list(np.atleast_1d(axes))
    duration = float(sidecar.get("duration_s", int(sidecar["frame_count"]) / fps))
    for ax, panel in zip(axes, panels, strict=False):
        if panel == "jaw":
            ax.plot(tracks.times, tracks.channel("jaw_deg"), color="black", lw=1.5)
            ax.set_ylabel("jaw (deg)")
        elif panel == "muscles":
            for name in tracks.channels:
                values = tracks.channel(name)
                if name != "jaw_deg" and np.abs(values).max() > 1e-6:
                    ax.plot(tracks.times, values, lw=1.2, label=name)
            ax.set_ylabel("activation")
            ax.set_ylim(-0.05, 1.05)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7, ncol=3, loc="upper right", frameon=False)
        else:
            t = np.arange(len(aperture)) / float(fps)
            ax.step(t, aperture, where="post", color="tab:red", lw=1.5)
            ax.set_ylabel("lip aperture (mm)")
        ax.grid(alpha=0.3)
    tier = axes[-1]
    for k, seg in enumerate(sidecar.get("phonemes", [])):
        colour = "#dddddd" if seg["symbol"] == "sil" else ("#9ecae1" if k % 2 else "#c6dbef")
        tier.axvspan(seg["start"], seg["end"], color=colour)
        tier.text(0.5 * (seg["start"] + seg["end"]), 0.5, seg["symbol"], ha="center", va="center")
    for ax in axes:
        for seg in sidecar.get("phonemes", []):
            ax.axvline(seg["start"], color="grey", lw=0.5)
    tier.set_yticks([])
    tier.set_xlim(0, duration)
    tier.set_xlabel("time (s); frame n at n / fps")
    axes[0].set_title(f"{sidecar.get('files', {}).get('video', '')}  {sidecar.get('input', '')}")
    fig.tight_layout()
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    return write_png(out_png, np.ascontiguousarray(rgba[:, :, :3]), {"lipstim:plot": "tracks"})


def _rel(path: Path, base: Path) -> str:
    return Path(os.path.relpath(Path(path).resolve(), base.resolve())).as_posix()


def _esc(value) -> str:
    return html.escape(str(value), quote=True)


SCRIPT = """
(function () {
  var videos = document.querySelectorAll("video[data-stimulus]");
  var done = 0;
  function settle(v, attr, value) {
    v.setAttribute(attr, value);
    var cell = document.getElementById("browser-" + v.id);
    if (cell) { cell.textContent = value; }
    done += 1;
    document.body.setAttribute("data-videos-settled", done + "/" + videos.length);
  }
  videos.forEach(function (v) {
    if (v.readyState >= 1) { settle(v, "data-browser-duration", v.duration.toFixed(6)); return; }
    v.addEventListener("loadedmetadata", function () {
      settle(v, "data-browser-duration", v.duration.toFixed(6));
    }, {once: true});
    v.addEventListener("error", function () {
      settle(v, "data-browser-error", v.error ? "MediaError " + v.error.code : "error");
    }, {once: true});
  });
})();
"""

STYLE = """
body { font-family: sans-serif; margin: 1.5em; color: #222; }
table { border-collapse: collapse; margin: 1em 0; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; font-size: 0.9em; }
th { background: #f0f0f0; }
.pass { color: #1a7f37; } .warning { color: #9a6700; } .fail { color: #cf222e; font-weight: bold; }
figure { display: inline-block; margin: 0.5em; vertical-align: top; }
figcaption { font-size: 0.85em; }
img.sheet { max-width: 100%; }
"""


def index_page(
    stimuli: Sequence,
    out_dir: str | Path,
    validation: dict | None = None,
    extra_links: Sequence[tuple[str, str]] = (),
    title: str = "lipstim stimulus set",
) -> Path:
    """Write ``out_dir/index.html`` for ``stimuli`` (:class:`stimuli.designs.quality.trials.Stimulus`);
    links whose files exist in ``out_dir`` are listed (trial lists, validation report, lists)."""
    base = Path(out_dir)
    status = {}
    if validation:
        status = {s["sidecar"]: s["status"] for s in validation.get("stimuli", [])}
    links = [
        (name, label)
        for name, label in (
            ("conditions.csv", "PsychoPy conditions file"),
            ("timeline.json", "jsPsych timeline"),
            ("stimuli.csv", "stimulus metadata"),
            ("lists/lists.json", "counterbalanced lists"),
            ("validation.txt", "validation report"),
            ("validation.json", "validation report (JSON)"),
            ("equalisation.json", "luminance equalisation"),
        )
        if (base / name).is_file()
    ] + list(extra_links)
    rows, figures = [], []
    for i, s in enumerate(stimuli):
        sc = s.sidecar
        vid = f"v{i}"
        src = _rel(s.video, base)
        stem = s.video.stem
        sheet = base / REVIEW_DIR / f"{stem}.contact.png"
        plot = base / REVIEW_DIR / f"{stem}.tracks.png"
        measured = base / REVIEW_DIR / f"{s.sidecar_path.stem}.measures.csv"
        st = status.get(s.sidecar_path.name, "")
        review_links = " ".join(
            f'<a href="{_esc(_rel(p, base))}">{label}</a>'
            for p, label in ((sheet, "key frames"), (plot, "tracks"), (measured, "measures"))
            if p.is_file()
        )
        rows.append(
            "<tr>"
            f'<td><a href="#{vid}">{_esc(s.video.name)}</a></td>'
            f"<td>{_esc(sc.get('input', ''))}</td><td>{_esc(s.consonant)}</td>"
            f"<td>{_esc(s.vowel)}</td><td>{_esc(s.condition)}</td><td>{s.repetition}</td>"
            f"<td>{_esc(sc.get('frame_count', ''))}</td><td>{_esc(sc.get('fps', ''))}</td>"
            f"<td>{_esc(sc.get('duration_s', ''))}</td>"
            f'<td id="browser-{vid}">(not loaded)</td>'
            f'<td class="{_esc(st)}">{_esc(st)}</td><td>{review_links}</td>'
            "</tr>"
        )
        size = sc.get("frame_size", sc.get("render", {}))
        width = f' width="{int(size["width"])}"' if size.get("width") else ""
        height = f' height="{int(size["height"])}"' if size.get("height") else ""
        sheet_img = (
            f'<br><img class="sheet" src="{_esc(_rel(sheet, base))}" alt="key frames of '
            f'{_esc(s.video.name)}">'
            if sheet.is_file()
            else ""
        )
        figures.append(
            f'<figure id="fig-{vid}"><video id="{vid}" controls preload="auto"{width}{height} '
            f'src="{_esc(src)}" data-stimulus="{_esc(src)}" '
            f'data-expected-duration="{_esc(sc.get("duration_s", ""))}"></video>'
            f"<figcaption>{_esc(s.video.name)}: {_esc(sc.get('input', ''))}, "
            f"{_esc(s.condition)}</figcaption>{sheet_img}</figure>"
        )
    grid = base / REVIEW_DIR / TALKER_GRID
    grid_html = (
        f'<h2>Talkers</h2><p>Each talker at each consonant\'s midpoint.</p><img class="sheet" '
        f'src="{_esc(_rel(grid, base))}" alt="talker by phoneme grid">'
        if grid.is_file()
        else ""
    )
    summary = ""
    if validation:
        v = validation["summary"]
        summary = (
            f"<p>Validation: {v['pass']} pass, {v['warning']} with warnings, "
            f'{v["fail"]} fail (<a href="validation.txt">report</a>).</p>'
        )
    link_html = "".join(f'<li><a href="{_esc(h)}">{_esc(h)}</a>: {_esc(t)}</li>' for h, t in links)
    doc = f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{_esc(title)}</title>
<style>{STYLE}</style>
</head>
<body>
<h1>{_esc(title)}</h1>
<p>{len(stimuli)} stimuli. Frame n is shown at n / fps. The "browser" column is the duration
this browser reads from each file; "sidecar" is the duration lipstim recorded.</p>
{summary}
<ul>{link_html}</ul>
<table>
<thead><tr><th>video</th><th>input</th><th>consonant</th><th>vowel</th><th>condition</th>
<th>rep.</th><th>frames</th><th>fps</th><th>sidecar (s)</th><th>browser (s)</th>
<th>validation</th><th>review</th></tr></thead>
<tbody>
{chr(10).join(rows)}
</tbody>
</table>
{grid_html}{chr(10).join(figures)}
<script>{SCRIPT}</script>
</body>
</html>
"""
    return write_atomic(base / "index.html", doc)


def review_set(stimuli: Sequence, out_dir: str | Path, validation: dict | None = None) -> dict:
    """Contact sheet and track plot for every stimulus (in ``out_dir/review/``), then the
    index page.  Returns the written paths by kind."""
    base = Path(out_dir)
    folder = base / REVIEW_DIR
    folder.mkdir(parents=True, exist_ok=True)
    written = {"contact": [], "tracks": []}
    for s in stimuli:
        stem = s.video.stem
        written["contact"].append(contact_sheet(s.video, s.sidecar, folder / f"{stem}.contact.png"))
        tracks = s.sidecar.get("files", {}).get("tracks")
        tracks_path = s.sidecar_path.parent / tracks if tracks else None
        if tracks_path is not None and not tracks_path.is_file():
            tracks_path = None
        written["tracks"].append(track_plot(s.sidecar, tracks_path, folder / f"{stem}.tracks.png"))
    grid = talker_grid(stimuli, folder / TALKER_GRID)
    if grid is None:
        (folder / TALKER_GRID).unlink(missing_ok=True)  # a grid of an earlier, larger set
    else:
        written["talkers"] = [grid]
    written["index"] = index_page(stimuli, base, validation)
    return written
