"""A screenshot of the real rerun viewer showing a review (.rrd), headless under Xvfb.

    python tools/review_screenshot.py RUN.rrd OUT.png [--width 1400] [--height 900]

Needs Debian's xvfb and a Vulkan/GL driver (mesa-vulkan-drivers); rerun draws on the CPU there.
The viewer opens on simulation time, so the screenshot shows the review's first moments.
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rrd")
    ap.add_argument("out")
    ap.add_argument("--width", type=int, default=1400)
    ap.add_argument("--height", type=int, default=900)
    a = ap.parse_args()
    if shutil.which("xvfb-run") is None:
        print("xvfb-run not found: apt-get install xvfb mesa-vulkan-drivers", file=sys.stderr)
        return 2
    rerun = os.path.join(os.path.dirname(sys.executable), "rerun")
    with tempfile.TemporaryDirectory() as tmp:
        raw = os.path.join(tmp, "raw.png")
        r = subprocess.run(["xvfb-run", "-a", "-s", f"-screen 0 {2 * a.width}x{2 * a.height}x24", rerun, a.rrd,
                            "--window-size", f"{a.width}x{a.height}", "--screenshot-to", raw],
                           capture_output=True, text=True, timeout=300)
        if r.returncode != 0 or not os.path.exists(raw):
            print(r.stderr[-2000:], file=sys.stderr)
            return 1
        from PIL import Image  # matplotlib's dependency: halve the HiDPI capture to the logical size

        Image.open(raw).resize((a.width, a.height), Image.LANCZOS).save(a.out, optimize=True)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
