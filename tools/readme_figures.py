"""Render the pictures of docs/getting-started.md into docs/figures/readme/ with lipstim.

Run from the repository root (about a minute on two cores):

    python tools/readme_figures.py [--out docs/figures/readme] [--work DIR]

Each picture is made from what a ``lipstim`` command writes, run in a fresh process as a
user runs it (``python -m stimuli ...``).  The commands are those of the getting-started
walk-through, plus ``--size 160x120`` so that the pictures stay small (the batch design has
its own size, 320x240):

  vcv_contact.png   lipstim vcv --consonants b,d,g --vowels a: review/{aba,ada,aga}.contact.png
                    (the set's own contact sheets, one frame per phoneme), stacked
  vcv_tracks.png    the same set's review/aba.tracks.png, as written
  index.png         the set's index.html in headless Chromium (file://, 900x700), when
                    /usr/bin/chromium exists; otherwise left as it is, and the script says so
  continuum.png     lipstim continuum b d --steps 7 --view mouth: each step's frame on screen
                    at the consonant release, with its alpha and the lip aperture the sidecar
                    measured in that frame
  mcgurk.png        lipstim mcgurk --visual g --audio b --offsets-ms -100,0,100 --view mouth:
                    the video's frames around its release, and each file's decoded audio
                    (PyAV) with the video's release and the audio's burst (sidecar) marked
  batch.png         lipstim batch docs/examples/first-batch.toml: each stimulus's frame at the
                    middle of its consonant, consonant x degradation
  faces.png         lipstim still --face NAME --size 240x180 for each preset of lipstim face
                    --list

Rendering, encoding and the PNG writers are deterministic, so a rerun on the same machine
gives the same bytes (matplotlib figures are saved without a Software tag or date).
``--work DIR`` keeps the commands' outputs there instead of a temporary folder.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
from fractions import Fraction
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SIZE = "160x120"
BATCH_DESIGN = ROOT / "docs" / "examples" / "first-batch.toml"
CHROMIUM = "/usr/bin/chromium"
DPI = 100
MAX_BYTES = 150 * 1024  # per picture


def lipstim(*args) -> str:
    """Run ``python -m stimuli ARGS`` in a fresh process; its stdout (exit on failure)."""
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    cmd = [sys.executable, "-m", "stimuli", *map(str, args)]
    print("  $ lipstim " + " ".join(map(str, args)), flush=True)
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env, timeout=900)
    if proc.returncode != 0:
        sys.exit(f"readme_figures: lipstim {' '.join(map(str, args))} failed:\n{proc.stderr}")
    return proc.stdout


def font(size: int):
    from PIL import ImageFont

    return ImageFont.load_default(size=size)


def save_png(image, path: Path) -> None:
    image.save(path, format="PNG", optimize=True)


def save_figure(fig, path: Path) -> None:
    fig.savefig(path, format="png", dpi=DPI, metadata={"Software": None})


def frame_at(t: float, fps: Fraction) -> int:
    """The frame on screen at time ``t`` (s): frame n is shown from n / fps to (n + 1) / fps."""
    return math.floor(Fraction(t).limit_denominator(10**9) * fps)


def vcv_figures(work: Path, out: Path) -> Path:
    from PIL import Image

    folder = work / "set"
    lipstim("vcv", "--consonants", "b,d,g", "--vowels", "a", "--size", SIZE, "-o", folder, "-q")
    sheets = [Image.open(folder / "review" / f"{t}.contact.png") for t in ("aba", "ada", "aga")]
    w = max(s.width for s in sheets)
    stacked = Image.new("RGB", (w, sum(s.height for s in sheets)), "white")
    y = 0
    for s in sheets:
        stacked.paste(s, (0, y))
        y += s.height
    save_png(stacked, out / "vcv_contact.png")
    shutil.copyfile(folder / "review" / "aba.tracks.png", out / "vcv_tracks.png")
    return folder


def index_screenshot(folder: Path, work: Path, out: Path) -> bool:
    """The set's index.html as headless Chromium shows it; False if there is no Chromium."""
    if not Path(CHROMIUM).exists():
        print(f"  (no {CHROMIUM}: index.png left as it is; apt-get install -y chromium)")
        return False
    from browser_check import FLAGS

    shot = work / "index-shot.png"
    profile = Path(tempfile.mkdtemp(prefix="lipstim-chromium-", dir=work))
    cmd = [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", "--hide-scrollbars",
           "--window-size=900,700", "--virtual-time-budget=10000", f"--screenshot={shot}",
           (folder / "index.html").resolve().as_uri()]  # fmt: skip
    print("  $ chromium --headless --screenshot ... index.html", flush=True)
    subprocess.run(cmd, capture_output=True, timeout=120, check=False)
    if not shot.is_file():
        sys.exit("readme_figures: Chromium wrote no screenshot")
    from PIL import Image

    save_png(Image.open(shot).convert("RGB"), out / "index.png")
    return True


def continuum_figure(work: Path, out: Path) -> None:
    from PIL import Image, ImageDraw

    from stimuli.designs.video.decode import frames_at

    folder = work / "continuum"
    lipstim("continuum", "b", "d", "--steps", "7", "--size", SIZE, "--view", "mouth", "-o",
            folder, "-q")  # fmt: skip
    stems = sorted(p.stem for p in folder.glob("aba-ada_s*.json"))
    tiles = []
    for stem in stems:
        sc = json.loads((folder / f"{stem}.json").read_text())
        fps = Fraction(sc["fps"])
        release = sc["continuum"]["release_s"]
        n = frame_at(release, fps)
        frame = frames_at(folder / f"{stem}.mp4", [n])[n]
        aperture = sc["measures"]["lip_aperture_mm"][n]
        tiles.append((stem, sc["continuum"]["alpha"], n, aperture, release, frame))
    tw, th = tiles[0][5].shape[1], tiles[0][5].shape[0]
    title_h, label_h = 22, 36
    sheet = Image.new("RGB", (tw * len(tiles), title_h + th + label_h), "white")
    draw = ImageDraw.Draw(sheet)
    draw.text((4, 4), f"lipstim continuum b d --steps 7 --view mouth: the frame on screen at "
              f"the release ({tiles[0][4]:.2f} s, frame {tiles[0][2]})", fill="black",
              font=font(12))  # fmt: skip
    assert len({(t[2], t[4]) for t in tiles}) == 1, "the steps' releases differ"
    for k, (stem, alpha, _, aperture, _, frame) in enumerate(tiles):
        sheet.paste(Image.fromarray(frame), (k * tw, title_h))
        x, y = k * tw + 3, title_h + th + 2
        draw.text((x, y), f"{stem.split('_')[-1]}  alpha {alpha:.2f}", fill="black", font=font(12))
        draw.text((x, y + 16), f"aperture {aperture:.1f} mm", fill="dimgray", font=font(12))
    save_png(sheet, out / "continuum.png")


def _decode_audio(path: Path):
    """The first audio stream as float mono samples in [-1, 1] and the rate (PyAV)."""
    import av
    import numpy as np

    chunks = []
    with av.open(str(path)) as c:
        stream = c.streams.audio[0]
        rate = stream.codec_context.sample_rate
        for frame in c.decode(audio=0):
            a = frame.to_ndarray()
            a = a[0] if a.ndim == 2 else a
            scale = 1.0 if a.dtype.kind == "f" else float(np.iinfo(a.dtype).max)
            chunks.append(np.asarray(a, dtype=np.float64).reshape(-1) / scale)
    return np.concatenate(chunks), rate


def mcgurk_figure(work: Path, out: Path) -> None:
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from stimuli.designs.video.decode import frames_at

    folder = work / "mcgurk"
    offsets = ("-100", "+0", "+100")
    lipstim("mcgurk", "--visual", "g", "--audio", "b", "--offsets-ms", "-100,0,100", "--size",
            SIZE, "--view", "mouth", "-o", folder, "-q")  # fmt: skip
    sidecars = {o: json.loads((folder / f"V-aga_A-aba_{o}ms.json").read_text()) for o in offsets}
    first = sidecars["+0"]
    fps = Fraction(first["fps"])
    video_s = first["design"]["anchor"]["video_s"]
    n0 = first["design"]["anchor"]["video_frame"]
    shown = list(range(n0 - 2, n0 + 3))
    frames = frames_at(folder / "V-aga_A-aba_+0ms.mp4", shown)

    fig = Figure(figsize=(8.0, 6.4), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    top, bottom = fig.subfigures(2, 1, height_ratios=[1.0, 2.1])
    top.suptitle("video (visual /aga/, --view mouth): frames around its release", fontsize=10)
    for ax, n in zip(top.subplots(1, len(shown)), shown, strict=True):
        ax.imshow(frames[n], interpolation="nearest")
        ax.set_xticks([])
        ax.set_yticks([])
        mark = "  release" if n == n0 else ""
        ax.set_title(f"frame {n}  {float(n / fps):.3f} s{mark}", fontsize=8)
    axes = bottom.subplots(len(offsets), 1, sharex=True)
    bottom.suptitle("audio (/aba/) as decoded from each MP4: the burst falls at the video's "
                    "release + the offset", fontsize=10)  # fmt: skip
    lo, hi = video_s - 0.3, video_s + 0.3
    for ax, o in zip(axes, offsets, strict=True):
        sc = sidecars[o]
        samples, rate = _decode_audio(folder / f"V-aga_A-aba_{o}ms.mp4")
        t = np.arange(len(samples)) / rate
        keep = (t >= lo) & (t <= hi)
        ax.plot(t[keep], samples[keep], color="0.25", linewidth=0.5)
        burst = sc["design"]["anchor"]["audio_s"]
        ax.axvline(video_s, color="tab:blue", linestyle="--", linewidth=1.2,
                   label=f"video release {video_s:.3f} s (frame {n0})")  # fmt: skip
        ax.axvline(burst, color="tab:red", linewidth=1.2, label=f"audio burst {burst:.3f} s")
        if abs(burst - video_s) > 0.001:
            ax.annotate("", xy=(burst, 0.8), xytext=(video_s, 0.8),
                        arrowprops={"arrowstyle": "->", "color": "tab:red"})  # fmt: skip
        ax.set_ylim(-1, 1)
        ax.set_yticks([])
        ax.set_ylabel(f"{o} ms", rotation=0, ha="right", va="center", fontsize=9)
        ax.set_title(f"V-aga_A-aba_{o}ms.mp4: burst - release = "
                     f"{sc['design']['anchor']['audio_minus_video_ms']:+.2f} ms", fontsize=8,
                     loc="left")  # fmt: skip
        if o == offsets[0]:
            ax.legend(fontsize=7, loc="lower right", frameon=False, ncol=2)
    axes[-1].set_xlim(lo, hi)
    axes[-1].set_xlabel("time in the file (s)")
    save_figure(fig, out / "mcgurk.png")


def batch_figure(work: Path, out: Path) -> None:
    import tomllib

    from PIL import Image, ImageDraw

    from stimuli.designs.video.decode import frames_at

    folder = work / "batch"
    lipstim("batch", BATCH_DESIGN.relative_to(ROOT), "-o", folder, "--workers", "1", "-q")
    design = tomllib.loads(BATCH_DESIGN.read_text())
    consonants = design["factors"]["consonant"]
    levels = design["factors"]["degradation"]
    tw, th = 200, 150
    title_h, label_h = 22, 18
    sheet = Image.new("RGB", (tw * len(levels), title_h + len(consonants) * (th + label_h)),
                      "white")  # fmt: skip
    draw = ImageDraw.Draw(sheet)
    draw.text((4, 4), "lipstim batch docs/examples/first-batch.toml: consonant x degradation, "
              "the middle of the consonant", fill="black", font=font(12))  # fmt: skip
    for row, c in enumerate(consonants):
        for col, level in enumerate(levels):
            stem = f"a{c}a_{level}"
            sc = json.loads((folder / f"{stem}.json").read_text())
            cons = next(p for p in sc["phonemes"] if p["symbol"].upper() == c.upper())
            n = frame_at((cons["start"] + cons["end"]) / 2, Fraction(sc["fps"]))
            frame = frames_at(folder / f"{stem}.mp4", [n])[n]
            tile = Image.fromarray(frame).resize((tw, th), Image.Resampling.LANCZOS)
            y = title_h + row * (th + label_h)
            sheet.paste(tile, (col * tw, y))
            draw.text((col * tw + 3, y + th + 2), f"{stem}.mp4  frame {n}", fill="black",
                      font=font(12))  # fmt: skip
    save_png(sheet, out / "batch.png")


def faces_figure(work: Path, out: Path) -> None:
    from PIL import Image, ImageDraw

    names = [line.split()[0] for line in lipstim("face", "--list").splitlines() if line.strip()]
    stills = []
    for name in names:
        path = work / "faces" / f"{name}.png"
        lipstim("still", "--face", name, "--size", "240x180", "-o", path, "-q")
        stills.append((name, Image.open(path).convert("RGB")))
    tw, th = stills[0][1].size
    sheet = Image.new("RGB", (tw * len(stills), th + 18), "white")
    draw = ImageDraw.Draw(sheet)
    for k, (name, img) in enumerate(stills):
        sheet.paste(img, (k * tw, 0))
        draw.text((k * tw + 3, th + 2), name, fill="black", font=font(12))
    save_png(sheet, out / "faces.png")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "figures" / "readme")
    ap.add_argument("--work", type=Path, help="keep the commands' outputs here")
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT / "tools"))  # browser_check's Chromium flags
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="lipstim-readme-") as tmp:
        work = args.work or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        folder = vcv_figures(work, args.out)
        index_screenshot(folder, work, args.out)
        continuum_figure(work, args.out)
        mcgurk_figure(work, args.out)
        batch_figure(work, args.out)
        faces_figure(work, args.out)
    total = 0
    for path in sorted(args.out.glob("*.png")):
        size = path.stat().st_size
        total += size
        note = "  (over 150 KiB)" if size > MAX_BYTES else ""
        print(f"{path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}: "
              f"{size / 1024:.0f} KiB{note}")  # fmt: skip
    print(f"total {total / 1024:.0f} KiB")


if __name__ == "__main__":
    main()
