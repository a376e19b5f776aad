"""``sdsrm-app``: start the teaching app's Viser server.

Usage::

    sdsrm-app [--task stack|drill] [--host 127.0.0.1] [--port 8080] [--data DIR] [--status FILE]
              [--allow-origin URL ...]

On a fresh start (no demo file in ``DIR``) the embedded default demonstrations of the task
(:mod:`app.teaching.tasks`: bottle stacking, or drilling) are copied into ``DIR``, so Train and Play work
at once.
Only the app's own pages may connect (:mod:`app.teaching.origin`); ``--allow-origin`` adds more (a
reverse proxy). A ``--host`` other than a loopback address prints a warning: everyone who can
reach that address can then drive the robot and read the demos. With ``--status FILE`` the
app keeps a read-only JSON summary of its state in ``FILE`` (see :mod:`app.teaching.status`), for
scripts and tests that watch it from another process.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from app.robot.defaults import RUNTIME
from app.teaching.storage import Demo, DemoStore, parse_demo_bytes
from app.teaching.tasks import TASKS, get_task


def default_demos(task: str = "stack") -> list[Demo]:
    """The embedded demo set of a task (three demonstrations; see :mod:`app.teaching.tasks`)."""
    path = get_task(task).demos_path
    return parse_demo_bytes(path.read_bytes(), filename=str(path))


@dataclass
class App:
    """A running app: the server, the session and the UI (see :func:`build_app`)."""

    server: Any
    session: Any
    ui: Any
    url: str
    status_file: Any = None

    def status(self) -> dict[str, Any]:
        """The session's summary with the URL, the number of connected tabs and their cameras."""
        clients = list(self.server.get_clients().values())
        return {
            "url": self.url,
            "clients": len(clients),
            "cameras": [_camera(c.camera) for c in clients],
            **self.session.summary(),
        }

    def stop(self) -> None:
        """Stop the status file, the simulation loop and the server."""
        if self.status_file is not None:
            self.status_file.stop()
        self.session.stop_loop()
        self.server.stop()


def _camera(camera: Any) -> dict[str, Any] | None:
    """A tab's camera as JSON: position, look_at, up (m, base frame), vertical fov (rad), aspect;
    None until the tab has told its camera (viser refuses to read it before)."""
    try:
        return {
            "position": [float(v) for v in camera.position],
            "look_at": [float(v) for v in camera.look_at],
            "up": [float(v) for v in camera.up_direction],
            "fov": float(camera.fov),
            "aspect": float(camera.aspect),
        }
    except AssertionError:
        return None


def build_app(
    data: str | os.PathLike[str],
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    seed_defaults: bool = True,
    start_loop: bool = True,
    skill_factory: Any = None,
    status_path: str | os.PathLike[str] | None = None,
    allow_origins: Sequence[str] = (),
    task: str = "stack",
) -> App:
    """Create the session, the Viser server and the UI, and start the simulation loop.

    Parameters
    ----------
    data : path
        The folder of demo files; saved skills live in its ``skills/`` folder (:mod:`app.teaching.skills`).
    host, port : str, int
        Where the server listens.
    seed_defaults : bool
        Copy the default demos into an empty data folder.
    start_loop : bool
        Start the real-time simulation loop.
    skill_factory : callable, optional
        Builds the learner (default :class:`sdsrm.skill.PoseSkill`); tests pass another.
    status_path : path, optional
        Keep a read-only status file there (:mod:`app.teaching.status`).
    allow_origins : sequence of str
        Web origins allowed to connect besides the app's own (:mod:`app.teaching.origin`).
    task : str
        A task of :data:`app.teaching.tasks.TASKS`: its scene, start configuration and default demos.

    Raises
    ------
    ValueError
        If an entry of ``allow_origins`` is not an origin, or ``task`` is unknown.
    """
    import viser

    from app.robot import load_visual_urdf, scene_objects
    from app.robot.simlink import SimLink
    from app.teaching.origin import allowed_origins, install_origin_guard, is_loopback_host
    from app.teaching.session import Session
    from app.teaching.ui import AppUI

    the_task = get_task(task)
    origins_wanted = list(allow_origins)
    allowed_origins(host, port, origins_wanted)  # a malformed --allow-origin fails before anything is written
    store = DemoStore(data)
    seeded = False
    if seed_defaults and store.is_empty():
        for d in default_demos(task):
            store.add(d)
        seeded = True
    from app.robot import PandaSim

    sim = SimLink(PandaSim(scene=the_task.scene), ready_q=np.array(the_task.ready_joints))
    session = Session(
        store,
        sim,
        skill_factory=skill_factory,
        goal_presets=the_task.goal_presets(),
        follow_stiffness=RUNTIME.hand_guiding_stiffness,
        hold_stiffness=RUNTIME.hold_stiffness,
    )
    skipped = [n for n in session.notices if n.level == "warning" and n.text.startswith("Skipped")]
    skill = session.skill_record
    then = f" and the saved skill {skill.name!r}" if skill is not None else ""
    if seeded:
        session.notify("info", f"Loaded the default {the_task.title} demos into {store.folder}: press Train")
    elif skipped:
        session.notify(
            "warning",
            f"Loaded {len(session.demos)} demo(s) from {store.folder}{then}; skipped "
            f"{len(skipped)} unreadable file(s), left untouched (see Messages)",
        )
    else:
        session.notify(
            "info",
            f"Loaded {len(session.demos)} demo(s) from {store.folder}{then}"
            + (": press Play" if skill is not None else ""),
        )
    if not is_loopback_host(host):
        print(
            f"WARNING: sdsrm-app listens on {host}: everyone who can reach this address can drive the "
            "robot, read every demo and delete them. Use --host 127.0.0.1 unless you mean it.",
            file=sys.stderr,
            flush=True,
        )
    server = viser.ViserServer(host=host, port=port, verbose=False)
    if port and server.get_port() != port:
        # viser moves on to the next free port; tabs open on the old address would never reconnect.
        print(
            f"WARNING: port {port} is in use (another sdsrm-app?); this one listens on {server.get_port()}. "
            "Open tabs of the old address will not reconnect to it.",
            file=sys.stderr,
            flush=True,
        )
    install_origin_guard(server, allowed_origins(host, server.get_port(), origins_wanted))
    ui = AppUI(server, session, load_visual_urdf(), scene_objects(the_task.scene))
    server.initial_camera.position = the_task.camera_position
    server.initial_camera.look_at = the_task.camera_look_at
    if start_loop:
        session.start_loop(RUNTIME.loop_rate_hz)
    app = App(server, session, ui, f"http://{host}:{server.get_port()}")
    if status_path is not None:
        from app.teaching.status import StatusFile

        app.status_file = StatusFile(status_path, app.status)
        app.status_file.start()
    return app


def _raise_keyboard_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``sdsrm-app`` and ``python -m app``."""
    parser = argparse.ArgumentParser(prog="sdsrm-app", description=__doc__.split("\n\n")[0])
    parser.add_argument("--host", default="127.0.0.1", help="interface to listen on (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=8080, help="port (default 8080)")
    parser.add_argument(
        "--task",
        choices=list(TASKS),
        default="stack",
        help="the task to teach: bottle stacking (default) or drilling, each with its own demos",
    )
    parser.add_argument(
        "--data",
        help="folder of demo files, with saved skills in its skills/ "
        "(default ./data, ./data-drill for the drilling task)",
    )
    parser.add_argument("--status", metavar="FILE", help="keep a read-only JSON status of the app in FILE")
    parser.add_argument(
        "--allow-origin",
        action="append",
        default=[],
        metavar="URL",
        help="also accept browser connections from this origin, e.g. https://robots.example.org "
        "(repeatable; the app's own address is always accepted)",
    )
    args = parser.parse_args(argv)
    data = args.data or get_task(args.task).default_data
    try:
        app = build_app(
            data,
            host=args.host,
            port=args.port,
            status_path=args.status,
            allow_origins=args.allow_origin,
            task=args.task,
        )
    except ValueError as exc:
        parser.error(str(exc))
    print(
        f"SDS-RM teaching app ({get_task(args.task).title}): open {app.url}  (demos in {Path(data).resolve()}; "
        "Ctrl+C to stop)",
        flush=True,
    )
    # A polite kill (SIGTERM) stops the app as Ctrl+C does: loop, server and status file.
    signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        app.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
