"""``playground bench [gait planner physics ui session | all]``: the speed and quality benches.

Benchmarks are not tests (STYLE.md): they print tables and write figures; nothing here asserts.
Each part lives next to the code it measures; this module only dispatches.
"""

from __future__ import annotations

import time
from pathlib import Path

PARTS = ("gait", "planner", "physics", "session", "ui")


def bench_session(out: Path) -> None:
    """Session tick cost (engine + world + bookkeeping), kinematic and physics, headless."""
    from app.scenario import load_scenario
    from app.session import Session

    print("\n== session: cost per tick on narrow_gap (headless, planning inline) ==")
    print(f"{'mode':10s} {'ticks':>6s} {'us/tick':>9s} {'real-time x':>12s}")
    for mode in ("kinematic", "physics"):
        sc = load_scenario("narrow_gap").with_mode(mode)
        s = Session(sc, planning="sync")  # construction (URDF load, first plan) not timed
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


def run_bench(parts: list[str], out: Path, sweep: bool = False) -> int:
    chosen = list(PARTS) if not parts or "all" in parts else parts
    unknown = [p for p in chosen if p not in PARTS]
    if unknown:
        print(f"unknown bench part(s) {', '.join(unknown)}; choose from {', '.join(PARTS)} or all")
        return 2
    out.mkdir(parents=True, exist_ok=True)
    for part in chosen:
        t0 = time.perf_counter()
        if part == "gait":
            from sim.gait.bench import run_bench as gait_bench

            gait_bench(out / "gait")
        elif part == "planner":
            from planner.bench import run_bench as planner_bench

            planner_bench()
        elif part == "physics":
            from sim.physics.bench import run_bench as physics_bench

            physics_bench(out / "physics", sweep=sweep)
        elif part == "session":
            bench_session(out)
        elif part == "ui":
            from app.ui.bench import run_bench as ui_bench

            ui_bench()
        print(f"[bench {part}: {time.perf_counter() - t0:.1f} s]")
    return 0
