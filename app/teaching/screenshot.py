"""Save a screenshot of the running app with headless Chromium (for the README).

Usage::

    python -m app.teaching.screenshot [--out docs/screenshot.png] [--train]

Starts the app in-process on a free port with a temporary copy of the default demos, opens it
in ``/usr/bin/chromium`` through playwright, optionally presses Train (and so Play), waits for
the robot and writes a PNG (quantised to stay small).
"""

from __future__ import annotations

import argparse
import socket
import tempfile
import time
from pathlib import Path
from typing import Sequence

from sdsrm.fileio import write_output

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-dev-shm-usage",
]


def free_port() -> int:
    """A free TCP port on 127.0.0.1."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def canvas_is_drawn(png: bytes, *, min_std: float = 8.0) -> bool:
    """Whether a screenshot of the canvas shows something (not one flat colour)."""
    import io

    import numpy as np
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=float)
    return float(img.std()) > min_std


def shrink_png(png: bytes, path: Path, max_bytes: int = 300_000) -> int:
    """Write ``png`` to ``path`` with a palette (and smaller size if needed) under ``max_bytes``."""
    import io

    from PIL import Image

    img = Image.open(io.BytesIO(png)).convert("RGB")
    for colors, scale in ((256, 1.0), (128, 1.0), (128, 0.8), (64, 0.7)):
        im = img if scale == 1.0 else img.resize((int(img.width * scale), int(img.height * scale)), Image.LANCZOS)
        buf = io.BytesIO()
        im.quantize(colors=colors, method=Image.Quantize.MEDIANCUT).save(buf, format="PNG", optimize=True)
        if buf.tell() <= max_bytes:
            break
    write_output(path, buf.getvalue())
    return buf.tell()


def main(argv: Sequence[str] | None = None) -> int:
    """Take the screenshot."""
    parser = argparse.ArgumentParser(prog="python -m app.teaching.screenshot")
    parser.add_argument("--out", default="docs/screenshot.png")
    parser.add_argument("--train", action="store_true", help="press Train and wait for the playback")
    parser.add_argument("--width", type=int, default=1400)
    parser.add_argument("--height", type=int, default=850)
    args = parser.parse_args(argv)

    from playwright.sync_api import sync_playwright

    from app.teaching.main import build_app

    with tempfile.TemporaryDirectory() as tmp:
        app = build_app(tmp, port=free_port())
        try:
            with sync_playwright() as pw:
                browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
                page = browser.new_page(viewport={"width": args.width, "height": args.height})
                page.goto(app.url)
                page.get_by_role("button", name="Play").wait_for(timeout=30_000)
                time.sleep(8.0)  # meshes
                if args.train:
                    page.get_by_role("tab", name="Train").click()
                    page.get_by_role("tab", name="Train", selected=True).wait_for(timeout=30_000)
                    page.get_by_role("button", name="Train").click()
                    t0 = time.time()
                    while app.session.mode != "playing" and time.time() - t0 < 30:
                        time.sleep(0.1)
                    print(f"after Train: {app.session.mode}, {app.session.status}")
                    page.get_by_role("tab", name="Play").click()
                    time.sleep(4.0)
                # Hide viser's "software WebGL rendering" notice (headless Chromium has no GPU).
                page.add_style_tag(content=".mantine-Notifications-root { display: none !important; }")
                time.sleep(1.0)
                png = page.screenshot()
                browser.close()
        finally:
            app.stop()
    size = shrink_png(png, Path(args.out))
    print(f"wrote {args.out} ({size / 1024:.0f} KB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
