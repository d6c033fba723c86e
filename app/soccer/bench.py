"""``playground bench soccer``: time to score from midfield, and the real-time factor with N robots.

1. Score from midfield: the ``soccer_midfield`` scenario with the ball at each of ``SEEDS`` seeded
   positions (app/soccer/seeds.py, seed 1), in kinematic and physics mode: goals, median time to
   score, touches, falls; and the acceptance's count over the first five (physics ≥ 4/5 within
   60 s of simulated time, kinematic 5/5).
2. Real-time factor in physics with 1, 2 and 4 robots: the ``soccer_crossing`` robots (the first
   N of them) walking for ``RTF_SECONDS`` of simulated time; simulated time over wall time and
   over this process's CPU time (the machine may be shared); then the 4-robot matches
   ``RTF_MATCHES``, whose holding and static robots stand (and sleep) while one per team plays.
3. Scene rate in the browser with 4 robots: ``soccer_2v2`` served, one headless chromium tab,
   the match playing; frames per second of the 50 Hz scene loop and the frame build time.
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import replace

from app.scenario import Scenario, load_scenario
from app.soccer.match import Match
from app.soccer.seeds import ball_positions, with_ball
from sim.physics.world import MODES, Mode

SEEDS = 10
RTF_SECONDS = 10.0
#: 4-robot matches whose real-time factor is measured too (robots holding or static stand).
RTF_MATCHES = ("soccer_2v2", "soccer_defenders")


def bench_score(modes: tuple[str, ...] = MODES, n: int = SEEDS) -> None:
    sc = load_scenario("soccer_midfield")
    balls = ball_positions(1, n)
    print(f"\n== soccer: one robot from midfield, {n} seeded balls (seed 1), limit 60 s ==")
    print(f"{'mode':10s} {'ball x':>7s} {'ball y':>7s} {'goal s':>7s} {'touch':>5s} "
          f"{'ball m':>6s} {'fell':>4s} {'wall s':>7s}")  # fmt: skip
    for mode in modes:
        times, first5 = [], 0
        for k, ball in enumerate(balls):
            m = Match(with_ball(sc, ball, k + 1), mode)
            t0 = time.perf_counter()
            try:
                m.run()
            finally:
                m.close()
            met = m.metrics
            ok = met.scored and not met.own_goal and met.goal_time <= 60.0 and not met.fell
            times.append(met.goal_time if ok else float("inf"))
            first5 += ok and k < 5
            goal = f"{met.goal_time:7.2f}" if met.scored else "     --"
            print(f"{mode:10s} {ball[0]:7.2f} {ball[1]:7.2f} {goal} {met.ball_touches:5d} "
                  f"{met.ball_distance:6.2f} {str(met.fell):>4s} "
                  f"{time.perf_counter() - t0:7.1f}")  # fmt: skip
        med = statistics.median(times)
        print(f"{mode}: scored {sum(t < float('inf') for t in times)}/{n}, first five {first5}/5, "
              f"median time to score {med:.2f} s")  # fmt: skip


def bench_rtf(counts: tuple[int, ...] = (1, 2, 4)) -> None:
    sc = load_scenario("soccer_crossing")
    assert sc.soccer is not None
    print(f"\n== soccer: physics real-time factor, robots walking {RTF_SECONDS:.0f} s ==")
    print(f"{'robots':>6s} {'wall s':>7s} {'cpu s':>7s} {'RTF wall':>9s} {'RTF cpu':>8s} "
          f"{'step s':>7s} {'RTF step':>8s}")  # fmt: skip
    for n in counts:
        soccer = replace(sc.soccer, robots=sc.soccer.robots[:n])
        print(f"{n:6d} " + _timed(replace(sc, soccer=soccer, time_limit=RTF_SECONDS)))
    print("4-robot matches (standing robots sleep, sim/physics/arena.py):")
    for name in RTF_MATCHES:
        print(f"{name:>16s} " + _timed(replace(load_scenario(name), time_limit=RTF_SECONDS))[2:])
    print(
        "goal: >= 5x real time with 4 robots headless; 'step s' is the wall time inside "
        "PyBullet's stepSimulation, 'RTF step' the factor if everything else cost nothing"
    )


def _timed(sc: Scenario) -> str:
    """Play ``sc`` in physics: wall and CPU seconds, simulated time over each, and the seconds
    inside stepSimulation with the factor they alone would allow."""
    m = Match(sc, Mode.PHYSICS)
    w0, c0 = time.perf_counter(), time.process_time()
    try:
        m.run()
    finally:
        m.close()
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    step = m.arena.step_seconds
    return (
        f"{wall:7.1f} {cpu:7.1f} {m.t / wall:9.2f} {m.t / cpu:8.2f} {step:7.2f} "
        f"{m.t / step if step > 0 else math.inf:8.2f}"
    )


def bench_scene(mode: str = Mode.PHYSICS, seconds: float = 8.0, port: int = 8651) -> None:
    import numpy as np

    from app import commands as C
    from app.ui.browser import chromium, open_playground
    from app.ui.server import serve

    print(f"\n== soccer: scene rate with 4 robots, one chromium tab ({mode}) ==")
    server = serve(port=port, scenario="soccer_2v2", mode=mode, block=False)
    try:
        with chromium(width=1280, height=800) as ctx:
            open_playground(ctx, server.url, server.viser)
            server.submit(C.Play())
            time.sleep(2.0)
            f0 = server.frames
            time.sleep(seconds)
            rate = server.scene_rate(window=seconds)
            n = max(1, min(server.frames - f0, len(server.frame_durations)))
            build = np.array(list(server.frame_durations)[-n:]) * 1e3
            tel = server.session.snapshot()
        print(f"scene {rate:.1f} Hz (goal 50); frame build median {np.median(build):.2f} ms, "
              f"p95 {np.percentile(build, 95):.2f} ms; match at t = {tel.t:.1f} s")  # fmt: skip
    finally:
        server.stop()


def run_bench() -> None:
    bench_rtf()
    bench_score()
    bench_scene()
