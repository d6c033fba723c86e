"""Headless scenario runner: ``playground run SCENARIO... [--out DIR] [--mode] [--workers N]``.

Every file is validated first; an invalid one is reported (file, key, line), nothing is written
for it, and the exit status is non-zero. Valid scenarios run in parallel worker processes (or as
Ray tasks with ``--backend ray``; app/optimise/backends.py), as fast as they can (planning
inline, so a run is deterministic for its seed), each with a progress bar.
Per scenario, ``DIR/<name>/`` receives ``metrics.json``, ``trajectory.csv`` (one row per tick),
``events.log`` and two PNG figures (field view; COM/ZMP/COP against time). A summary table ends
the run; the exit status is non-zero when a scenario fails its success criteria.

Planning outcome. An approximate plan ends short of the goal: it is not a path to it, so the run
stops there and counts as "no path" (the robot does not walk it). ``no_path`` in the metrics is the
outcome of the last planning attempt, and a verdict carries its reason in words (the planner's
message, e.g. "start ... is inside an obstacle"), not only a distance.

Interrupts. SIGINT (Ctrl-C) or SIGTERM ends the run: the worker processes are terminated and
joined, a one-line note is printed, and the exit status is 128 + the signal number; no process is
left behind. Workers ignore SIGINT, so a Ctrl-C to the whole process group prints no traceback.
"""

from __future__ import annotations

import csv
import json
import math
import os
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from app import commands as C
from app.errors import Interrupted, InvalidArgument, InvalidScenario
from app.optimise.backends import (
    Backend,
    BackendKind,
    interruptible,
    make_backend,
    report_progress,
)
from app.outdir import clear_run_files, make_dir
from app.planning import PlanningMode
from app.progress import on_terminal, terminal_bar
from app.scenario import (
    ALL_SCENARIOS,
    Expect,
    Scenario,
    key_line,
    list_scenarios,
    load_scenario,
)
from app.telemetry import EventKind
from planner import PathStatus
from sim.gait.frames import wrap_angle

TRAJECTORY_COLUMNS = (
    "t", "pose_x", "pose_y", "pose_yaw", "com_x", "com_y", "com_z",
    "lip_com_x", "lip_com_y", "zmp_des_x", "zmp_des_y", "zmp_lip_x", "zmp_lip_y",
    "cop_x", "cop_y", "support", "phase", "request_id", "fell",
    "balance_margin", "balance_flag", "dcm_err_x", "dcm_err_y", "zmp_off_sag", "zmp_off_lat",
    "slip_left", "slip_right", "slip_yaw_left", "slip_yaw_right",
)  # fmt: skip


@dataclass(frozen=True)
class Outcome:
    """What a finished scenario run reports back to the main process."""

    name: str
    ok: bool
    verdict: str
    metrics: dict
    out_dir: str


def evaluate(sc: Scenario, m: dict) -> tuple[bool, str]:
    """Apply the scenario's success criteria to its metrics; returns (ok, reason in words).

    ``m["reason"]`` (the last planning or walking error, "" if none) is part of every failing
    verdict and of a "no path" one.
    """
    crit = sc.success
    why = f" ({m['reason']})" if m.get("reason") else ""
    if m.get("refused_events"):  # the scenario did not play as written
        first, more = m["refused_events"][0], len(m["refused_events"]) - 1
        return False, f"scenario event {first}" + (f" (+{more} more)" if more else "")
    if m["fell"] and not crit.allow_fall:
        return False, "fell" + why
    if crit.expect is Expect.NO_PATH:
        if not m["no_path"]:
            return False, "expected no path, but planning succeeded" + why
        if m["distance_walked"] > 0.05:
            return False, f"expected to stay, walked {m['distance_walked']:.2f} m" + why
        return True, "no path, reported cleanly" + why
    if m["no_path"]:
        return False, "not reached: no path" + why
    if not m["reached"]:
        pos, head = m["final_position_error"], m["final_heading_error_deg"]
        return False, f"not reached: {pos * 1000:.0f} mm, {head:.1f} deg off" + why
    if m["final_position_error"] > crit.position_tol:
        return False, f"final position error {m['final_position_error'] * 1000:.0f} mm"
    if m["final_heading_error_deg"] > crit.heading_tol_deg:
        return False, f"final heading error {m['final_heading_error_deg']:.1f} deg"
    return True, "reached"


#: Metrics measured on the wall clock: they differ from run to run and between backends, so
#: nothing scores them (the optimiser's cost) or compares them (the backend tests).
WALL_CLOCK_METRICS = (
    "wall_time",
    "real_time_factor",
    "planning_time_mean",
    "planning_time_max",
    "first_solution_time_max",
)


def metrics_dict(session, wall_time: float) -> dict:
    """The metrics.json of a run; times [s] rounded to the µs, as the 20 ms tick's sums carry
    round-off (a time to reach of 44.02000000000128 s)."""
    m = session.metrics
    return {
        "scenario": session.scenario.name,
        "mode": session.mode,
        "reached": m.reached,
        "goals_reached": m.goals_reached,
        "goals": len(session.goals),
        "fell": m.fell,
        "falls": m.falls,
        "no_path": m.no_path,
        "sim_time": round(m.sim_time, 6),
        "wall_time": round(wall_time, 3),
        "real_time_factor": round(m.sim_time / wall_time, 2) if wall_time > 0 else None,
        "path_length": m.path_length,
        "distance_walked": m.distance_walked,
        "final_position_error": m.final_position_error,
        "final_heading_error_deg": m.final_heading_error_deg,
        "mean_speed": m.mean_speed,
        "replans": m.replans,
        "reentry_delays": [round(d, 6) for d in m.reentry_delays],
        "max_zmp_error": m.max_zmp_error,
        "cop_inside_fraction": m.cop_inside_fraction,
        "requests_executed": m.requests_executed,
        "stops": m.stops,
        "time_to_reach": round(m.time_to_reach, 6),
        "shortest_length": m.shortest_length,
        "path_efficiency": m.path_efficiency,
        "plans": m.plans,
        "planning_time_mean": m.planning_time_mean,
        "planning_time_max": m.planning_time_max,
        "first_solution_time_max": m.first_solution_time_max,
        "plan_length_ratio": m.plan_length_ratio,
        "plan_states": m.plan_states,
        "plan_failures": m.plan_failures,
        "gait_refusals": m.gait_refusals,
        "balance_flags": [round(t, 6) for t in m.balance_flags],
        "reflexes": [round(t, 6) for t in m.reflexes],
        "refused_events": list(m.refused_events),
    }


class _NoPathToGoal(Exception):
    """Raised from the tick callback to end a run whose plan does not reach the goal."""


def _planning_outcome(session, events: list, approximate: str) -> tuple[bool, str]:
    """(no_path, reason): whether the last planning attempt gave no path to the goal, and the
    last error in words ("" if none). ``approximate`` is the message of an approximate plan that
    ended the run ("" if none)."""
    if approximate:
        return True, approximate
    outcomes = [
        e for e in events if e.kind in (EventKind.PLANNED, EventKind.REPLANNED, EventKind.NO_PATH)
    ]
    no_path = bool(outcomes) and outcomes[-1].kind == EventKind.NO_PATH
    return no_path, session.last_error


def _json_safe(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, list):
        return [_json_safe(x) for x in v]
    return v


@dataclass(frozen=True)
class Played:
    """A finished scenario run, before anything is written: its metrics (verdict included), the
    trajectory rows, the plans' waypoints, the executed footsteps, the event log and the (stopped)
    session the figures read."""

    metrics: dict
    rows: list
    paths: list
    executed: list
    log: list
    session: object


def simulate(sc: Scenario, progress=None, *, stabilise: bool = True) -> Played:
    """Run one validated scenario to its end; nothing is written (the optimiser's harness and
    :func:`play` share it). ``stabilise=False`` switches the session's balance stabiliser off
    before the first tick (``C.SetBalance``; physics mode only has one)."""
    from app.session import Session

    t0 = time.perf_counter()
    session = Session(sc, planning=PlanningMode.SYNC)
    if not stabilise:
        session.submit(C.SetBalance(False))
    rows: list[tuple] = []
    paths: list[np.ndarray] = []
    last_plan = None
    approximate = ""
    n = 0

    def check_plan(sess) -> None:
        nonlocal last_plan, approximate
        path = sess.plan_path
        # by value: the session may build the path it reports afresh on every call
        if path is not None and (
            last_plan is None or not np.array_equal(path.waypoints, last_plan)
        ):
            last_plan = path.waypoints
            if path.status == PathStatus.APPROXIMATE:
                approximate = path.message
                raise _NoPathToGoal(path.message)
            paths.append(np.array(path.waypoints))

    def record(sess) -> None:
        nonlocal n
        # one row per 20 ms tick: a tick whose sample the legs could not follow stands the
        # robot without advancing the clock, and is not written a second time at the same t
        if not rows or round(sess.t, 6) > rows[-1][0]:
            rows.append(_row(sess))
        check_plan(sess)
        n += 1
        if progress is not None and n % 25 == 0:
            progress(sess.t / sc.time_limit)

    try:
        check_plan(session)  # the first plan is made when the session is built
        session.run_headless(record)
    except _NoPathToGoal:
        pass
    finally:
        session.stop()
    executed = session.executed_footsteps()
    wall = time.perf_counter() - t0
    metrics = metrics_dict(session, wall)
    events = session.all_events
    metrics["no_path"], metrics["reason"] = _planning_outcome(session, events, approximate)
    if approximate:
        metrics["final_position_error"] = float(np.hypot(*(session.pose[:2] - session.target[:2])))
        yaw_error = wrap_angle(float(session.pose[2] - session.target[2]))
        metrics["final_heading_error_deg"] = abs(math.degrees(yaw_error))
    ok, verdict = evaluate(sc, metrics)
    metrics["success"] = ok
    metrics["verdict"] = verdict
    log = [(e.t, e.kind, e.message) for e in events]
    if approximate:
        log.append(
            (session.t, EventKind.NO_PATH, f"{approximate}: not a path to the goal, run stopped")
        )
    return Played(metrics, rows, paths, executed, log, session)


def play(sc: Scenario, out_dir: Path, progress=None) -> Outcome:
    """Run one validated scenario to its end and write its files into ``out_dir``."""
    if sc.soccer is not None:  # a match of robots and a ball (app/soccer/report.py)
        from app.soccer.report import play_match

        return play_match(sc, out_dir, progress)
    run = simulate(sc, progress)
    metrics, rows = run.metrics, run.rows
    out_dir.mkdir(parents=True, exist_ok=True)
    clear_run_files(out_dir)
    with open(out_dir / "trajectory.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(TRAJECTORY_COLUMNS)
        w.writerows(rows)
    log = run.log
    (out_dir / "events.log").write_text("".join(f"{t:9.3f}  {k:10s} {m}\n" for t, k, m in log))
    from app.figures import field_figure, time_figure

    traj = np.array([r[:15] for r in rows], dtype=float).reshape(-1, 15)
    support = [r[15] for r in rows]
    field_figure(out_dir / "field.png", scenario=sc, session=run.session, traj=traj,
                 paths=run.paths, footsteps=run.executed)  # fmt: skip
    time_figure(out_dir / "com_zmp.png", sc, traj, support)
    # last: a folder with a metrics.json holds the whole run
    (out_dir / "metrics.json").write_text(
        json.dumps({k: _json_safe(v) for k, v in metrics.items()}, indent=2) + "\n"
    )
    if progress is not None:
        progress(1.0)
    return Outcome(sc.name, metrics["success"], metrics["verdict"], metrics, str(out_dir))


def _row(session) -> tuple:
    # the tick as measured: after a fall the session already stands the robot up again
    (m, bal), s, p = session.tick_state, session.gait_sample, session.pose
    cop = np.asarray(m.cop, dtype=float)
    b, flag = bal if bal is not None else (None, False)
    balance = (
        (b.margin, int(flag), *b.dcm_error, *b.zmp_offset, *b.slip[:, 0], *b.slip[:, 1])
        if b is not None
        else (math.nan, 0, *([math.nan] * 8))
    )
    return (
        round(session.t, 6), p[0], p[1], p[2], *np.asarray(m.com, dtype=float)[:3],
        s.com[0], s.com[1], *s.zmp_desired, *s.zmp_lip, cop[0], cop[1],
        s.support, s.phase, -1 if s.request_id is None else s.request_id, int(bool(m.fell)),
        *balance,
    )  # fmt: skip


def _worker(sc: Scenario, out_dir: str) -> Outcome:
    def progress(frac: float) -> None:
        report_progress(sc.name, frac)

    try:
        return play(sc, Path(out_dir), progress)
    except Exception as e:  # noqa: BLE001 - one broken run must not take the others down
        import traceback

        traceback.print_exc()
        return Outcome(sc.name, False, f"crashed: {type(e).__name__}: {e}", {}, out_dir)


class _Bars:
    """One progress bar per scenario: tqdm bars on a terminal, milestones (every 25 %) in a log."""

    def __init__(self, names: list[str]) -> None:
        self.milestone = dict.fromkeys(names, -1)
        self.bars: dict = {}
        if on_terminal():
            width = max(len(n) for n in names)
            self.bars = {
                n: terminal_bar(
                    total=1.0,
                    desc=f"{n:<{width}}",
                    position=i,
                    rows=len(names),
                    bar_format="{desc} [{bar:30}] {percentage:3.0f}%",
                )  # fmt: skip
                for i, n in enumerate(names)
            }

    def update(self, name: str, frac: float) -> None:
        f = min(1.0, max(0.0, frac))
        if self.bars:
            bar = self.bars[name]
            bar.n = f
            bar.refresh()
            return
        q = int(f * 4)
        if q > self.milestone[name]:
            self.milestone[name] = q
            print(f"  {name}: {25 * q}%", flush=True)

    def close(self) -> None:
        for bar in self.bars.values():
            bar.close()


def _run_pool(valid: list[Scenario], out: Path, backend: Backend) -> list[Outcome]:
    """Run ``valid`` through ``backend`` with progress bars (app/optimise/backends.py: on any
    exception, an interrupt included, the workers are stopped before it propagates; a scenario
    whose worker process died is reported as crashed, the others still run)."""
    bars = _Bars([sc.name for sc in valid])
    tasks = [(sc, str(out / sc.name)) for sc in valid]
    try:
        return backend.map(
            _worker,
            tasks,
            on_progress=bars.update,
            on_done=lambda i, _o: bars.update(valid[i].name, 1.0),
            on_lost=lambda i, why: Outcome(
                valid[i].name, False, f"crashed: {why}", {}, tasks[i][1]
            ),
        )
    finally:
        bars.close()


def _resolve(names: list[str]) -> list[str]:
    out: list[str] = []
    for n in names:
        out.extend(list_scenarios() if n == ALL_SCENARIOS else [n])
    return out


def run_scenarios(
    names: list[str],
    out: Path,
    mode: str | None = None,
    workers: int | None = None,
    *,
    backend: str = BackendKind.LOCAL,
    address: str | None = None,
    preset: str | None = None,
) -> int:
    """Validate, run and summarise; returns the process exit status. ``backend`` "local" (a
    process pool of ``workers``) or "ray" (``workers`` CPUs of a local Ray, or the cluster at
    ``address``): app/optimise/backends.py. ``preset`` replaces every scenario's gait and
    stabiliser gains by that preset's (static/gaits/<name>.toml, app/presets.py)."""
    from app.presets import preset_command

    chosen = preset_command(preset) if preset is not None else None  # InvalidCommand
    failures = 0
    valid: list[Scenario] = []
    for n in _resolve(names):
        try:
            sc = load_scenario(n)
            if mode is not None:
                sc = sc.with_mode(mode)
            if chosen is not None:  # the preset's gait and gains (app/presets.py)
                sc = replace(sc, gait=chosen.params, balance=chosen.balance)
            valid.append(sc)
        except InvalidScenario as e:
            print(f"invalid scenario: {e}", file=sys.stderr)
            failures += 1
    seen: dict[str, Scenario] = {}
    for sc in valid:
        if sc.name in seen:
            first = seen[sc.name].source
            line = key_line(Path(sc.source).read_text(), "name") if sc.source else None
            e = InvalidScenario(sc.source, "name", f"{sc.name!r} is also {first}'s name", line)
            print(f"invalid scenario: {e} (each names its output folder)", file=sys.stderr)
            return 2
        seen[sc.name] = sc
    outcomes: list[Outcome] = []
    if valid:
        try:  # probed only: each scenario makes its folder as it starts
            make_dir(out, "--out", keep=False)
        except InvalidArgument as e:
            print(f"playground run: {e}", file=sys.stderr)
            return 2
        if backend == BackendKind.LOCAL:
            workers = workers or min(len(valid), os.cpu_count() or 1)
        try:
            with interruptible():
                pool = make_backend(backend, workers=workers, address=address)
                try:
                    outcomes = _run_pool(valid, out, pool)
                finally:
                    pool.close()
        except Interrupted as e:
            print(f"\ninterrupted by {e}: workers stopped", file=sys.stderr)
            return 128 + e.signum
    _summary(outcomes)
    failures += sum(not o.ok for o in outcomes)
    return 1 if failures else 0


def _summary(outcomes: list[Outcome]) -> None:
    """The table at the end of a run: one-robot scenarios, then soccer matches in their own
    table (a match has no single pose error, path or COP of one robot to show)."""
    if not outcomes:
        return
    ordered = sorted(outcomes, key=lambda o: o.name)
    matches = [o for o in ordered if o.metrics and "scored" in o.metrics]
    walks = [o for o in ordered if o not in matches]
    if walks:
        _walk_table(walks)
    if matches:
        _match_table(matches)


def _na(v: float | None, scale: float = 1.0, fmt: str = "7.1f", unit: str = "") -> str:
    """``v × scale`` in ``fmt`` with its unit, or n/a (right-aligned to the same width)."""
    width = int(fmt.split(".")[0]) + len(unit)
    if v is None or not math.isfinite(v):
        return "n/a".rjust(width)
    return format(v * scale, fmt) + unit


def _header(first: str, rest: str) -> None:
    """A table's header (the columns every table starts with, then ``rest``) and its rule."""
    hdr = f"{first:24s} {'mode':9s} {'result':6s} {'sim s':>7s} {'wall s':>7s} {rest}  verdict"
    print()
    print(hdr)
    print("-" * len(hdr))


def _row_start(o: Outcome) -> str:
    """The columns every table's row starts with (``_header``)."""
    m = o.metrics
    return (
        f"{o.name:24s} {m['mode']:9s} {'ok' if o.ok else 'FAIL':6s} {m['sim_time']:7.2f} "
        f"{m['wall_time']:7.2f}"
    )


def _walk_table(outcomes: list[Outcome]) -> None:
    _header(
        "scenario",
        f"{'pos mm':>7s} {'head°':>6s} {'walked':>7s} {'L*':>6s} {'eff':>5s} {'stops':>5s} "
        f"{'m/s':>5s} {'repl':>4s} {'COP in':>6s}",
    )
    for o in outcomes:
        m = o.metrics
        if not m:
            print(f"{o.name:24s} {'':9s} {'FAIL':6s} {o.verdict}")
            continue
        print(
            f"{_row_start(o)} {_na(m['final_position_error'], 1000)} "
            f"{_na(m['final_heading_error_deg'], 1, '6.2f')} {m['distance_walked']:7.2f} "
            f"{_na(m['shortest_length'], 1, '6.2f')} {_na(m['path_efficiency'], 1, '5.2f')} "
            f"{m['stops']:5d} {m['mean_speed']:5.2f} {m['replans']:4d} "
            f"{_na(m['cop_inside_fraction'], 100, '5.1f', '%')}"
            f"  {o.verdict}"
        )


def _match_table(outcomes: list[Outcome]) -> None:
    _header("match", f"{'robots':>6s} {'touches':>7s} {'ball m':>6s}")
    for o in outcomes:
        m = o.metrics
        print(
            f"{_row_start(o)} {len(m['robots']):6d} {m['ball_touches']:7d} "
            f"{m['ball_distance']:6.2f}  {o.verdict}"
        )
