#!/usr/bin/env python3
"""Check that a stimulus set's videos play in a browser, with the durations lipstim recorded.

    python tools/browser_check.py SET_DIR [--chromium /usr/bin/chromium] [--file] [--json]

It serves ``SET_DIR`` on 127.0.0.1 (an in-process HTTP server with byte-range support, as a
real web server has; ``--file`` loads ``file://`` instead), opens ``SET_DIR/index.html``
(written by ``lipstim vcv`` / ``lipstim review``) in headless Chromium, and reads back the
DOM after the page's script has written each video's ``video.duration`` into the
``data-browser-duration`` attribute (or ``data-browser-error`` if the browser cannot decode
it).  Each duration is compared with the sidecar's ``duration_s``
(``data-expected-duration``).

Chromium is Debian's ``chromium`` package (``apt-get install -y chromium``); it runs with
``--headless --no-sandbox --disable-gpu --disable-quic --no-first-run
--disable-background-networking --disable-component-update --disable-sync
--user-data-dir=<fresh temporary folder> --autoplay-policy=no-user-gesture-required``, and
``--dump-dom`` with a virtual-time budget so that it returns once the page is idle.

Exit status: 0 every video loaded and matches within ``--tolerance`` seconds (default 0.001);
1 a video failed to load or differs; 2 usage error; 3 Chromium is not installed.
"""

from __future__ import annotations

import argparse
import functools
import http.server
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
from html.parser import HTMLParser
from pathlib import Path

FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--autoplay-policy=no-user-gesture-required",
    "--mute-audio",
)
DEFAULT_CHROMIUM = "/usr/bin/chromium"


class RangeHandler(http.server.SimpleHTTPRequestHandler):
    """``http.server``'s static handler plus single byte ranges (``Range: bytes=a-b``), which
    browsers use to fetch video; quiet."""

    def log_message(self, *args):
        pass

    def send_head(self):
        rng = self.headers.get("Range")
        path = self.translate_path(self.path)
        if not rng or not rng.startswith("bytes=") or not os.path.isfile(path):
            return super().send_head()
        size = os.path.getsize(path)
        first, _, last = rng[len("bytes=") :].split(",")[0].partition("-")
        try:
            start = int(first) if first else max(0, size - int(last))
            end = int(last) if (first and last) else size - 1
        except ValueError:
            return super().send_head()
        if start >= size:
            self.send_error(416)
            return None
        end = min(end, size - 1)
        f = open(path, "rb")  # closed by SimpleHTTPRequestHandler.do_GET
        f.seek(start)
        self.send_response(206)
        self.send_header("Content-Type", self.guess_type(path))
        self.send_header("Accept-Ranges", "bytes")
        self.send_header("Content-Range", f"bytes {start}-{end}/{size}")
        self.send_header("Content-Length", str(end - start + 1))
        self.end_headers()
        return _Limited(f, end - start + 1)


class _Limited:
    """A file object that reads at most ``n`` bytes (for a range response)."""

    def __init__(self, f, n):
        self.f, self.n = f, n

    def read(self, size=-1):
        if self.n <= 0:
            return b""
        size = self.n if size < 0 else min(size, self.n)
        data = self.f.read(size)
        self.n -= len(data)
        return data

    def close(self):
        self.f.close()


class _Videos(HTMLParser):
    def __init__(self):
        super().__init__()
        self.videos = []
        self.body = {}

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "video" and "data-stimulus" in a:
            self.videos.append(a)
        elif tag == "body":
            self.body = a


def serve(folder: Path):
    """Start an HTTP server for ``folder`` on 127.0.0.1 (a free port); returns it."""
    handler = functools.partial(RangeHandler, directory=str(folder))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


def dump_dom(url: str, chromium: str, timeout: float, budget_ms: int) -> str:
    """The DOM of ``url`` after headless Chromium has run it (``--dump-dom``)."""
    with tempfile.TemporaryDirectory(prefix="lipstim-chromium-") as profile:
        cmd = [
            chromium,
            *FLAGS,
            f"--user-data-dir={profile}",
            f"--virtual-time-budget={budget_ms}",
            "--dump-dom",
            url,
        ]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0 or "<html" not in proc.stdout:
        tail = proc.stderr.strip().splitlines()[-3:]
        raise RuntimeError(f"chromium exited {proc.returncode}: {' / '.join(tail)}")
    return proc.stdout


def check(
    folder: str | Path,
    chromium: str = DEFAULT_CHROMIUM,
    use_file: bool = False,
    timeout: float = 120.0,
    budget_ms: int = 20000,
    tolerance: float = 0.001,
) -> dict:
    """Load ``folder/index.html`` in Chromium; returns each video's expected and browser
    duration, and whether all loaded and matched."""
    folder = Path(folder).resolve()
    if not (folder / "index.html").is_file():
        raise FileNotFoundError(f"{folder}/index.html (write it with lipstim vcv or review)")
    server = None
    if use_file:
        url = (folder / "index.html").as_uri()
    else:
        server = serve(folder)
        url = f"http://127.0.0.1:{server.server_address[1]}/index.html"
    try:
        dom = dump_dom(url, chromium, timeout, budget_ms)
    finally:
        if server is not None:
            server.shutdown()
            server.server_close()
    parser = _Videos()
    parser.feed(dom)
    rows = []
    for v in parser.videos:
        expected = float(v["data-expected-duration"]) if v.get("data-expected-duration") else None
        seen = v.get("data-browser-duration")
        seen = float(seen) if seen not in (None, "") else None
        ok = seen is not None and expected is not None and abs(seen - expected) <= tolerance
        rows.append(
            {
                "video": v["data-stimulus"],
                "expected_s": expected,
                "browser_s": seen,
                "difference_s": None if seen is None or expected is None else seen - expected,
                "error": v.get("data-browser-error"),
                "ok": ok,
            }
        )
    version = subprocess.run([chromium, "--version"], capture_output=True, text=True).stdout.strip()
    return {
        "url": url,
        "chromium": version,
        "settled": parser.body.get("data-videos-settled"),
        "tolerance_s": tolerance,
        "videos": rows,
        "ok": bool(rows) and all(r["ok"] for r in rows),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folder", type=Path, help="a set folder with index.html")
    ap.add_argument("--chromium", default=os.environ.get("CHROMIUM", DEFAULT_CHROMIUM))
    ap.add_argument("--file", action="store_true", help="load file:// instead of HTTP")
    ap.add_argument("--tolerance", type=float, default=0.001, help="seconds (default 0.001)")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds for Chromium")
    ap.add_argument("--json", action="store_true", help="print the result as JSON")
    args = ap.parse_args(argv)
    exe = shutil.which(args.chromium) or (args.chromium if os.path.isfile(args.chromium) else None)
    if exe is None:
        print(
            f"browser_check: {args.chromium} not found; install it with "
            "'apt-get install -y chromium' (or pass --chromium PATH)",
            file=sys.stderr,
        )
        return 3
    try:
        result = check(args.folder, exe, args.file, args.timeout, tolerance=args.tolerance)
    except (FileNotFoundError, RuntimeError, subprocess.TimeoutExpired) as exc:
        print(f"browser_check: {exc}", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"{result['chromium']}  {result['url']}  (settled {result['settled']})")
        for r in result["videos"]:
            seen = "not loaded" if r["browser_s"] is None else f"{r['browser_s']:.6f} s"
            exp = "?" if r["expected_s"] is None else f"{r['expected_s']:.6f} s"
            err = f"  {r['error']}" if r["error"] else ""
            print(
                f"  {'ok  ' if r['ok'] else 'FAIL'}  {r['video']:<24} browser {seen}  sidecar {exp}{err}"
            )
    return 0 if result["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
