"""Speed of the teaching app: Train-to-motion latency, scene update rate, real-time factor.

Usage::

    python -m app.teaching.bench [--repeats 5] [--seconds 6] [--browser]

Starts the full app (Viser server, UI, simulation loop) on a free port with the three default
demos in a temporary folder, then

1. presses Train (``Session.train``, as the button does) ``--repeats`` times and measures the
   wall time until the robot receives its first command from the playback (training, start of
   the playback and the first control step included);
2. plays the skill for ``--seconds`` and reports the scene update rate (frames pushed to the
   browser per second) and the simulation's real-time factor, optionally with a headless
   Chromium tab connected (``--browser``), which also renders on the same CPU.

BLAS is not pinned: the numbers are those a user of the app sees on this machine.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from typing import Sequence


def _wait(cond, timeout: float) -> bool:
    t0 = time.perf_counter()
    while not cond():
        if time.perf_counter() - t0 > timeout:
            return False
        time.sleep(0.002)
    return True


def main(argv: Sequence[str] | None = None) -> int:
    """Run the measurements and print them."""
    parser = argparse.ArgumentParser(prog="python -m app.teaching.bench", description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5, help="Train presses to time (default 5)")
    parser.add_argument("--seconds", type=float, default=6.0, help="playback time for the rates (default 6)")
    parser.add_argument("--browser", action="store_true", help="connect a headless Chromium tab while measuring")
    args = parser.parse_args(argv)

    from app.teaching.main import build_app
    from app.teaching.screenshot import CHROMIUM, CHROMIUM_ARGS, free_port

    with tempfile.TemporaryDirectory() as tmp:
        app = build_app(tmp, port=free_port())
        s = app.session
        pw = browser = None
        try:
            if args.browser:
                if not os.path.exists(CHROMIUM):
                    print(f"--browser: {CHROMIUM} is missing; measuring without a browser")
                else:
                    from playwright.sync_api import sync_playwright

                    pw = sync_playwright().start()
                    browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
                    page = browser.new_page(viewport={"width": 1280, "height": 800})
                    page.goto(app.url)
                    page.get_by_role("button", name="Play").wait_for(timeout=90_000)
                    time.sleep(5.0)
            print(f"app at {app.url}; {len(s.visible_demos())} demos; CPU count {os.cpu_count()}")
            latencies, fits = [], []
            for _ in range(args.repeats):
                s.stop()
                time.sleep(0.3)
                n = s.train()
                if not n.ok:
                    print(f"Train failed: {n.text}")
                    return 1
                if not _wait(lambda: s.latency_train_to_motion is not None or (s.job and s.job.status == "failed"), 30):
                    print("timed out waiting for the robot to move")
                    return 1
                if s.job.status == "failed":
                    print(f"training failed: {s.job.message}")
                    return 1
                latencies.append(s.latency_train_to_motion)
                fits.append(s.report.get("train_time_s", float("nan")))
            print(
                f"Train -> robot moving: median {statistics.median(latencies):.3f} s, "
                f"max {max(latencies):.3f} s over {len(latencies)} presses (target <= 1 s); "
                f"fit alone median {statistics.median(fits):.3f} s"
            )
            # Rates during playback.
            s.stop()
            s.play("first demo")
            time.sleep(0.5)
            f0 = app.ui._frames_drawn
            t0 = time.perf_counter()
            sim0 = s.sim.time
            time.sleep(args.seconds)
            wall = time.perf_counter() - t0
            frames = app.ui._frames_drawn - f0
            rt = (s.sim.time - sim0) / wall
            tab = "with a headless Chromium tab" if browser is not None else "no browser connected"
            print(
                f"Scene updates: {frames / wall:.1f} Hz (target >= 30); simulation {rt:.2f}x real time "
                f"(target >= 1) over {wall:.1f} s of playback, {tab}"
            )
            if s.playback is not None and s.playback.goal_error is not None:
                ep, eq = s.playback.goal_error
                print(f"Playback: {s.playback.message}; goal error {1000 * ep:.1f} mm, {eq * 57.2958:.2f} deg")
        finally:
            if browser is not None:
                browser.close()
            if pw is not None:
                pw.stop()
            app.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
