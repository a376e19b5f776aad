"""The bottle-stacking experiment of the paper (Section 7) in simulation.

:func:`run_stacking` records three demonstrations (:mod:`app.experiments.stacking`), trains a
:class:`sdsrm.skill.PoseSkill` on them (10 Gaussians per system: position, orientation, position
stiffness, orientation stiffness), and executes it on the simulated Panda under the Cartesian
impedance controller at 1 kHz with the skill runner :func:`app.robot.runner.execute` (stepped
every ``1 / skill_rate_hz`` s with the measured TCP pose, extrapolated in between; see there).

Runs (:data:`RUNS`):

``original``  the demonstrated stacking pose;
``moved``     the moved rack, ``p_g = [0.385, 0.143, 0.172]`` (goal switching, position);
``rotated``   the rotated rack, ``p_g = [0.469, 0.200, 0.165]``, ``q_g ~ (-0.58, 0.37, 0.63, 0.35)``;
``push``      the original goal with a push on the hand during the motion (default 25 N along
              +y for 0.3 s at t = 3 s); the skill's plan runs on (no re-anchoring), so the
              deflection from the unpushed run can be compared with ``K_p^-1 F``.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.robot.defaults import RUNTIME
from app.robot.panda import STACK_GOAL_P, STACK_GOAL_Q, STACK_MOVED_GOAL_P
from app.robot.runner import RunResult, RunSpec, execute, reach_time
from app.robot.simulation import PandaSim
from sdsrm.bench.plots import pyplot
from sdsrm.skill import PoseSkill

from .stacking import StackingDemos, record_stacking_demos

__all__ = [
    "RUNS",
    "TARGETS",
    "RunResult",
    "RunSpec",
    "StackingResults",
    "execute",
    "format_table",
    "results_to_json",
    "run_stacking",
    "save_plots",
]

Array = NDArray[np.float64]


def _unit(q: Sequence[float]) -> Array:
    a = np.asarray(q, dtype=float)
    return a / np.linalg.norm(a)


ROTATED_RACK_Q = _unit([-0.58, 0.37, 0.63, 0.35])
RUNS: dict[str, RunSpec] = {
    "original": RunSpec("original", STACK_GOAL_P.copy(), STACK_GOAL_Q.copy()),
    "moved": RunSpec("moved", STACK_MOVED_GOAL_P.copy(), STACK_GOAL_Q.copy()),
    "rotated": RunSpec("rotated", np.array([0.469, 0.200, 0.165]), ROTATED_RACK_Q),
    "push": RunSpec("push", STACK_GOAL_P.copy(), STACK_GOAL_Q.copy(), np.array([0.0, 25.0, 0.0]), feedback=False),
}
"""The runs of ``sdsrm-sim stack``."""

TARGETS: dict[str, float] = {
    "final_pos_err_m": 5e-3,
    "final_ori_err_deg": 1.0,
    "unit_norm_dev": 1e-12,
    "real_time_factor": 5.0,
}
"""Targets of the stacking experiment: upper bounds, except the real-time factor (a lower bound)."""


@dataclass
class StackingResults:
    """Everything :func:`run_stacking` produced.

    Attributes
    ----------
    demos : StackingDemos
    skill : PoseSkill
    runs : dict of RunResult
        Keyed by run name.
    settings : dict
        Parameters of the experiment and the demo/training times.
    """

    demos: StackingDemos
    skill: PoseSkill
    runs: dict[str, RunResult]
    settings: dict[str, Any]

    def passed(self) -> dict[str, dict[str, bool]]:
        """Per run, whether each target of :data:`TARGETS` is met."""
        out = {}
        for name, r in self.runs.items():
            m = r.metrics
            out[name] = {
                "final_pos_err_m": m["final_pos_err_m"] <= TARGETS["final_pos_err_m"],
                "final_ori_err_deg": m["final_ori_err_deg"] <= TARGETS["final_ori_err_deg"],
                "unit_norm_dev": m["unit_norm_dev"] <= TARGETS["unit_norm_dev"],
                "real_time_factor": m["real_time_factor"] >= TARGETS["real_time_factor"],
            }
        return out


def _push_analysis(push: RunResult, reference: RunResult) -> None:
    """Deflection of the pushed run from the unpushed one (same start, goal and plan)."""
    m = push.metrics
    t = push.t
    t0, t1 = m["push_start_s"], m["push_start_s"] + m["push_duration_s"]
    dev = push.p - reference.p
    window = (t >= t0) & (t <= t1)
    f = np.asarray(m["push_force_n"])
    u = f / np.linalg.norm(f)
    along = dev @ u
    i_max = int(np.argmax(np.where(window, np.linalg.norm(dev, axis=1), -1.0)))
    late = (t >= t1 - 0.05) & (t <= t1)  # the end of the push: near steady state
    predicted = np.asarray(m["predicted_deflection_m"])
    after = t >= t1
    back = np.linalg.norm(dev, axis=1) <= 1e-3
    recovered = reach_time(t[after], back[after])
    m.update(
        {
            "max_deflection_m": float(np.linalg.norm(dev[i_max])),
            "deflection_end_of_push_m": dev[late].mean(axis=0).tolist(),
            "deflection_along_force_m": float(along[late].mean()),
            "predicted_deflection_along_force_m": float(predicted @ u),
            "deflection_ratio": float(along[late].mean() / (predicted @ u)),
            "predicted_deflection_along_force_push_end_m": (
                float(np.asarray(m["predicted_deflection_push_end_m"]) @ u)
                if "predicted_deflection_push_end_m" in m
                else None
            ),
            "recovered_within_1mm_s": None if recovered is None else float(recovered - t1),
        }
    )


def run_stacking(
    runs: Sequence[str] = ("original", "moved", "rotated", "push"),
    duration_s: float = 10.0,
    skill_rate_hz: float = RUNTIME.experiment_skill_rate_hz,
    seed: int = 0,
    n_components: int = 10,
    demo_rate_hz: float = RUNTIME.demo_rate_hz,
    push_force: ArrayLike | None = None,
    push_start_s: float | None = None,
    push_duration_s: float | None = None,
    progress: bool = False,
) -> StackingResults:
    """The bottle-stacking experiment in simulation.

    Parameters
    ----------
    runs : sequence of str
        Names from :data:`RUNS`; ``"push"`` needs ``"original"`` (it is compared with it) and
        adds it if missing.
    duration_s : float
        Simulated time of each run (s).
    skill_rate_hz : float
        How often the skill is stepped (Hz); the controller runs at 1 kHz regardless.
    seed : int
        Seed of the demonstrations and of the skill's GMM initialisation.
    n_components : int
        Gaussians per system.
    demo_rate_hz : float
        Recording rate of the demonstrations (Hz).
    push_force, push_start_s, push_duration_s : optional
        Override the push run's force (N), start (s) and duration (s).
    progress : bool
        Print a line per stage.

    Returns
    -------
    StackingResults
        Per run ``metrics``: ``final_pos_err_m``, ``final_ori_err_deg`` (executed TCP vs goal at
        the end), ``final_desired_*``, ``rms_tracking_err_m`` / ``_deg`` and
        ``max_tracking_err_m`` (desired vs executed, every ms), ``unit_norm_dev`` (max
        ``| ||q_d|| - 1 |`` of the skill's desired quaternions; ``unit_norm_dev_commanded`` of
        the extrapolated ones sent every ms), ``K_p_start_eig`` ... ``K_o_goal_eig``
        (stiffness eigenvalues), ``reach_time_s`` (from when the TCP stays within 5 mm and
        1 deg of the goal), ``desired_reach_time_s`` (the same for the desired pose),
        ``settle_time_s`` (1 mm, 0.2 deg), ``real_time_factor`` (simulated / wall time of the
        whole loop: skill, controller, physics, logging) and ``real_time_factor_cpu``; the push
        run also ``predicted_deflection_m`` (``K_p^-1 F`` with the stiffness at the push),
        ``deflection_along_force_m`` (pushed minus unpushed run at the end of the push),
        ``deflection_ratio`` and ``recovered_within_1mm_s``.
    """
    unknown = [r for r in runs if r not in RUNS]
    if unknown:
        raise ValueError(f"unknown runs {unknown}; available: {list(RUNS)}")
    runs = list(dict.fromkeys(runs))
    if "push" in runs and "original" not in runs:
        runs.insert(0, "original")
    log = print if progress else (lambda *a, **k: None)

    sim = PandaSim("stack")
    t = time.perf_counter()
    demos = record_stacking_demos(3, seed=seed, rate_hz=demo_rate_hz, sim=sim)
    demo_time = time.perf_counter() - t
    log(f"demos: {len(demos.positions)} recorded in {demo_time:.1f} s ({[len(p) for p in demos.positions]} samples)")
    skill = PoseSkill(n_components=n_components, seed=seed).fit(demos.positions, demos.orientations, demos.dt)
    log(f"skill: trained in {skill.fit_report['train_time_s']:.2f} s")
    start = demos.joints[0][0]

    results: dict[str, RunResult] = {}
    for name in runs:
        spec = RUNS[name]
        if name == "push":
            spec = RunSpec(
                spec.name,
                spec.goal_p,
                spec.goal_q,
                spec.push_force if push_force is None else np.asarray(push_force, dtype=float),
                spec.push_start_s if push_start_s is None else float(push_start_s),
                spec.push_duration_s if push_duration_s is None else float(push_duration_s),
                spec.feedback,
            )
        results[name] = execute(sim, skill, spec, start, duration_s, skill_rate_hz)
        m = results[name].metrics
        log(
            f"run {name}: {m['final_pos_err_m'] * 1e3:.2f} mm, {m['final_ori_err_deg']:.3f} deg, RTF "
            f"{m['real_time_factor']:.1f}"
        )
    if "push" in results:
        _push_analysis(results["push"], results["original"])
    # Back to the demonstrated goal.
    skill.goal_position, skill.goal_orientation = RUNS["original"].goal_p, RUNS["original"].goal_q
    settings = {
        "duration_s": duration_s,
        "skill_rate_hz": skill_rate_hz,
        "seed": seed,
        "n_components": n_components,
        "demo_rate_hz": demo_rate_hz,
        "demo_record_time_s": demo_time,
        "demo_samples": [len(p) for p in demos.positions],
        "fit_report": skill.fit_report,
        "start_pose_p": demos.positions[0][0].tolist(),
        "start_pose_q": demos.orientations[0][0].tolist(),
    }
    return StackingResults(demos, skill, results, settings)


# ------------------------------------------------------------------------------ report
def results_to_json(results: StackingResults) -> dict[str, Any]:
    """The figures of :func:`run_stacking` as plain JSON data: settings, targets and runs."""
    passed = results.passed()
    runs = {}
    for name, r in results.runs.items():
        runs[name] = {**r.metrics, "passed": passed[name], "pass": all(passed[name].values())}
    return {"settings": results.settings, "targets": TARGETS, "runs": runs}


def _eig_str(values: Sequence[float]) -> str:
    return "/".join(f"{x:.0f}" for x in values)


def format_table(results: StackingResults) -> str:
    """A plain-text table of the per-run figures with the targets and PASS/FAIL."""
    passed = results.passed()
    head = (
        f"{'run':9s} {'pos err':>9s} {'ori err':>9s} {'RMS track':>10s} {'unit-norm':>9s} "
        f"{'reach':>6s} {'settle':>6s} {'RTF':>5s} {'RTF cpu':>7s}  {'K_p start -> goal (N/m)':28s} "
        f"{'K_o start -> goal (Nm/rad)':26s} result"
    )
    lines = [
        head,
        f"{'target':9s} {'<= 5 mm':>9s} {'<= 1 deg':>9s} {'':>10s} {'<= 1e-12':>9s} {'':>6s} {'':>6s} {'>= 5':>5s}",
        "-" * len(head),
    ]
    for name, r in results.runs.items():
        m = r.metrics
        ok = passed[name]
        reach = "-" if m["reach_time_s"] is None else f"{m['reach_time_s']:.2f}"
        settle = "-" if m["settle_time_s"] is None else f"{m['settle_time_s']:.2f}"
        flags = "".join("" if v else f" {k}" for k, v in ok.items())
        lines.append(
            f"{name:9s} {m['final_pos_err_m'] * 1e3:6.3f} mm {m['final_ori_err_deg']:5.3f} deg "
            f"{m['rms_tracking_err_m'] * 1e3:7.2f} mm "
            f"{m['unit_norm_dev']:9.1e} {reach:>6s} {settle:>6s} {m['real_time_factor']:5.1f} "
            f"{m['real_time_factor_cpu']:7.1f}  "
            f"{_eig_str(m['K_p_start_eig']) + ' -> ' + _eig_str(m['K_p_goal_eig']):28s} "
            f"{_eig_str(m['K_o_start_eig']) + ' -> ' + _eig_str(m['K_o_goal_eig']):26s} "
            f"{'PASS' if all(ok.values()) else 'FAIL:' + flags}"
        )
    if "push" in results.runs:
        m = results.runs["push"].metrics
        f = np.asarray(m["push_force_n"])
        lines.append("")
        lines.append(
            f"push: {np.linalg.norm(f):.0f} N along {np.round(f / np.linalg.norm(f), 2).tolist()} for "
            f"{m['push_duration_s']:.2f} s at "
            f"t = {m['push_start_s']:.2f} s; K_p eigenvalues then {np.round(m['push_K_p_eig'], 0).tolist()} N/m"
        )
        lines.append(
            "      deflection along F (pushed - unpushed run, end of push) "
            f"{m['deflection_along_force_m'] * 1e3:.1f} mm; "
            f"K_p^-1 F along F {m['predicted_deflection_along_force_m'] * 1e3:.1f} mm (ratio "
            f"{m['deflection_ratio']:.2f}); "
            + (
                ""
                if m.get("predicted_deflection_along_force_push_end_m") is None
                else "with the stiffness at the end of the push "
                f"{m['predicted_deflection_along_force_push_end_m'] * 1e3:.1f} mm; "
            )
            + f"max deflection {m['max_deflection_m'] * 1e3:.1f} mm; back within 1 mm "
            + (
                "never"
                if m["recovered_within_1mm_s"] is None
                else f"{m['recovered_within_1mm_s']:.2f} s after the push"
            )
        )
    s = results.settings
    lines.append("")
    lines.append(
        f"demos: {len(s['demo_samples'])} x {s['demo_samples']} samples at {s['demo_rate_hz']:g} Hz, recorded in "
        f"{s['demo_record_time_s']:.1f} s; skill ({s['n_components']} Gaussians per system) trained in "
        f"{s['fit_report']['train_time_s']:.2f} s; skill stepped at {s['skill_rate_hz']:g} Hz, controller and "
        "physics at 1 kHz; "
        f"{s['duration_s']:g} s simulated per run"
    )
    lines.append("reach: TCP stays within 5 mm and 1 deg of the goal from then on; settle: within 1 mm and 0.2 deg (s)")
    return "\n".join(lines)


def save_plots(results: StackingResults, out_dir: str | Path) -> list[Path]:
    """Write PNG plots (matplotlib, Agg) of every run to ``out_dir``.

    Per run ``stack_<run>.png``: desired vs executed position and quaternion components, and the
    stiffness eigenvalues over time; ``stack_paths_3d.png``: the demonstrations and every run in
    3-D; ``stack_push_deflection.png``: the push run's deflection against ``K_p^-1 F``.

    Returns
    -------
    list of Path
        The files written.
    """
    plt = pyplot()

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    colors = ("tab:red", "tab:green", "tab:blue", "tab:purple")
    for name, r in results.runs.items():
        fig, ax = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
        for i, c in enumerate("xyz"):
            ax[0, 0].plot(r.t, r.p_d[:, i], "--", color=colors[i], label=f"{c} desired")
            ax[0, 0].plot(r.t, r.p[:, i], "-", color=colors[i], alpha=0.7, label=f"{c} executed")
            ax[0, 0].axhline(r.spec.goal_p[i], color=colors[i], lw=0.5, ls=":")
        ax[0, 0].set_ylabel("position (m)")
        ax[0, 0].legend(ncol=3, fontsize=7)
        sign = np.where((r.q_d @ r.spec.goal_q)[:, None] < 0, -1.0, 1.0)
        for i, c in enumerate("wxyz"):
            ax[0, 1].plot(r.t, sign[:, 0] * r.q_d[:, i], "--", color=colors[i], label=f"{c} desired")
            ax[0, 1].plot(
                r.t,
                sign[:, 0] * r.q[:, i] * np.sign(np.sum(r.q * r.q_d, axis=1)),
                "-",
                color=colors[i],
                alpha=0.7,
                label=f"{c} executed",
            )
        ax[0, 1].set_ylabel("quaternion")
        ax[0, 1].legend(ncol=4, fontsize=7)
        for i in range(3):
            ax[1, 0].plot(r.t, r.K_p_eig[:, i], color=colors[i], label=f"lambda {i + 1}")
            ax[1, 1].plot(r.t, r.K_o_eig[:, i], color=colors[i], label=f"lambda {i + 1}")
        ax[1, 0].set_ylabel("K_p eigenvalues (N/m)")
        ax[1, 1].set_ylabel("K_o eigenvalues (Nm/rad)")
        for a in ax[1]:
            a.set_xlabel("time (s)")
            a.legend(fontsize=7)
        if r.spec.push_force is not None:
            for a in ax.ravel():
                a.axvspan(r.spec.push_start_s, r.spec.push_start_s + r.spec.push_duration_s, color="orange", alpha=0.2)
        m = r.metrics
        fig.suptitle(
            f"stacking run '{name}': final error {m['final_pos_err_m'] * 1e3:.2f} mm, "
            f"{m['final_ori_err_deg']:.3f} deg; "
            f"RMS tracking {m['rms_tracking_err_m'] * 1e3:.1f} mm"
        )
        fig.tight_layout()
        path = out / f"stack_{name}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)

    fig = plt.figure(figsize=(8, 7))
    ax3 = fig.add_subplot(projection="3d")
    for i, p in enumerate(results.demos.positions):
        ax3.plot(*p.T, color="0.5", lw=1, label="demonstrations" if i == 0 else None)
    for (name, r), c in zip(results.runs.items(), colors):
        ax3.plot(*r.p_d.T, "--", color=c, lw=1)
        ax3.plot(*r.p.T, "-", color=c, lw=1.5, label=f"{name} (executed; dashed: desired)")
        ax3.scatter(*r.spec.goal_p, color=c, marker="x", s=50)
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax3.legend(fontsize=7)
    ax3.set_title("bottle stacking: demonstrations and executions")
    path = out / "stack_paths_3d.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    written.append(path)

    if "push" in results.runs and "original" in results.runs:
        r, ref = results.runs["push"], results.runs["original"]
        m = r.metrics
        f = np.asarray(m["push_force_n"])
        u = f / np.linalg.norm(f)
        dev = r.p - ref.p
        fig, ax = plt.subplots(figsize=(8, 4))
        ax.plot(r.t, dev @ u * 1e3, label="deflection along F (pushed - unpushed)")
        ax.plot(r.t, np.linalg.norm(dev, axis=1) * 1e3, label="|deflection|")
        ax.axhline(
            m["predicted_deflection_along_force_m"] * 1e3, color="k", ls="--", label="K_p^-1 F along F (at the push)"
        )
        ax.axvspan(m["push_start_s"], m["push_start_s"] + m["push_duration_s"], color="orange", alpha=0.2, label="push")
        ax.set_xlim(m["push_start_s"] - 0.5, m["push_start_s"] + m["push_duration_s"] + 1.5)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("mm")
        ax.legend(fontsize=8)
        ax.set_title(f"push of {np.linalg.norm(f):.0f} N for {m['push_duration_s']:.1f} s during the stacking motion")
        fig.tight_layout()
        path = out / "stack_push_deflection.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    return written
