"""``playground bench optimise [--preset NAME]``: the optimiser's throughput and a preset on a
course it did not see.

Throughput: ``TASKS`` physics evaluations of the training course's 4 m forward walk (the
scenario default gait) on the local pool with 1 and 2 workers and on a local Ray with 2 CPUs
(when ray is installed): evaluations per second and the 2-worker / 1-worker scaling ratio; then
what a 100-evaluation generation of the whole training course would take on N cores, from the
measured single-worker time of one course evaluation and the measured 2-core efficiency (an
estimate: it assumes that efficiency holds for N cores, as for independent tasks on a cluster).

Preset: the "unseen" course (harness.COURSES) in physics with the balance stabiliser on (as the
session walks in physics and the optimiser tunes by default; harness module docstring,
"Balance"), the scenario default gait and the preset, then the preset open loop for comparison:
each item's time, speed and final errors against the issue's goals (forward >= 0.60 m/s over
4 m incl. start and stop, turning >= 1.5 rad/s, every item within 10 cm and 10 deg, no fall).
Nothing asserts: the table says "yes" or "no" per goal. Spread: the same course from ``SPREAD``
starts (the nominal one and jittered ones, harness module docstring, "Spread"): how often each
item met its goal, its falls, and the range of speeds, errors and times.
"""

from __future__ import annotations

import math
import time

from app.errors import InvalidArgument
from app.optimise.backends import LocalPool, RayBackend
from app.optimise.harness import COURSES, Measure, evaluate_item, gait_values, preset_values
from app.presets import DEFAULT_PRESET, FAST_PRESET
from sim.physics.world import Mode

#: Evaluations per throughput measurement.
TASKS = 8
#: Goals of the preset on the unseen course (issue 13).
GOAL_FORWARD = 0.60  # m/s
GOAL_TURN = 1.5  # rad/s
GOAL_POSITION = 0.10  # m
GOAL_YAW_DEG = 10.0
CORES = (2, 8, 32, 128)
#: Starts of the spread table: the nominal one and SPREAD − 1 jittered ones.
SPREAD = 8


def _rate(backend, tasks: list[tuple]) -> tuple[float, float]:  # noqa: ANN001 - a Backend
    """(evaluations per second, wall seconds) of ``tasks`` on ``backend`` (start-up excluded:
    one warm-up task per worker first)."""
    backend.map(evaluate_item, tasks[: backend.workers])
    t0 = time.perf_counter()
    backend.map(evaluate_item, tasks)
    wall = time.perf_counter() - t0
    return len(tasks) / wall, wall


def throughput() -> None:
    from app.scenario import DEFAULT_GAIT

    gait = gait_values(DEFAULT_GAIT)
    item = COURSES["train"][0]
    tasks = [(item, gait, Mode.PHYSICS, 1)] * TASKS
    print(
        f"\n== optimise: throughput, {TASKS} physics evaluations of {item.name!r} "
        "(stabiliser on) =="
    )
    print(f"{'backend':22s} {'evals/s':>8s} {'wall s':>7s}")
    rates = {}
    for label, make in (
        ("local pool, 1 worker", lambda: LocalPool(1)),
        ("local pool, 2 workers", lambda: LocalPool(2)),
        ("local Ray, 2 CPUs", lambda: RayBackend(cpus=2)),
    ):
        try:
            b = make()
        except InvalidArgument as e:  # ray not installed: say so, measure the others
            print(f"{label:22s} not available: {e}")
            continue
        try:
            rates[label] = _rate(b, tasks)
        finally:
            b.close()
        print(f"{label:22s} {rates[label][0]:8.3f} {rates[label][1]:7.2f}")
    one = rates["local pool, 1 worker"][0]
    two = rates["local pool, 2 workers"][0]
    print(f"scaling 2 / 1 workers: {two / one:.2f} (ideal 2.00)")
    if "local Ray, 2 CPUs" in rates:
        print(f"Ray 2 CPUs / local pool 2 workers: {rates['local Ray, 2 CPUs'][0] / two:.2f}")
    t0 = time.process_time()
    for it in COURSES["train"]:
        evaluate_item(it, gait, Mode.PHYSICS, 1)
    course_cpu = time.process_time() - t0
    efficiency = two / (2.0 * one)
    n = len(COURSES["train"])
    print(f"one training-course evaluation ({n} items, default gait): {course_cpu:.1f} CPU s")
    print(
        "a 100-evaluation generation on N cores (x efficiency "
        f"{efficiency:.2f}): "
        + ", ".join(f"N={n}: {100 * course_cpu / (n * efficiency):.0f} s" for n in CORES)
    )


def _goal_met(r) -> bool:  # noqa: ANN001 - an ItemResult
    """The issue's goal for one played item: within 10 cm / 10°, no fall, no error, and the
    forward or turning speed goal when the item measures one."""
    ok = r.position_error <= GOAL_POSITION and r.yaw_error_deg <= GOAL_YAW_DEG
    ok = ok and not r.fell and not r.error
    if r.measure == Measure.FORWARD:
        ok = ok and r.speed >= GOAL_FORWARD
    elif r.measure == Measure.TURN:
        ok = ok and r.speed >= GOAL_TURN
    return ok


def preset_on_unseen(name: str, stabilise: bool = True) -> None:
    from app.scenario import read_preset

    preset = read_preset(name)
    gait = preset_values(preset)
    loop = "stabiliser on" if stabilise else "open loop"
    if stabilise and preset.balance:
        loop += " with the preset's [balance] " + ", ".join(
            f"{k} {v:g}" for k, v in preset.balance.items()
        )
    print(f"\n== optimise: preset {name!r} on the unseen course, physics, {loop} ==")
    print(
        f"{'item':22s} {'time s':>7s} {'speed':>8s} {'pos cm':>7s} {'yaw deg':>8s} "
        f"{'fell':>5s} {'COP in':>6s} {'goal met':>8s}"
    )
    for it in COURSES["unseen"]:
        r = evaluate_item(it, gait, Mode.PHYSICS, 1, stabilise)
        ok = _goal_met(r)
        unit = {"forward": "m/s", "turn": "rad/s"}.get(r.measure, "")
        speed = "" if math.isnan(r.speed) else f"{r.speed:.3f}"
        print(
            f"{it.name:22s} {r.time:7.2f} {speed:>5s}{unit[:1]:>3s} "
            f"{100 * r.position_error:7.1f} {r.yaw_error_deg:8.1f} {r.fell!s:>5s} "
            f"{r.cop_inside:6.3f} {'yes' if ok else 'no':>8s}  {r.error}"
        )
    print(
        f"goals: forward >= {GOAL_FORWARD} m/s over 4 m, turning >= {GOAL_TURN} rad/s, "
        f"within {100 * GOAL_POSITION:.0f} cm / {GOAL_YAW_DEG:.0f} deg, no fall"
    )


def preset_spread(name: str, n: int = SPREAD) -> None:
    """The unseen course at the nominal start and ``n − 1`` jittered ones (harness module
    docstring, "Spread"), stabiliser on, on the local pool: per item how often each goal held."""
    from app.scenario import read_preset

    gait = preset_values(read_preset(name))
    items = COURSES["unseen"]
    tasks = [(it, gait, Mode.PHYSICS, 1, True, k) for it in items for k in range(n)]
    pool = LocalPool(2)
    try:
        results = pool.map(evaluate_item, tasks)
    finally:
        pool.close()
    print(
        f"\n== optimise: preset {name!r} on the unseen course from {n} starts (the nominal one "
        f"and {n - 1} jittered by <= 1 mm / 0.06 deg), physics, stabiliser on =="
    )
    print(
        f"{'item':22s} {'goal met':>8s} {'falls':>5s} {'speed min-max':>13s} "
        f"{'pos cm med/max':>14s} {'yaw deg max':>11s} {'time s min-max':>14s}"
    )
    for i, it in enumerate(items):
        rs = results[i * n : (i + 1) * n]
        speeds = [r.speed for r in rs if not math.isnan(r.speed)]
        pos = sorted(100 * r.position_error for r in rs)
        sp = f"{min(speeds):.3f}-{max(speeds):.3f}" if speeds else ""
        print(
            f"{it.name:22s} {sum(map(_goal_met, rs)):4d}/{n:<3d} {sum(r.fell for r in rs):5d} "
            f"{sp:>13s} {pos[len(pos) // 2]:6.1f}/{pos[-1]:<7.1f} "
            f"{max(r.yaw_error_deg for r in rs):11.1f} "
            f"{min(r.time for r in rs):6.2f}-{max(r.time for r in rs):<7.2f}"
        )


def run_bench(preset: str = FAST_PRESET) -> None:
    preset_on_unseen(DEFAULT_PRESET)
    preset_on_unseen(preset)
    preset_spread(preset)
    preset_on_unseen(preset, stabilise=False)
    throughput()
