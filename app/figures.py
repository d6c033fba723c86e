"""Runner figures (matplotlib, Agg): the field view and COM/ZMP/COP against time."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

from planner import Box, Disc  # noqa: E402
from sim.gait.footsteps import sole_corners  # noqa: E402
from sim.sides import Side  # noqa: E402

if TYPE_CHECKING:
    from app.scenario import Scenario
    from app.session import Session
    from sim.gait.types import Footstep

LEFT_COLOUR, RIGHT_COLOUR = "tab:blue", "tab:red"


def _sole(ax, x: float, y: float, yaw: float, *, length: float, width: float, colour: str) -> None:
    pts = sole_corners(x, y, yaw, length, width)
    ax.add_patch(Polygon(pts, closed=True, fill=False, edgecolor=colour, linewidth=0.7))


def field_figure(
    path: Path,
    *,
    scenario: Scenario,
    session: Session,
    traj: np.ndarray,
    paths: Sequence[np.ndarray],
    footsteps: Sequence[Footstep],
) -> None:
    """Top view of a run: obstacles, every plan, footprints, COM, desired and LIP ZMPs, measured
    COP (``traj``: the runner's trajectory rows, ``TRAJECTORY_COLUMNS`` 0-14)."""
    fig, ax = plt.subplots(figsize=(9, 6.5))
    for seg in session.field.lines():
        ax.plot(seg[:, 0], seg[:, 1], color="0.75", linewidth=0.8, zorder=0)
    for spec in session.obstacles:
        match o := spec.planner_obstacle():
            case Disc():
                ax.add_patch(Circle((o.x, o.y), o.radius, color="orange" if o.is_ball else "0.4"))
            case Box():
                ax.add_patch(Polygon(o.corners(), closed=True, color="0.4"))
    for i, wp in enumerate(paths):
        ax.plot(wp[:, 0], wp[:, 1], "--", color="tab:green", linewidth=1.0, alpha=0.4 + 0.6 * (
            i == len(paths) - 1), label="plan" if i == len(paths) - 1 else None)  # fmt: skip
    p = session.params
    for f in footsteps:
        _sole(ax, f.x, f.y, f.yaw, length=p.sole_length, width=p.sole_width,
              colour=LEFT_COLOUR if f.side == Side.LEFT else RIGHT_COLOUR)  # fmt: skip
    if len(traj):
        ax.plot(traj[:, 4], traj[:, 5], color="k", linewidth=1.0, label="COM (measured)")
        ax.plot(traj[:, 9], traj[:, 10], ".", color="tab:purple", markersize=2,
                label="desired ZMP")  # fmt: skip
        ax.plot(traj[:, 11], traj[:, 12], color="tab:cyan", linewidth=0.7, label="LIP ZMP")
        ax.plot(traj[:, 13], traj[:, 14], ".", color="tab:olive", markersize=1.5,
                label="measured COP")  # fmt: skip
    g = session.target
    ax.annotate(
        "",
        xy=(g[0] + 0.3 * math.cos(g[2]), g[1] + 0.3 * math.sin(g[2])),
        xytext=(g[0], g[1]),
        arrowprops={"arrowstyle": "->", "color": "tab:green"},
    )
    st = scenario.start
    ax.plot([st.x], [st.y], "o", color="k", markersize=4, label="start")
    ax.plot([g[0]], [g[1]], "x", color="tab:green", markersize=7, label="target")
    (x0, x1), (y0, y1) = view_limits(traj, paths, (st.x, st.y), (g[0], g[1]))
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(
        f"{scenario.name} ({session.mode}): path, footprints (L blue, R red), COM, ZMPs, COP"
    )
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def view_limits(
    traj: np.ndarray,
    paths: Sequence[np.ndarray],
    start: tuple[float, float],
    target: tuple[float, float],
) -> tuple[tuple[float, float], tuple[float, float]]:
    """The field figure's (x, y) limits [m]: the walk (``traj`` columns 1-2), every plan, the
    start and the target, 0.6 m around them, in the figure's 4:3. A run without a path (a
    target inside an obstacle) showed an empty 1.2 m square about the field's centre."""
    xy = [traj[:, 1:3].reshape(-1, 2), *(np.asarray(w)[:, :2] for w in paths), [start, target]]
    pts = np.vstack(xy)
    lo, hi = pts.min(axis=0) - 0.6, pts.max(axis=0) + 0.6
    span = max(hi[0] - lo[0], (hi[1] - lo[1]) / 0.75)  # a tall walk is not cut off in y
    mid = (lo + hi) / 2
    return (
        (mid[0] - span / 2, mid[0] + span / 2),
        (mid[1] - span / 2 * 0.75, mid[1] + span / 2 * 0.75),
    )


def time_figure(path: Path, sc, traj: np.ndarray, support: list[str]) -> None:
    """COM, desired ZMP, LIP ZMP and measured COP against time, x and y."""
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    t = traj[:, 0] if len(traj) else np.zeros(0)
    for ax, k, name in ((axes[0], 0, "x"), (axes[1], 1, "y")):
        if len(traj):
            ax.plot(t, traj[:, 7 + k], color="k", label=f"COM {name} (LIP)")
            ax.plot(t, traj[:, 4 + k], color="0.5", linewidth=0.8, label=f"COM {name} (measured)")
            ax.step(t, traj[:, 9 + k], where="post", color="tab:purple", label="desired ZMP")
            ax.plot(t, traj[:, 11 + k], color="tab:cyan", label="LIP ZMP")
            ax.plot(t, traj[:, 13 + k], ".", color="tab:olive", markersize=1.5, label="COP")
        ax.set_ylabel(f"{name} [m]")
        ax.grid(alpha=0.3)
        if len(traj):
            ax.legend(loc="best", fontsize=7, ncol=3)
    axes[1].set_xlabel("t [s]")
    axes[0].set_title(f"{sc.name}: COM, ZMPs and COP")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
