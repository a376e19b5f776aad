"""``sdsrm-sim``: headless checks of the simulated Panda.

``sdsrm-sim info``   model summary (joints, actuators, scene objects, TCP pose at home).
``sdsrm-sim bench``  real-time factor (see :mod:`app.sim.bench`; extra options are passed on).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np


def _info() -> None:
    from .panda import ARM_JOINT_NAMES, panda_urdf_path, scene_objects
    from .simulation import PandaSim

    sim = PandaSim("stack")
    m = sim.model
    print(f"URDF: {panda_urdf_path()}")
    print(f"nq={m.nq} nv={m.nv} nu={m.nu} timestep={m.opt.timestep} integrator={m.opt.integrator}")
    for i, name in enumerate(ARM_JOINT_NAMES):
        lo, hi = m.actuator_ctrlrange[i]
        print(f"  {name}: torque [{lo:g}, {hi:g}] Nm, range {np.round(m.jnt_range[i], 4).tolist()} rad")
    p, q = sim.ee_pose()
    print(f"TCP at home: p = {np.round(p, 4).tolist()} m, q = {np.round(q, 4).tolist()} (w, x, y, z)")
    for obj in scene_objects("stack"):
        print(f"  {obj.name:16s} {obj.kind:8s} half size {obj.size} at {np.round(obj.pos, 3).tolist()} ({obj.parent})")


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of ``sdsrm-sim``."""
    parser = argparse.ArgumentParser(prog="sdsrm-sim", description="Headless checks of the simulated Panda.")
    parser.add_argument("command", choices=["info", "bench"])
    args, rest = parser.parse_known_args(argv)
    if args.command == "info":
        _info()
    else:
        from .bench import main as bench_main

        bench_main(rest)


if __name__ == "__main__":
    main()
