"""Gait bench: the paper's figures 3-5, engine cost per sample and nominal walking speeds.

Run as ``python -m sim.gait.bench [out_dir]`` or through ``playground bench gait``.
"""

from __future__ import annotations

import math
import pathlib
import sys
import time

from sim.gait.engine import WalkEngine
from sim.gait.figures import plot_walk
from sim.gait.params import GaitParams
from sim.gait.requests import Rotate, Translate, WalkRequest
from sim.gait.rotation import plan_turn


def _walk(req: WalkRequest, params: GaitParams) -> tuple[WalkEngine, list]:
    e = WalkEngine(params)
    e.request(req)
    return e, e.run_until_standing(600.0)


def write_paper_figures(out_dir: pathlib.Path) -> list[pathlib.Path]:
    p = GaitParams()
    paths = []
    e, s = _walk(Translate(0.4, 0.0), p)
    paths.append(
        plot_walk(s, e.footsteps, p, "Fig. 3: forward 0.4 m (6 steps)", out_dir / "gait_fig3.png")
    )
    plan = plan_turn(math.radians(40.0), 0.0, p.turn_step_time, p)
    e, s = _walk(Rotate(math.radians(40.0)), p)
    paths.append(
        plot_walk(
            s, e.footsteps, p,
            f"Fig. 4: 40° turn ({plan.n} × {math.degrees(plan.theta):.0f}°, stance "
            f"{2 * plan.half_width:.2f} m, real soles)",
            out_dir / "gait_fig4.png",
        )
    )  # fmt: skip
    small = GaitParams(sole_length=0.08, sole_width=0.04, turn_foot_spacing=p.foot_spacing)
    e, s = _walk(Rotate(math.radians(40.0)), small)
    paths.append(
        plot_walk(
            s, e.footsteps, small, "Fig. 4 as in the paper: 40° in one step (0.08×0.04 m soles)",
            out_dir / "gait_fig4_one_step.png",
        )
    )  # fmt: skip
    plan = plan_turn(math.radians(90.0), 0.0, p.turn_step_time, p)
    e, s = _walk(Rotate(math.radians(90.0)), p)
    paths.append(
        plot_walk(
            s, e.footsteps, p,
            f"Fig. 5: 90° turn ({plan.n} × {math.degrees(plan.theta):.0f}°, stance "
            f"{2 * plan.half_width:.2f} m)",
            out_dir / "gait_fig5.png",
        )
    )  # fmt: skip
    return paths


def _cost(req: WalkRequest, params: GaitParams, repeats: int = 3) -> tuple[float, int]:
    """Best-of-``repeats`` mean wall time per step() [µs] over a whole walk; sample count."""
    best = math.inf
    n = 0
    for _ in range(repeats):
        e = WalkEngine(params)
        e.request(req)
        n = 0
        t0 = time.perf_counter()
        while not e.is_standing:
            e.step()
            n += 1
        best = min(best, (time.perf_counter() - t0) / n)
    return best * 1e6, n


def run_bench(out_dir: pathlib.Path) -> None:
    """Write the figures to ``out_dir`` and print cost per sample and nominal speeds."""
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for path in write_paper_figures(out_dir):
        print(f"figure: {path}")
    p = GaitParams()
    print()
    print(f"{'walk':<28}{'samples':>9}{'µs/sample':>12}{'real-time factor':>18}")
    for name, req in (("forward 4 m", Translate(4.0)), ("turn 360°", Rotate(2 * math.pi)),
                      ("diagonal (1.0, 0.5) m", Translate(1.0, 0.5))):  # fmt: skip
        us, n = _cost(req, p)
        print(f"{name:<28}{n:>9}{us:>12.1f}{p.sample_time * 1e6 / us:>18.0f}")
    print(f"goal: <= 20 µs per {p.sample_time * 1e3:.0f} ms sample")
    print()
    e, s = _walk(Translate(4.0), p)
    t_fwd = s[-1].t
    print(f"forward speed, 4 m incl. start/stop: {4.0 / t_fwd:.3f} m/s ({t_fwd:.2f} s)")
    steady = 2 * p.max_step_x / (2 * p.step_time)
    print(f"  cruise mean speed l_x/T_st: {steady:.3f} m/s")
    e, s = _walk(Rotate(2 * math.pi), p)
    t_rot = s[-1].t
    plan = plan_turn(2 * math.pi, 0.0, p.turn_step_time, p)
    print(
        f"turning speed, 360° incl. start/stop: {math.degrees(2 * math.pi / t_rot):.1f} °/s "
        f"({2 * math.pi / t_rot:.3f} rad/s, {t_rot:.2f} s, {plan.n} steps of "
        f"{math.degrees(plan.theta):.1f}°, stance {2 * plan.half_width:.3f} m)"
    )
    ideal = 2 * math.pi / (2 * p.phase1_time + 2 * plan.T_last + 2 * plan.n * p.turn_step_time)
    print(
        f"  vs the paper-stance pattern in the same steps (no closing step): "
        f"{ideal:.3f} rad/s, ratio {2 * math.pi / t_rot / ideal:.3f}"
    )


if __name__ == "__main__":
    run_bench(pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "out/bench"))
