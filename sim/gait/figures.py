"""Footprint / COM / ZMP figures of a walk, as in the paper's Figs. 3-5 (matplotlib, Agg)."""

from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from sim.gait.footsteps import sole_corners  # noqa: E402
from sim.gait.params import GaitParams  # noqa: E402
from sim.gait.types import Footstep, GaitSample, Side  # noqa: E402

COLOURS = {Side.LEFT: "tab:blue", Side.RIGHT: "tab:red"}


def plot_walk(
    samples: list[GaitSample],
    footsteps: list[Footstep],
    params: GaitParams,
    title: str,
    path: pathlib.Path,
) -> pathlib.Path:
    """Draw sole rectangles (left blue, right red), COM path, desired and real (LIP) ZMPs [m]."""
    fig, ax = plt.subplots(figsize=(7.0, 5.0), dpi=120)
    for f in footsteps:
        corners = sole_corners(f.x, f.y, f.yaw, params.sole_length, params.sole_width)
        ax.add_patch(
            Polygon(corners, closed=True, fill=False, edgecolor=COLOURS[f.side], linewidth=1.2)
        )
        ax.plot(f.x, f.y, "+", color=COLOURS[f.side], markersize=6)
    ax.plot([s.com[0] for s in samples], [s.com[1] for s in samples], "k-", lw=1.5, label="COM")
    ax.plot(
        [s.zmp_desired[0] for s in samples],
        [s.zmp_desired[1] for s in samples],
        "o",
        color="tab:green",
        ms=3,
        label="desired ZMP",
    )
    ax.plot(
        [s.zmp_lip[0] for s in samples],
        [s.zmp_lip[1] for s in samples],
        ".",
        color="tab:orange",
        ms=3,
        label="real ZMP (LIP)",
    )
    ax.plot([], [], color=COLOURS[Side.LEFT], label="left sole")
    ax.plot([], [], color=COLOURS[Side.RIGHT], label="right sole")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=5, fontsize=8)
    ax.autoscale_view()
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
