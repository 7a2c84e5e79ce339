"""Render an energy report's report.html in headless Chromium to a PNG, to look at it as a reader would.

    python scripts/40_report_screenshot.py runs/NAME/report.html [--out runs/NAME/report.png]
        [--width 1200] [--height 3000]

Needs Debian's chromium (`apt-get install chromium`); prints the PNG's path and size. The browser runs
with a fresh profile, no network services and no sandbox (a container has no user namespaces).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome")


def find_chromium() -> str | None:
    """Path of a Chromium executable on PATH, or None."""
    return next((p for p in map(shutil.which, CHROMIUM_NAMES) if p), None)


def screenshot(
    html: Path, png: Path, width: int = 1200, height: int = 3000, timeout_s: float = 60.0
) -> Path:
    """Render `html` to `png` (width x height CSS pixels); raises RuntimeError if Chromium is absent or fails."""
    exe = find_chromium()
    if exe is None:
        raise RuntimeError("chromium not found: apt-get install chromium")
    html, png = Path(html).resolve(), Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="gaik-chromium-") as profile:
        cmd = [
            exe,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            f"--user-data-dir={profile}",
            f"--screenshot={png}",
            f"--window-size={width},{height}",
            html.as_uri(),
        ]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    if proc.returncode != 0 or not png.is_file():
        raise RuntimeError(
            f"chromium failed (exit {proc.returncode}): {proc.stderr.strip().splitlines()[-1:]}"
        )
    return png


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("html", type=Path)
    p.add_argument(
        "--out", type=Path, default=None, help="PNG path (default: report.png beside the HTML)"
    )
    p.add_argument("--width", type=int, default=1200)
    p.add_argument("--height", type=int, default=3000)
    args = p.parse_args(argv)
    if not args.html.is_file():
        print(f"{args.html}: not found", file=sys.stderr)
        return 2
    try:
        png = screenshot(
            args.html, args.out or args.html.with_name("report.png"), args.width, args.height
        )
    except (RuntimeError, subprocess.TimeoutExpired) as exc:
        print(f"screenshot: {exc}", file=sys.stderr)
        return 2
    print(f"{png} ({png.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
