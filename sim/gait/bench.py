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
from sim.gait.stepping import corner_cut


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
        plan_turn.cache_clear()  # each walk pays for planning its own turn once
        e = WalkEngine(params)
        e.request(req)
        n = 0
        t0 = time.perf_counter()
        while not e.is_standing:
            e.step()
            n += 1
        best = min(best, (time.perf_counter() - t0) / n)
    return best * 1e6, n


#: Re-entry pairs of the bench: (first request, window of issue times [s], second request).
REENTRY_PAIRS = {
    "T->T": (Translate(1.0), (0.9, 2.0), Translate(0.3, 0.1)),
    "T->R": (Translate(1.0), (0.9, 2.0), Rotate(math.radians(60))),
    "R->T": (Rotate(math.pi), (0.9, 2.0), Translate(0.4)),
    "R->R same": (Rotate(math.pi), (0.9, 2.0), Rotate(math.radians(50))),
    "R->R opposite": (Rotate(math.pi), (0.9, 2.0), Rotate(math.radians(-50))),
    "reversal": (Translate(1.5), (0.9, 2.0), Translate(-0.4)),
    "during start": (Translate(1.0), (0.0, 0.55), Translate(0.3, -0.2)),
    "during halt": (Translate(0.3), (0.75, 1.65), Translate(0.4)),
}
#: The 5 m course: (heading change before the leg [deg], leg length [m]).
COURSE = ((60.0, 1.2), (-120.0, 1.4), (90.0, 1.1), (-75.0, 1.3))


def reentry_delays(direct: bool, n: int = 60, seed: int = 1) -> dict[str, list[float]]:
    """Per pair: request time → start of the new request's own motion [s], ``n`` random times."""
    import random

    rng = random.Random(seed)
    out: dict[str, list[float]] = {}
    for name, (first, (t0, t1), second) in REENTRY_PAIRS.items():
        d = []
        for _ in range(n):
            e = WalkEngine(GaitParams(), direct=direct)
            e.request(first)
            t_req = rng.uniform(t0, t1)
            while e.t < t_req - 1e-9:
                e.step()
            rid = e.request(second)
            e.run_until_standing(120.0)
            rec = e.request_log[rid]
            d.append(rec.t_motion - rec.t_issued if rec.t_motion is not None else math.inf)
        out[name] = d
    return out


def course_requests(style: str, params: GaitParams | None = None) -> list[WalkRequest]:
    """The 5 m course as requests: 'stop-and-go' / 'chained' (turn, straight), or 'rounded'
    (chained; the first turn in place, every later corner rounded by a forward arc)."""
    p = params or GaitParams()
    out: list[WalkRequest] = []
    if style != "rounded":
        for turn, length in COURSE:
            out += [Rotate(math.radians(turn)), Translate(length)]
        return out
    turns = [math.radians(t) for t, _ in COURSE]
    cuts = [0.0] + [corner_cut(t, p) for t in turns[1:]] + [0.0]
    out.append(Rotate(turns[0]))
    for k, (_, length) in enumerate(COURSE):
        straight = length - cuts[k] - cuts[k + 1]
        out.append(Translate(straight))
        if k + 1 < len(COURSE):
            d, th = cuts[k + 1], turns[k + 1]
            out.append(Translate(d + d * math.cos(th), d * math.sin(th), turn=th))
    return out


def course_time(style: str, params: GaitParams) -> tuple[float, tuple[float, float, float]]:
    """Time [s] from the first request to standing at the end, and the final pose."""
    e = WalkEngine(params)
    reqs = course_requests(style, params)
    if style == "stop-and-go":
        for r in reqs:
            e.request(r)
            e.run_until_standing(600.0)
    else:
        e.request(reqs[0])
        for r in reqs[1:]:
            e.follow(r)
        e.run_until_standing(600.0)
    return e.t, e.pose


def _pct(v: list[float], q: float) -> float:
    v = sorted(v)
    return v[min(len(v) - 1, int(round(q * (len(v) - 1))))]


def run_continuous_bench() -> None:
    """Re-entry delays before/after direct connections and the chained 5 m course."""
    print(f"{'re-entry delay [s]':<16}{'halt first (median/p95/max)':>30}{'direct':>24}")
    before, after = reentry_delays(False), reentry_delays(True)
    for name in REENTRY_PAIRS:
        b, a = before[name], after[name]
        fb = f"{_pct(b, 0.5):.2f} / {_pct(b, 0.95):.2f} / {max(b):.2f}"
        fa = f"{_pct(a, 0.5):.2f} / {_pct(a, 0.95):.2f} / {max(a):.2f}"
        print(f"{name:<16}{fb:>30}{fa:>24}")
    p = GaitParams()
    print(f"goal: <= one step time ({p.step_time} s translation, {p.turn_step_time} s turn)")
    print()
    legs = ", ".join(f"{t:+.0f}°/{length} m" for t, length in COURSE)
    print(f"5 m course of 4 legs ({legs}):")
    t_ref, pose_ref = course_time("stop-and-go", p)
    for style in ("stop-and-go", "chained", "rounded"):
        t, pose = course_time(style, p)
        err = math.dist(pose[:2], pose_ref[:2])
        print(
            f"  {style:<12}{t:7.2f} s  {100 * (1 - t / t_ref):5.1f} % less than stop-and-go"
            f"  (end {err * 1e3:.1f} mm from the stop-and-go end)"
        )
    print("goal: >= 35 % less time")
    cuts = ", ".join(f"{corner_cut(math.radians(t), p):.2f}" for t, _ in COURSE[1:])
    print(f"  (rounded: corners cut at {cuts} m before/after the corner point; the engine's")
    print("   arcs on every corner: a planned path's decomposition rounds only corners up to")
    print(
        "   ~30 deg, the sharper ones would pass into the planner's clearance, README Known limits)"
    )
    us, n = _cost(Translate(1.0, 0.0, turn=math.radians(60)), p)
    print(f"engine cost, arc (1.0, 0, 60°): {us:.1f} µs/sample over {n} samples")


def turn_plan_ms(angle: float, T: float, params: GaitParams, repeats: int = 5) -> float:
    """Best-of-``repeats`` wall time [ms] of one uncached ``plan_turn`` (the check a Rotate
    request gets when it is made, inside one engine tick)."""
    best = math.inf
    for _ in range(repeats):
        plan_turn.cache_clear()
        t0 = time.perf_counter()
        plan_turn(angle, 0.0, T, params)
        best = min(best, time.perf_counter() - t0)
    plan_turn.cache_clear()
    return 1e3 * best


def run_turn_plan_bench(p: GaitParams) -> None:
    """Cost of planning a turn at the turn step-time slider's ends (0.1-0.6 s). Before the
    sampled swing clearance moved behind the closed-form checks (2026-12-25), a turn at 0.6 s
    took 290-400 ms: the unclamped pass failed on the pre-step time at every step count up to
    ``MAX_TURN_STEPS``, each after sampling every swing."""
    print("turn plan cost (best of 5, uncached) [ms]")
    for deg in (40.0, 90.0, 180.0):
        cells = "  ".join(
            f"T_st {T:.2f} s {turn_plan_ms(math.radians(deg), T, p):6.2f}" for T in (0.1, 0.18, 0.6)
        )
        print(f"  {deg:5.0f}°  {cells}")
    print(f"goal: < one {p.sample_time * 1e3:.0f} ms sample")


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
    run_turn_plan_bench(p)
    print()
    run_continuous_bench()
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
    ideal = 2 * math.pi / (2 * p.turn_phase1_time + 2 * plan.T_last + 2 * plan.n * p.turn_step_time)
    print(
        f"  vs the paper-stance pattern in the same steps (no closing step): "
        f"{ideal:.3f} rad/s, ratio {2 * math.pi / t_rot / ideal:.3f}"
    )


if __name__ == "__main__":
    run_bench(pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "out/bench"))
