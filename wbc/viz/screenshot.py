"""Screenshots of a viewer page in headless Chromium, and the pixel tests run on them.

``python -m wbc.viz.screenshot LOG.npz OUT.png [--t SECONDS]`` renders a run's static page at
one instant: that is how ``docs/images/view.png`` is made (the browser test uses the same
functions).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from wbc.errors import InvalidInputError

CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--use-gl=swiftshader",
    "--enable-unsafe-swiftshader",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)


def find_chromium() -> str | None:
    """Debian's ``chromium`` (or another Chromium on ``PATH``), else ``None``."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(
    url: str,
    out: str | Path,
    size: tuple[int, int] = (900, 700),
    budget_ms: int = 8000,
    chromium: str | None = None,
) -> Path:
    """Render ``url`` and save a PNG; ``ValueError`` if Chromium is missing or writes nothing."""
    binary = chromium or find_chromium()
    if binary is None:
        raise InvalidInputError("headless Chromium not found (apt-get install chromium)")
    out = Path(out).resolve()
    out.unlink(missing_ok=True)
    with tempfile.TemporaryDirectory(prefix="wbc-chromium-") as profile:
        subprocess.run(
            [
                binary,
                *CHROMIUM_FLAGS,
                f"--user-data-dir={profile}",
                f"--window-size={size[0]},{size[1]}",
                f"--virtual-time-budget={budget_ms}",
                f"--screenshot={out}",
                url,
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            timeout=120,
            check=False,
        )
    if not out.is_file():
        raise InvalidInputError(f"Chromium wrote no screenshot for {url}")
    return out


def read_rgb(path: str | Path) -> np.ndarray:
    """A PNG as an ``H × W × 3`` float array in ``[0, 1]``."""
    from PIL import Image

    with Image.open(path) as img:
        return np.asarray(img.convert("RGB"), dtype=float) / 255.0


def colour_mask(rgb: np.ndarray, colour: tuple[float, float, float], hue_tol_deg: float = 14.0):
    """Pixels whose hue is within ``hue_tol_deg`` of ``colour``'s and that are saturated.

    Shading changes a surface's brightness, not its hue, so this finds a link of a given
    colour whatever the light; the grey background and grid are unsaturated and never match.
    """

    def hue_sat(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r, g, b = x[..., 0], x[..., 1], x[..., 2]
        hi, lo = x.max(axis=-1), x.min(axis=-1)
        chroma = hi - lo
        safe = np.where(chroma > 0, chroma, 1.0)
        h = np.where(
            hi == r, ((g - b) / safe) % 6, np.where(hi == g, (b - r) / safe + 2, (r - g) / safe + 4)
        )
        return 60.0 * h, np.where(hi > 0, chroma / np.where(hi > 0, hi, 1.0), 0.0)

    hue, sat = hue_sat(rgb)
    ref_hue, _ = hue_sat(np.asarray(colour, dtype=float))
    dist = np.abs((hue - ref_hue + 180.0) % 360.0 - 180.0)
    return (dist < hue_tol_deg) & (sat > 0.35) & (rgb.max(axis=-1) > 0.15)


def main(argv: list[str] | None = None) -> int:
    from wbc.viz.runlog import load_replay
    from wbc.viz.server import MeshcatServer, write_static_page
    from wbc.viz.view import ViewOptions, show

    parser = argparse.ArgumentParser(description="Screenshot a run's Meshcat page")
    parser.add_argument("log", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--t", type=float, default=0.0, help="animation time (s)")
    args = parser.parse_args(argv)
    with MeshcatServer() as server, tempfile.TemporaryDirectory() as tmp:
        vis = server.visualizer()
        show(vis, load_replay(args.log), ViewOptions())
        page = write_static_page(vis, Path(tmp) / "view.html")
        args.out.parent.mkdir(parents=True, exist_ok=True)
        screenshot(f"{page.as_uri()}?t={args.t}", args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
