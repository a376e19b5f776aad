"""Figures of the benchmark (matplotlib, Agg backend, PNG files)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def pyplot() -> Any:
    """``matplotlib.pyplot`` with the Agg backend: figures go to files, never to a window.

    Every figure of the benchmark and of ``sdsrm-sim`` is drawn through it. matplotlib is
    imported here, on first use, so importing a module that plots does not need it.
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def plot_motion_grid(
    demos: Mapping[str, Sequence[Array]],
    repros: Mapping[str, Sequence[Array]],
    path: str | Path,
    *,
    title: str = "",
    scale: float = 1.0,
    dims: tuple[int, int] = (0, 1),
) -> Path:
    """A Fig. 6-style grid: per motion, demos dashed and reproductions solid.

    Parameters
    ----------
    demos, repros : mapping of motion name to list of arrays, each shape (L, dim)
        Goal-tangent coordinates of the demonstrations and of their reproductions.
    path : path
        PNG file to write (its folder is created).
    title : str
        Figure title.
    scale : float
        Coordinates are divided by this before plotting (100 for SPD).
    dims : (int, int)
        The two coordinates to show: ``(0, 1)`` is the plane of the original LASA data (the
        third coordinate is another demo's ``x``), the view the paper's Fig. 6 chooses.

    Returns
    -------
    Path
        The file written.
    """
    plt = pyplot()
    names = list(demos)
    ncol = min(6, max(1, len(names)))
    nrow = math.ceil(len(names) / ncol)
    fig, axes = plt.subplots(
        nrow, ncol, figsize=(2.3 * ncol, 2.3 * nrow + (0.6 if title else 0.0)), squeeze=False, layout="constrained"
    )
    i, j = dims
    for ax, name in zip(axes.flat, names):
        for d in demos[name]:
            ax.plot(d[:, i] / scale, d[:, j] / scale, "k--", lw=0.9)
        for r in repros.get(name, []):
            r = np.asarray(r)
            ok = np.all(np.isfinite(r), axis=1)
            ax.plot(r[ok, i] / scale, r[ok, j] / scale, "-", color="#b5651d", lw=1.3)
            ax.plot(r[0, i] / scale, r[0, j] / scale, "o", color="#b5651d", ms=2.5)
        ax.plot(0.0, 0.0, "k*", ms=6)
        ax.set_title(name, fontsize=8)
        ax.set_aspect("equal", adjustable="datalim")
        ax.tick_params(labelsize=6)
    for ax in list(axes.flat)[len(names) :]:
        ax.axis("off")
    if title:
        fig.suptitle(title, fontsize=10)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _sphere_axes(ax: Any) -> None:
    u, v = np.mgrid[0 : 2 * np.pi : 40j, 0 : np.pi : 20j]
    ax.plot_wireframe(np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v), color="0.85", lw=0.4)
    ax.plot(np.cos(u[:, 0]), np.sin(u[:, 0]), 0 * u[:, 0], color="0.6", lw=0.8)  # equator
    ax.scatter([0], [0], [1], color="tab:blue", s=15)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlim(-1, 1)
    ax.set_ylim(-1, 1)
    ax.set_zlim(-1, 1)
    ax.set_axis_off()


def plot_sphere_comparison(
    demos: Sequence[Array],
    repros: Mapping[str, Sequence[Array]],
    goal: Array,
    path: str | Path,
    *,
    errors: Mapping[str, float] | None = None,
) -> Path:
    """Demonstrations (dashed) and reproductions (solid) on ``S^2``, one panel per variant.

    Parameters
    ----------
    demos : list of arrays, each shape (L, 3)
        Points on the unit sphere.
    repros : mapping of label to list of arrays, each shape (L', 3)
    goal : array, shape (3,)
    path : path
        PNG file.
    errors : mapping of label to float, optional
        RMSE shown in each panel title.
    """
    plt = pyplot()
    labels = list(repros)
    fig = plt.figure(figsize=(4.2 * len(labels), 4.8))
    for k, lab in enumerate(labels):
        ax = fig.add_subplot(1, len(labels), k + 1, projection="3d")
        _sphere_axes(ax)
        for d in demos:
            ax.plot(d[:, 0], d[:, 1], d[:, 2], "k--", lw=1.0)
        for r in repros[lab]:
            ax.plot(r[:, 0], r[:, 1], r[:, 2], "-", color="#b5651d", lw=1.5)
        ax.scatter([goal[0]], [goal[1]], [goal[2]], color="k", marker="*", s=40)
        ax.view_init(elev=8, azim=10)
        t = lab if not errors or lab not in errors else f"{lab}\nRMSE {errors[lab]:.4f} rad"
        ax.set_title(t, fontsize=9, pad=0)
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.0, top=0.9, wspace=0.0)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_efficiency(
    panels: Sequence[tuple[str, Array, Sequence[Array], Sequence[Array], Sequence[Array]]],
    path: str | Path,
    *,
    scale: float = 1.0,
) -> Path:
    """The data-efficiency figure (paper, Fig. 8 a-b).

    Parameters
    ----------
    panels : list of (name, unused, sub_demos, full_demos, full_repros)
        Per motion: the 101-sample training demos, the 1000-sample demos and the reproductions
        at ``dt = 0.003`` (1000 samples), all ``(L, dim)`` goal-tangent coordinates. The second
        element is ignored (kept for symmetry with the other plots).
    path : path
        PNG file.
    scale : float
        Coordinates are divided by this before plotting.
    """
    plt = pyplot()
    ncol = min(6, max(1, len(panels)))
    nrow = math.ceil(len(panels) / ncol)
    height = 2.5 * nrow + 0.6
    fig, axes = plt.subplots(nrow, ncol, figsize=(max(2.5 * ncol, 6.0), height), squeeze=False, layout="constrained")
    for ax, (name, _, sub, full, rep) in zip(axes.flat, panels):
        for f in full:
            ax.plot(f[:, 0] / scale, f[:, 1] / scale, "k--", lw=0.9)
        for s in sub:
            ax.plot(s[:, 0] / scale, s[:, 1] / scale, ".", color="tab:blue", ms=1.5)
        for r in rep:
            ax.plot(r[:, 0] / scale, r[:, 1] / scale, "-", color="#b5651d", lw=1.2)
        ax.set_title(name, fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.tick_params(labelsize=6)
    for ax in list(axes.flat)[len(panels) :]:
        ax.axis("off")
    fig.suptitle(
        "Data efficiency: trained on 101-sample demos (dots, dt = 0.03 s);\n"
        "reproduced at dt = 0.003 s (solid) against the 1000-sample demos (dashed)",
        fontsize=9,
    )
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
