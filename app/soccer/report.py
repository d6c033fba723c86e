"""The runner's side of a soccer scenario: play the match, judge it, write its files.

``DIR/<name>/`` receives ``metrics.json`` (goal_time, ball_touches, ball_distance, scored,
scoring_team, own_goal, falls, sole_overlaps, min_robot_distance, … and per-robot metrics under
``robots``), ``trajectory.csv`` (per tick: t, ball x, y, then x, y, yaw, state of every robot),
``events.log`` and ``field.png`` (the field, its goal posts and the ``[[obstacles]]`` played,
robot tracks from a dot at the start to a footprint circle at the end, and the ball's track).
"""

from __future__ import annotations

import csv
import json
import math
import time
from pathlib import Path

import numpy as np

from app.outdir import clear_run_files
from app.runner import Outcome, _json_safe
from app.scenario import Expect, Scenario
from app.soccer.match import Match
from app.soccer.player import FOOTPRINT_RADIUS
from planner import Disc


def evaluate_match(sc: Scenario, m: dict) -> tuple[bool, str]:
    """(ok, verdict in words) of a match's metrics against the scenario's success criteria."""
    crit = sc.success
    if m["fell"] and not crit.allow_fall:
        return False, "a robot fell"
    if m["sole_overlaps"]:
        return False, f"robots' soles overlapped in {m['sole_overlaps']} ticks"
    match crit.expect:
        case Expect.GOAL:
            if not m["scored"]:
                return False, f"no goal in {m['sim_time']:.1f} s"
            if m["own_goal"]:  # not put in by the scoring team's robots (match.py, "Goal")
                return False, f"own goal for {m['scoring_team']} at {m['goal_time']:.2f} s"
            return True, f"goal for {m['scoring_team']} at {m['goal_time']:.2f} s"
        case Expect.REACHED:
            if not any(r["role"] == "goto" for r in m["robots"]):
                return False, "expect = 'reached' but no robot has a goal (goal_x, goal_y)"
            if not m["reached"]:
                return False, "not every robot reached its goal"
            return True, "every robot reached its goal"
        case _:
            return False, f"expect = {str(crit.expect)!r} is not a soccer outcome"


def play_match(sc: Scenario, out_dir: Path, progress=None) -> Outcome:  # noqa: ANN001
    """Run the match of ``sc`` headless and write its files into ``out_dir``."""
    t0 = time.perf_counter()
    match = Match(sc)
    rows: list[tuple] = []

    def record(mt: Match) -> None:
        b = mt.arena.ball.position
        row: list = [round(mt.t, 6), float(b[0]), float(b[1])]
        for p in mt.players:
            row += [float(p.pose[0]), float(p.pose[1]), float(p.pose[2]), p.state]
        rows.append(tuple(row))
        if progress is not None and len(rows) % 25 == 0:
            progress(mt.t / sc.time_limit)

    try:
        match.run(record)
    finally:
        match.close()
    metrics = match.metrics_dict(time.perf_counter() - t0)
    ok, verdict = evaluate_match(sc, metrics)
    metrics["success"], metrics["verdict"] = ok, verdict
    out_dir.mkdir(parents=True, exist_ok=True)
    clear_run_files(out_dir)  # an earlier run's, a one-robot run's com_zmp.png included
    with open(out_dir / "trajectory.csv", "w", newline="") as f:
        w = csv.writer(f)
        head = ["t", "ball_x", "ball_y"]
        for p in match.players:
            head += [f"r{p.index}_{k}" for k in ("x", "y", "yaw", "state")]
        w.writerow(head)
        w.writerows(rows)
    (out_dir / "events.log").write_text(
        "".join(f"{e.t:9.3f}  {e.kind:10s} {e.message}\n" for e in match.events)
    )
    _field_figure(out_dir / "field.png", sc, match, rows)
    safe = {k: _json_safe(v) for k, v in metrics.items()}  # last: the folder holds the whole run
    (out_dir / "metrics.json").write_text(json.dumps(safe, indent=2) + "\n")
    if progress is not None:
        progress(1.0)
    return Outcome(sc.name, ok, verdict, metrics, str(out_dir))


#: Line styles of a team's robots' tracks in field.png, in robot order (one colour per team).
TRACK_STYLES = ("-", "--", ":", "-.")


def draw_field(ax, match: Match) -> None:  # noqa: ANN001 - a matplotlib Axes
    """The field lines, the goal posts and the match's ``[[obstacles]]`` (the static bodies it
    plays with: discs and boxes, in grey) on ``ax``."""
    from matplotlib.patches import Circle, Polygon

    for seg in match.field.lines():
        ax.plot(seg[:, 0], seg[:, 1], color="0.75", linewidth=0.8, zorder=0)
    for d in match.field.goal_posts():
        ax.add_patch(Circle((d.x, d.y), d.radius, color="0.3"))
    for i, o in enumerate(match.static_obstacles):
        style = {"color": "0.55", "label": "obstacles" if i == 0 else None}
        if isinstance(o, Disc):
            ax.add_patch(Circle((o.x, o.y), o.radius, **style))
        else:
            ax.add_patch(Polygon(o.corners(), closed=True, **style))


def _field_figure(path: Path, sc: Scenario, match: Match, rows: list[tuple]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    fig, ax = plt.subplots(figsize=(9, 6.5))
    draw_field(ax, match)
    colours = {"blue": "tab:blue", "red": "tab:red"}
    if rows:
        ball = np.array([r[1:3] for r in rows], dtype=float)
        ax.plot(ball[:, 0], ball[:, 1], color="orange", linewidth=2.0, label="ball")
        nth: dict[str, int] = {}  # team-mates share a colour and differ in line style
        for p in match.players:
            k = 3 + 4 * p.index
            track = np.array([r[k : k + 2] for r in rows], dtype=float)
            label = f"robot {p.index} ({p.team.value}, {p.role.value})"
            colour = colours[p.team.value]
            n = nth[p.team.value] = nth.get(p.team.value, -1) + 1
            style = TRACK_STYLES[n % len(TRACK_STYLES)]
            ax.plot(track[:, 0], track[:, 1], style, color=colour, linewidth=0.9, alpha=0.8,
                    label=label)  # fmt: skip
            ax.plot(*track[0], "o", color=colour, markersize=4)  # start
            ax.add_patch(Circle(tuple(track[-1]), FOOTPRINT_RADIUS, fill=False, edgecolor=colour))
    ax.set_aspect("equal", adjustable="box")
    hx, hy = match.field.half_size
    ax.set_xlim(-hx - 0.8, hx + 0.8)
    ax.set_ylim(-hy - 0.5, hy + 0.5)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    goal = match.metrics.goal_time
    what = "own goal" if match.metrics.own_goal else "goal"
    when = f"{what} at {goal:.1f} s" if math.isfinite(goal) else "no goal"
    ax.set_title(f"{sc.name} ({match.mode}): robot tracks and the ball; {when}")
    ax.legend(loc="best", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
