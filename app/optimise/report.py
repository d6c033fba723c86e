"""The optimiser's convergence figure: best and median cost per generation, and the forward speed
of the best gait so far."""

from __future__ import annotations

from pathlib import Path


def convergence_plot(path: Path, history: list, start_cost: float) -> Path:
    """Write the PNG; ``history`` is a list of ``cmaes.Generation``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    gens = [h.index for h in history]
    fig, ax = plt.subplots(figsize=(7, 4.6), dpi=100)
    ax.plot(gens, [h.best_cost for h in history], "o-", label="best of generation")
    ax.plot(gens, [h.median_cost for h in history], "s--", label="median of generation")
    ax.plot(gens, [h.best_so_far for h in history], "k-", lw=2, label="best so far")
    ax.axhline(start_cost, color="grey", ls=":", label="start gait")
    # an infeasible gait costs 200 s per item: keep the axis on the feasible costs (a median
    # above the top is an infeasible-heavy generation, drawn off the chart)
    low = min(min(h.best_so_far for h in history), start_cost)
    ax.set_ylim(0.97 * low, 1.3 * start_cost)
    ax.set_xlabel("generation")
    ax.set_ylabel("course cost [s]")
    ax.grid(True, alpha=0.3)
    ax2 = ax.twinx()
    ax2.plot(gens, [h.best_speed for h in history], "g^-", label="best gait's forward speed")
    ax2.set_ylabel("forward speed [m/s]", color="g")
    lines = ax.get_legend_handles_labels()
    lines2 = ax2.get_legend_handles_labels()
    ax.set_title("CMA-ES convergence")
    fig.tight_layout(rect=(0.0, 0.14, 1.0, 1.0))
    fig.legend(lines[0] + lines2[0], lines[1] + lines2[1], fontsize=8, loc="lower center", ncol=3)
    fig.savefig(path)
    plt.close(fig)
    return path
