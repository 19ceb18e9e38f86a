"""Regenerate docs/rerun.png: the default Rerun layout of an in-process lossy run.

    python docs/make_screenshot.py

Runs ``wavebed sim scenarios/lossy_fig8.toml --rerun save --set t_end=5``
(5 s: past the blackout at [4, 4.5) s), opens the recording in the Rerun
viewer on an Xvfb display of its own (Debian: ``xvfb mesa-vulkan-drivers``)
and saves the screenshot at 1920×1080 (the viewer draws at scale 2).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from PIL import Image  # matplotlib's dependency

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from wavebed.cli import commands as cli  # noqa: E402
from wavebed.recording import screenshot  # noqa: E402


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        scenario = ROOT / "scenarios" / "lossy_fig8.toml"
        args = ["sim", str(scenario), "--out", str(out), "--quiet", "--no-figure"]
        if cli.main([*args, "--rerun=save", "--set", "t_end=5"]) != 0:
            return 1
        display = screenshot.free_display()
        server = screenshot.start_xvfb(display)
        try:
            png = screenshot.render(out / "run.rrd", out / "shot.png", display)
        finally:
            server.terminate()
            server.wait(timeout=10)
        target = ROOT / "docs" / "rerun.png"
        Image.open(png).convert("RGB").resize(screenshot.WINDOW, Image.LANCZOS).save(target)
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
