"""Physics bench: walking speeds, real-time factor, COP-vs-ZMP figure, optional speed sweep.

``python -m sim.physics.bench [--out DIR] [--sweep]`` or ``playground bench physics``. Prints
tables, writes ``physics_bench.json`` and ``physics_cop_vs_zmp.png`` (and ``physics_sweep.json``
with ``--sweep``) into the output folder. Every walk is open loop (no feedback exists).

Speeds are measured over the whole walk, start and stop included: forward = distance along the
start heading of the measured final pose / time from the first sample to standing; turning =
unwrapped measured torso yaw change / the same time. Each is compared with the pattern's own
speed (the same walk in the kinematic world: what the engine plans, start and stop included)
and with the steady-state nominal (ℓx/T_st, θ_step/(2 T_st)).
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import time
from dataclasses import asdict, dataclass, replace
from enum import StrEnum

import numpy as np

from sim.gait.errors import GaitError
from sim.gait.params import GaitParams
from sim.gait.requests import Rotate, Translate
from sim.physics.client import WorldConfig
from sim.physics.errors import PhysicsError
from sim.physics.walk import WalkResult, is_single_support, walk
from sim.physics.world import NAO_GAIT, Mode, World
from sim.robot.errors import RobotError
from sim.robot.model import NAO_LIP_HEIGHT

PAPER = NAO_GAIT
#: The scenarios' default turn limit: 40 deg steps slip in this world (see app/scenario.py).
TURN30 = replace(PAPER, max_step_turn=math.radians(30.0))
#: How the world's defaults were chosen (2-core machine, shared; back-to-back runs). Per 20 ms
#: sample on the 1 m forward walk: physics [ms] (stepSimulation only), then the acceptance walks
#: (forward 1 m, backward 0.5 m, left/right 0.3 m, turns 90°/180°): worst final error, worst
#: yaw error, least COP-inside fraction, and the "interior" fractions (≥ 5 mm inside) in that
#: order. "rigid" = arms and head fixed at the rest posture (12 leg motors instead of 22).
TUNING = (
    "2 ms SI 22 motors kp .30 (old default): 3.7 ms; 0.8 cm 0.40 deg in 1.000; "
    "int .86 .87 .46 .33 .45 .39",
    "2 ms SI rigid kp .30: 2.0 ms; 0.8 cm 0.30 deg in 1.000; int .86 .88 .36 .64 .26 .31",
    "2 ms MLCP-PGS rigid kp .30: 1.5 ms; forward only: 1.0 cm, int .81",
    "4 ms SI rigid kp .30 (default): 1.0 ms; 1.2 cm 0.26 deg in 0.990; "
    "int .89 .50 .31 .27 .70 .67; again with posture tol 0.1 mm: 1.1 cm 0.47 deg in 1.000; "
    "int .87 .49 .35 .29 .74 .68",
    "4 ms SI rigid kp .25: 1.0 ms; 1.4 cm 0.13 deg in 1.000; int .82 .42 .31 .32 .79 .83",
    "4 ms SI rigid kp .35: 1.0 ms; 0.8 cm 0.81 deg in 1.000; int .90 .56 .25 .27 .58 .69",
    "4 ms MLCP-PGS rigid kp .30: 0.8 ms; 0.9 cm 2.36 deg in 1.000; int .98 .82 .35 .36 .59 .62",
    "4 ms MLCP-PGS rigid kp .35: 0.8 ms; 1.0 cm 1.37 deg in 0.984; int .90 .76 .25 .27 .68 .64;"
    " again with posture tol 0.1 mm: 0.9 cm 2.33 deg in 0.996; int .90 .42 .36 .19 1.0 .90",
    "rejected, forward 1 m only (22 motors): SI 2 ms 50/20/10 iterations 2.7/2.5/1.8 ms but "
    "int .90/.36/.11; SI 4 ms 50 iterations 8 cm off; 5 ms 1-8 cm off, int .23-.77; "
    "MLCP-Dantzig 1.4 ms but 27 cm 22 deg off (int .01); enableConeFriction=0 no faster",
)
#: Fastest sets (world variant, step time [s], step length [m]) that walked 4 m in the last
#: ``run_bench(sweep=True)``, one per world variant of :data:`SWEEP_WORLDS`.
#: (Several faster-looking sets in between stayed up but ended 10–37 cm off target.)
FAST = (("default", 0.20, 0.11), ("no-spin", 0.24, 0.07), ("20Nm", 0.24, 0.10))
SWEEP_STEP_TIMES = (0.24, 0.22, 0.20)
SWEEP_STEP_LENGTHS = (0.07, 0.08, 0.09, 0.10, 0.11)
#: World variants swept: the default (10 N m legs, sole torsional friction 0.04 m), point
#: contacts only (no torsional friction), and 20 N m leg actuators.
SWEEP_WORLDS: dict[str, WorldConfig] = {
    "default": WorldConfig(),
    "no-spin": WorldConfig(spinning_friction=0.0),
    "20Nm": WorldConfig(leg_force=20.0),
}


class WalkKind(StrEnum):
    """A speed walk of the bench: 4 m forward (speeds in m/s) or a 360° turn (rad/s)."""

    FORWARD = "forward"
    TURN = "turn"


@dataclass(frozen=True, kw_only=True)
class SpeedRow:
    """One measured walk of ``kind``: speeds measured, planned and nominal, errors, RTF."""

    label: str
    kind: WalkKind
    step_time: float
    step: float
    fell: bool
    measured: float
    planned: float
    nominal: float
    walk_time: float
    position_error: float
    yaw_error_deg: float
    cop_inside: float
    rtf: float


def _unwrapped_yaw_change(r: WalkResult) -> float:
    yaws = np.unwrap(np.array([m.pose[2] for m in r.measurements]))
    return float(yaws[-1] - yaws[0]) if len(yaws) else float("nan")


def _speed_row(
    label: str, kind: WalkKind, params: GaitParams, config: WorldConfig | None
) -> SpeedRow:
    req = Translate(4.0) if kind == WalkKind.FORWARD else Rotate(2.0 * math.pi)
    with World(params, config=config) as world:  # set-up (connect, URDF) once: not timed
        t0 = time.perf_counter()
        r = walk([req], mode=Mode.PHYSICS, params=params, config=config, world=world)
        wall = time.perf_counter() - t0
        simulated = world.time  # every tick run: the walk and its settling
    plan = walk([req], mode=Mode.KINEMATIC, params=params)
    match kind:
        case WalkKind.FORWARD:
            measured = float(r.final_pose[0]) / r.walk_time
            planned = float(plan.final_pose[0]) / plan.walk_time
            nominal = params.max_step_x / params.step_time
            step = params.max_step_x
            st = params.step_time
        case WalkKind.TURN:
            measured = _unwrapped_yaw_change(r) / r.walk_time
            planned = _unwrapped_yaw_change(plan) / plan.walk_time
            step = _turn_step(plan)
            st = params.turn_step_time
            nominal = step / (2.0 * st)
    return SpeedRow(
        label=label,
        kind=kind,
        step_time=st,
        step=step,
        fell=r.fell,
        measured=measured,
        planned=planned,
        nominal=nominal,
        walk_time=r.walk_time,
        position_error=r.position_error,
        yaw_error_deg=math.degrees(r.yaw_error),
        cop_inside=r.cop_inside_fraction,
        rtf=simulated / wall,
    )


def _turn_step(plan: WalkResult) -> float:
    """Largest yaw change [rad] of the left foot over one of its swings in a planned turn."""
    yaws = np.unwrap([smp.left_foot[3] for smp in plan.samples])
    lifted = np.array([smp.left_foot[2] > 0.0 for smp in plan.samples], dtype=int)
    edges = np.diff(np.r_[0, lifted, 0])
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    steps = [
        abs(yaws[min(e, len(yaws) - 1)] - yaws[max(b - 1, 0)])
        for b, e in zip(starts, ends, strict=True)
    ]
    return float(max(steps)) if steps else 0.0


def _print_rows(rows: list[SpeedRow]) -> None:
    print(
        f"{'walk':28s} {'T_st':>5s} {'step':>6s} {'fell':>5s} {'measured':>9s} {'planned':>8s} "
        f"{'nominal':>8s} {'meas/plan':>9s} {'pos err':>8s} {'yaw err':>8s} {'COP in':>6s} "
        f"{'RTF':>5s}"
    )
    for r in rows:
        unit = "m/s" if r.kind == WalkKind.FORWARD else "rad/s"
        step = f"{r.step:.3f}" if r.kind == WalkKind.FORWARD else f"{math.degrees(r.step):.1f}d"
        print(
            f"{r.label:28s} {r.step_time:5.2f} {step:>6s} {r.fell!s:>5s} "
            f"{r.measured:6.3f}{unit[0]:>3s} {r.planned:8.3f} {r.nominal:8.3f} "
            f"{r.measured / r.planned:9.1%} {100 * r.position_error:6.1f}cm "
            f"{r.yaw_error_deg:6.1f}d {r.cop_inside:6.3f} {r.rtf:5.1f}"
        )
    print(
        "(forward speeds in m/s, turning speeds in rad/s; RTF = simulated time of every tick "
        "(the walk and its 0.5 s settling) / wall time of walk(), the world built before the "
        "clock starts)"
    )


def _timing_breakdown(params: GaitParams) -> dict[str, float]:
    """Per-sample wall time [ms] of engine step, posture + IK, and physics, over a 2 m walk."""
    from sim.gait.engine import WalkEngine
    from sim.physics.world import World

    with World(params) as w:
        e = WalkEngine(params, pose=(0.0, 0.0, 0.0))
        w.reset((0.0, 0.0, 0.0))
        e.request(Translate(2.0))
        t_eng = t_post = t_tick = 0.0
        n = 0
        while True:
            a = time.perf_counter()
            s = e.step()
            b = time.perf_counter()
            w._posture(s)  # the same solve the tick repeats (warm-started), timed alone
            c = time.perf_counter()
            w.tick(s)
            d = time.perf_counter()
            t_eng += b - a
            t_post += c - b
            t_tick += d - c
            n += 1
            if e.is_standing:
                break
    sim = n * params.sample_time
    total = t_eng + t_tick
    return {
        "engine_ms": 1e3 * t_eng / n,
        "posture_ik_ms": 1e3 * t_post / n,
        "tick_ms": 1e3 * t_tick / n,
        "physics_and_sensing_ms": 1e3 * (t_tick - t_post) / n,
        "rtf": sim / total,
    }


def _figure(out_dir: pathlib.Path, r: WalkResult, title: str, name: str) -> pathlib.Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    single = np.array([is_single_support(s) for s in r.samples])
    for k, (ax, lab) in enumerate(zip(axes, ("x", "y"), strict=True)):
        ax.plot(r.t, r.zmp[:, k], label="LIP ZMP (plan)", lw=1.5)
        ax.plot(r.t, r.cop[:, k], label="measured COP", lw=1.0)
        ax.plot(r.t, r.com[:, k], label="measured COM", lw=1.0, ls="--")
        lo, hi = ax.get_ylim()
        ax.fill_between(r.t, lo, hi, where=single, color="0.9", step="mid", label="single support")
        ax.set_ylim(lo, hi)
        ax.set_ylabel(f"{lab} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=8)
    axes[1].set_xlabel("t [s]")
    axes[0].set_title(f"{title}: COP RMS error {1e3 * r.cop_rms_error:.1f} mm")
    fig.tight_layout()
    path = out_dir / name
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _sweep() -> tuple[list[dict], dict[str, dict]]:
    """4 m forward walks over world variant × step time × step length; fastest that stands."""
    rows: list[dict] = []
    best: dict[str, dict] = {}
    n = len(SWEEP_STEP_TIMES) * len(SWEEP_STEP_LENGTHS) * len(SWEEP_WORLDS)
    print(f"\nsweep: 4 m forward walks, open loop ({n} sets)")
    print(
        f"{'world':>9s} {'T_st':>5s} {'l_x':>5s} {'fell':>5s} {'speed':>7s} {'pos err':>8s} "
        f"{'COP in':>6s}"
    )
    for wname, cfg in SWEEP_WORLDS.items():
        for st in SWEEP_STEP_TIMES:
            for lx in SWEEP_STEP_LENGTHS:
                key = {"world": wname, "step_time": st, "max_step_x": lx}
                try:
                    prm = GaitParams(com_height=NAO_LIP_HEIGHT, step_time=st, max_step_x=lx)
                    r = walk([Translate(4.0)], mode=Mode.PHYSICS, params=prm, config=cfg)
                except (GaitError, RobotError, PhysicsError) as e:  # walk()'s errors: a result
                    print(f"{wname:>9s} {st:5.2f} {lx:5.2f}  infeasible: {e}")
                    rows.append({**key, "error": str(e)})
                    continue
                ok = not r.fell and r.position_error <= 0.10
                speed = float(r.final_pose[0]) / r.walk_time
                row = {
                    **key,
                    "fell": r.fell,
                    "speed": speed,
                    "ok": ok,
                    "position_error": r.position_error,
                    "cop_inside": r.cop_inside_fraction,
                }
                rows.append(row)
                print(
                    f"{wname:>9s} {st:5.2f} {lx:5.2f} {r.fell!s:>5s} {speed:7.3f} "
                    f"{100 * r.position_error:6.1f}cm {r.cop_inside_fraction:6.3f}"
                )
                if ok and (wname not in best or speed > best[wname]["speed"]):
                    best[wname] = row
    for wname, row in best.items():
        print(f"fastest that walked 4 m without falling, ending within 10 cm, {wname}: {row}")
    standing = [r for r in rows if "error" not in r and not r["fell"]]
    if standing:
        top = max(standing, key=lambda r: r["speed"])
        print(f"fastest that walked 4 m without falling, any end error: {top}")
    return rows, best


def run_bench(out_dir: pathlib.Path, sweep: bool = False) -> None:
    """Run the physics bench, print its tables and write its files into ``out_dir``."""
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = [
        _speed_row("paper params, 4 m forward", WalkKind.FORWARD, PAPER, None),
        _speed_row("paper params, 360 deg turn", WalkKind.TURN, PAPER, None),
        _speed_row("paper, 360 deg turn, no-spin", WalkKind.TURN, PAPER, SWEEP_WORLDS["no-spin"]),
        _speed_row("360 deg turn, steps <= 30 deg", WalkKind.TURN, TURN30, None),
    ]
    fast = list(FAST)
    if sweep:
        sweep_rows, best = _sweep()
        (out_dir / "physics_sweep.json").write_text(json.dumps(sweep_rows, indent=2))
        fast = [(w, b["step_time"], b["max_step_x"]) for w, b in best.items()]
    for wname, st, lx in fast:
        prm = GaitParams(com_height=NAO_LIP_HEIGHT, step_time=st, max_step_x=lx)
        label = f"fast {wname} T={st:.2f} lx={lx:.2f}"
        rows.append(_speed_row(label, WalkKind.FORWARD, prm, SWEEP_WORLDS[wname]))
    print("\nphysics walking speeds (open loop, whole walk incl. start and stop)")
    _print_rows(rows)
    print("paper reports 0.22 m/s and 1.0 rad/s (SimSpark)")
    timing = _timing_breakdown(PAPER)
    print(
        "\nreal-time factor, engine + IK + physics, headless, one process: "
        f"{timing['rtf']:.1f}x  (per 20 ms sample: engine {timing['engine_ms']:.2f} ms, "
        f"posture+IK {timing['posture_ik_ms']:.2f} ms, physics+sensing "
        f"{timing['physics_and_sensing_ms']:.2f} ms)"
    )
    fwd = walk([Translate(1.0)], mode=Mode.PHYSICS, params=PAPER)
    fig = _figure(out_dir, fwd, "open loop, 1 m forward, paper params", "physics_cop_vs_zmp.png")
    print(f"figure: {fig}")
    (out_dir / "physics_bench.json").write_text(
        json.dumps(
            {
                "speeds": [asdict(r) for r in rows],
                "timing": timing,
                "cop_rms_forward_m": fwd.cop_rms_error,
            },
            indent=2,
        )
    )


def main(argv: list[str] | None = None) -> None:
    """CLI entry: ``python -m sim.physics.bench [--out DIR] [--sweep]``."""
    ap = argparse.ArgumentParser(description="physics bench")
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/bench"))
    ap.add_argument("--sweep", action="store_true")
    args = ap.parse_args(argv)
    run_bench(args.out, sweep=args.sweep)


if __name__ == "__main__":
    main()
