"""The tasks the teaching app can show, each with its scene and its embedded demonstrations.

``sdsrm-app --task stack`` (the default) is the paper's bottle stacking: the Panda holds a bottle
above a table with a rack. ``sdsrm-app --task drill`` is the paper's drilling: the Panda holds a
wooden plate taken from a container, to be brought to the drilling pose in front of a drill.

Each task has a file of embedded demonstrations in ``static/`` that is copied into an empty data
folder, so Train and Play work at once. Both are recorded by the simulated robot with the same
generator (:func:`app.robot.kinesthetic.record_demos`, through
:func:`app.experiments.stacking.record_stacking_demos` and :func:`app.experiments.drilling.record_drilling_demos`,
three demonstrations, seed 0, 50 Hz); write them anew with ``python -m app.teaching.tasks stack`` or
``python -m app.teaching.tasks drill``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from app.robot.panda import DRILL_START_JOINTS
from app.robot.simlink import TASK_READY_Q
from sdsrm.fileio import write_output

if TYPE_CHECKING:
    from app.teaching.storage import Demo


def _static_dir() -> Path:
    """``static/`` of a checkout (editable install), else the copy a wheel installs as data."""
    here = Path(__file__).resolve().parents[2] / "static"
    if here.is_dir():
        return here
    return Path(sys.prefix) / "share" / "sdsrm" / "static"


STATIC = _static_dir()


@dataclass(frozen=True)
class Task:
    """One task of the app.

    Attributes
    ----------
    name : str
        As given to ``--task``.
    title : str
        Shown in the GUI.
    scene : str
        The scene of :func:`app.robot.scene_objects` and :class:`app.robot.PandaSim`.
    demos_file : str
        File name of the embedded demos in ``static/``.
    default_data : str
        The data folder when ``--data`` is not given.
    camera_position, camera_look_at : tuple of float
        The initial view (m, base frame).
    ready_joints : tuple of 7 float
        The arm configuration (rad) the app starts in and pulls the redundancy towards.
    goal_runs : tuple of (str, str)
        Goal presets of the GUI as ``(label, run)``: the goal of the run of the paper's robot
        experiment :data:`app.experiments.experiment.RUNS` called ``run``.
    """

    name: str
    title: str
    scene: str
    demos_file: str
    default_data: str
    camera_position: tuple[float, float, float]
    camera_look_at: tuple[float, float, float]
    ready_joints: tuple[float, ...]
    goal_runs: tuple[tuple[str, str], ...] = ()

    @property
    def demos_path(self) -> Path:
        """The embedded demos."""
        return STATIC / self.demos_file

    def goal_presets(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """The goal presets, label -> (position (3,), orientation ``(w, x, y, z)`` (4,))."""
        from app.experiments.experiment import RUNS

        return {label: (RUNS[run].goal_p.copy(), RUNS[run].goal_q.copy()) for label, run in self.goal_runs}


TASKS: dict[str, Task] = {
    "stack": Task(
        "stack",
        "bottle stacking",
        "stack",
        "default_demos.json",
        "data",
        (1.0, -1.05, 0.62),
        (0.38, -0.3, 0.2),
        tuple(TASK_READY_Q),
        (("moved rack (paper)", "moved"), ("rotated rack (paper)", "rotated")),
    ),
    "drill": Task(
        "drill",
        "drilling",
        "drill",
        "drill_demos.json",
        "data-drill",
        (1.25, -0.95, 0.75),
        (0.45, -0.15, 0.25),
        tuple(DRILL_START_JOINTS),
    ),
}


def get_task(name: str) -> Task:
    """The task called ``name``.

    Raises
    ------
    ValueError
        Naming the known tasks.
    """
    try:
        return TASKS[name]
    except KeyError:
        raise ValueError(f"unknown task {name!r}; available: {', '.join(TASKS)}") from None


def record_task_demos(name: str, n_demos: int = 3) -> list[Demo]:
    """Record the embedded demonstrations of task ``name`` in the simulation (seed 0, 50 Hz).

    Returns
    -------
    list of Demo
        Named ``"<task> 1"``, ``"<task> 2"``, ...; time from 0 at the recording rate.

    Raises
    ------
    ValueError
        Naming the known tasks.
    """
    from app.experiments.drilling import record_drilling_demos
    from app.experiments.stacking import record_stacking_demos
    from app.teaching.storage import Demo

    recorders = {"stack": record_stacking_demos, "drill": record_drilling_demos}
    get_task(name)
    rec = recorders[name](n_demos)
    return [
        Demo(f"{name} {i + 1}", np.arange(len(p)) * rec.dt, p, q)
        for i, (p, q) in enumerate(zip(rec.positions, rec.orientations))
    ]


def write_task_demos(name: str, out: Path | None = None) -> Path:
    """Record the embedded demos of task ``name`` and write them as a demo bundle (default its file)."""
    from app.teaching.storage import bundle_to_bytes

    out = out or get_task(name).demos_path
    write_output(out, bundle_to_bytes(record_task_demos(name)))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m app.teaching.tasks stack|drill``: record a task's embedded demos anew and write them."""
    parser = argparse.ArgumentParser(prog="python -m app.teaching.tasks", description=main.__doc__)
    parser.add_argument("task", choices=list(TASKS), help="the task whose demos to record")
    parser.add_argument("--out", type=Path, metavar="FILE", help="write here instead of the task's file in static/")
    args = parser.parse_args(argv)
    out = write_task_demos(args.task, args.out)
    print(f"wrote {out} ({out.stat().st_size / 1024:.0f} KB) for the {args.task} task")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
