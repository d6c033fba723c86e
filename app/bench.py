"""``playground bench [part ... | all]``: the benches (parts: ``PARTS``).

Benchmarks are not tests (STYLE.md): they print tables and write figures; nothing here asserts.
Each part lives next to the code it measures; this module only dispatches.
"""

from __future__ import annotations

import time
from enum import StrEnum
from pathlib import Path

from app.errors import InvalidArgument
from app.outdir import make_dir
from app.planning import PlanningMode
from app.presets import FAST_PRESET


class BenchPart(StrEnum):
    """A bench, measured next to the code it measures (module docstring)."""

    GAIT = "gait"
    PLANNER = "planner"
    PHYSICS = "physics"
    BALANCE = "balance"
    SESSION = "session"
    UI = "ui"
    SOAK = "soak"
    DRAG = "drag"
    OPTIMISE = "optimise"
    SOCCER = "soccer"


#: The parts' names, in the order ``all`` runs them (the CLI's help lists them).
PARTS = tuple(p.value for p in BenchPart)


def _rss_mb() -> float:
    """Resident set size of this process [MB] (/proc/self/status)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def bench_soak(minutes: float = 60.0, every: float = 4.0, seed: int = 1) -> None:
    """Soak: ``minutes`` of simulated time on cross_field with a re-target every ``every`` s
    (seeded random goals on the field), per mode; RSS at simulated minute 5 and at the end."""
    import math
    import random

    from app import commands as C
    from app.scenario import load_scenario
    from app.session import Session
    from sim.physics.world import Mode

    print(f"\n== soak: {minutes:.0f} simulated minutes, a re-target every {every:.0f} s ==")
    print(f"{'mode':10s} {'wall s':>7s} {'RSS@5min MB':>12s} {'RSS end MB':>11s} {'growth':>7s}")
    for mode in (Mode.KINEMATIC, Mode.PHYSICS):
        rng = random.Random(seed)
        s = Session(load_scenario("cross_field").with_mode(mode), planning=PlanningMode.SYNC)
        s.playing = True
        next_retarget, rss5 = every, None
        t0 = time.perf_counter()
        while s.t < 60.0 * minutes:
            if s.t >= next_retarget:
                x, y = rng.uniform(-13.0, 13.0), rng.uniform(-8.5, 8.5)
                s.submit(C.SetTarget(x, y, rng.uniform(-math.pi, math.pi)))
                next_retarget += every
            s.tick()
            if rss5 is None and s.t >= 300.0:
                rss5 = _rss_mb()
        end = _rss_mb()
        wall = time.perf_counter() - t0
        s.stop()
        growth = 100.0 * (end - rss5) / rss5 if rss5 else float("nan")
        print(f"{mode:10s} {wall:7.1f} {rss5 or float('nan'):12.1f} {end:11.1f} {growth:6.1f}%")
    print("goal: growth <= 5 % between minute 5 and the end")


def bench_session(out: Path) -> None:
    """Session tick cost (engine + world + bookkeeping), kinematic and physics, headless."""
    from app.scenario import load_scenario
    from app.session import Session
    from sim.physics.world import Mode

    print("\n== session: cost per tick on narrow_gap (headless, planning inline) ==")
    print(f"{'mode':10s} {'ticks':>6s} {'us/tick':>9s} {'real-time x':>12s}")
    for mode in (Mode.KINEMATIC, Mode.PHYSICS):
        sc = load_scenario("narrow_gap").with_mode(mode)
        # construction (URDF load, first plan) not timed
        s = Session(sc, planning=PlanningMode.SYNC)
        s.playing = True
        n = 0
        t0 = time.perf_counter()
        while not (s.finished or s.idle) and s.t < sc.time_limit:
            s.tick()
            n += 1
        wall = time.perf_counter() - t0
        s.stop()
        dt = s.params.sample_time
        print(f"{mode:10s} {n:6d} {1e6 * wall / n:9.1f} {n * dt / wall:12.1f}")


def run_bench(parts: list[str], out: Path, sweep: bool = False, preset: str | None = None) -> int:
    """Run the chosen parts (``all`` or none: every part). ``InvalidArgument`` before any part
    runs for an unknown part, a bad ``preset``, or an option no chosen part reads (``--sweep``
    without ``physics``, ``--preset`` without ``optimise``: they would be ignored)."""
    chosen = list(PARTS) if not parts or "all" in parts else parts
    unknown = [p for p in chosen if p not in PARTS]
    if unknown:
        raise InvalidArgument(
            f"unknown bench part(s) {', '.join(unknown)}; choose from {', '.join(PARTS)} or all"
        )
    if sweep and BenchPart.PHYSICS not in chosen:
        raise InvalidArgument("--sweep is an option of the physics part: bench physics --sweep")
    if preset is not None and BenchPart.OPTIMISE not in chosen:
        raise InvalidArgument(
            "--preset is an option of the optimise part: bench optimise --preset NAME"
        )
    preset = FAST_PRESET if preset is None else preset
    if BenchPart.OPTIMISE in chosen:  # before any part runs: InvalidScenario for a bad preset
        from app.scenario import read_preset

        read_preset(preset)
    make_dir(out, "--out")
    for part in map(BenchPart, chosen):
        t0 = time.perf_counter()
        match part:
            case BenchPart.GAIT:
                from sim.gait.bench import run_bench as gait_bench

                gait_bench(out / "gait")
            case BenchPart.PLANNER:
                from planner.bench import run_bench as planner_bench

                planner_bench()
            case BenchPart.PHYSICS:
                from sim.physics.bench import run_bench as physics_bench

                physics_bench(out / "physics", sweep=sweep)
            case BenchPart.BALANCE:
                from sim.balance.bench import run_bench as balance_bench

                balance_bench(out / "balance")
            case BenchPart.SESSION:
                bench_session(out)
            case BenchPart.SOAK:
                bench_soak()
            case BenchPart.DRAG:
                from app.drag_bench import bench_drag

                bench_drag()
            case BenchPart.OPTIMISE:
                from app.optimise.bench import run_bench as optimise_bench

                optimise_bench(preset)
            case BenchPart.SOCCER:
                from app.soccer.bench import run_bench as soccer_bench

                soccer_bench()
            case BenchPart.UI:
                from app.ui.bench import run_bench as ui_bench

                ui_bench()
        print(f"[bench {part}: {time.perf_counter() - t0:.1f} s]")
    return 0
