"""The GUI panel of the playground: simulation, planner, gait, requests, status, scenario.

A thin binding: each control's callback reads GUI values, calls a pure function of
``app.ui.handlers`` and hands the resulting command to ``submit`` (the session's queue). Every
callback is guarded: a ``UiInputError`` becomes the message line at the top of the panel, any
other exception is logged with its traceback and shown there too, and the server keeps running.
The message line holds one message, the newest (``handlers.MessageBoard``): a refusal, or the
session's latest event (plan, error, goal reached) or notice.

The camera buttons, the follow checkbox (Simulation folder) and the layer checkboxes (Layers
folder) belong to ``app.ui.viewer``, the typed target and obstacle poses (Target and Obstacles
folders) to ``app.ui.entry``; this panel only places them.

``update(tel)`` refreshes the text panels from a ``Telemetry`` snapshot and brings controls in line
with the session (e.g. after a scenario load) without echoing commands back.
"""

from __future__ import annotations

import functools
import logging
import math
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import viser

from app.commands import (
    Command,
    LoadScenario,
    Pause,
    Play,
    ReplanNow,
    Reset,
    SelectRobot,
    SetBalance,
    StepOnce,
)
from app.errors import InvalidCommand
from app.presets import list_presets, preset_command
from app.telemetry import EventKind, Telemetry
from app.ui import handlers as h
from app.ui.entry import PoseEntry
from app.ui.plots import COLORS as PLOT_COLORS
from app.ui.plots import LABELS as PLOT_LABELS
from app.ui.plots import BalancePlot
from app.ui.push import PushControls
from app.ui.scene import COLOR
from app.ui.settle import SettledCommands
from app.ui.viewer import Viewer
from app.words import count
from planner.limits import DEFAULT_PLANNER
from sim.gait.params import GaitParams
from sim.physics.world import Mode

#: The preset picker's entry for "keep the sliders' gait".
NO_PRESET = "(sliders)"
log = logging.getLogger(__name__)

SPEED_OPTIONS: tuple[str, ...] = ("×0.25", "×0.5", "×1", "×2", "×4", "×8")


def speed_from_label(label: str) -> float:
    """Speed factor of a speed dropdown label such as '×0.5'."""
    if not label.startswith("×"):
        raise h.UiInputError(f"unknown speed {label!r}")
    try:
        return float(label[1:])
    except ValueError as exc:
        raise h.UiInputError(f"unknown speed {label!r}") from exc


def speed_label(factor: float) -> str:
    """The dropdown label closest to ``factor``."""
    return min(SPEED_OPTIONS, key=lambda s: abs(math.log(speed_from_label(s) / max(factor, 1e-6))))


def path_word(tel: Telemetry) -> str:
    """The plan's state in a word: 'reached' once the goal is reached (the session then holds
    no plan) and not left by a fall since, else the planner's path status ('none' without a
    plan: after a plan, a failed one or a fall)."""
    if tel.path_status is None:
        for ev in reversed(tel.events):
            if ev.kind == EventKind.REACHED:
                return "reached"
            if ev.kind in (
                EventKind.PLANNED, EventKind.REPLANNED, EventKind.NO_PATH, EventKind.FELL
            ):  # fmt: skip
                break
    return "none" if tel.path_status is None else tel.path_status


def feet_markdown(tel: Telemetry) -> str:
    """Per-foot contact readout: 'loaded' or 'in the air' and the measured normal force [N];
    in physics before the first tick 'not measured yet' (the world has not stepped: the soles
    start 0.1 mm above the ground and read 0 N while the robot stands)."""
    if tel.mode == Mode.PHYSICS and tel.t == 0.0 and not any(tel.foot_contact):
        return "**feet** not measured yet (Play or Step)"
    parts = []
    for side, on, force in zip(("L", "R"), tel.foot_contact, tel.foot_force, strict=True):
        state = "loaded" if on else "in the air"
        parts.append(f"{side} {state} {float(force):5.1f} N")
    return "**feet** " + " · ".join(parts)


def status_markdown(tel: Telemetry, achieved: float | None = None) -> str:
    """The status panel text: time, mode, playback speed (and the ``achieved`` real-time
    factor when it falls below 90 % of it: the machine cannot keep up), distance to goal, plan
    state, replans, falls, per-foot contact."""
    behind = achieved is not None and achieved < 0.9 * tel.speed_factor
    lines = [
        f"**t** {tel.t:7.2f} s · **{tel.mode}** · {'playing' if tel.playing else 'paused'} "
        f"· ×{tel.speed_factor:g}" + (f" (×{achieved:.1f} achieved)" if behind else ""),
        f"**speed** {tel.speed:.3f} m/s · **to goal** {tel.distance_to_goal:.2f} m",
        f"**path** {path_word(tel)} · **replans** {tel.replans} · **falls** {tel.falls}",
        f"**planner** {tel.planner_name} {tel.planner_time_limit:g} s, clearance "
        f"{tel.clearance:g} m{', auto-replan' if tel.auto_replan else ''}",
        feet_markdown(tel),
    ]
    if tel.score:
        lines.insert(0, f"**score** {tel.score}")
    return "  \n".join(lines)


def plan_stats_markdown(tel: Telemetry) -> str:
    """The planner folder's read-only statistics of the newest plan (app/planning.py); in a
    match, where every robot plans its own paths, those of the shown robot."""
    if tel.robots and tel.plan_stage is None:
        n = len(tel.path)
        pts = tel.path[:, :2].tolist() if n else []
        length = sum(math.dist(a, b) for a, b in zip(pts[:-1], pts[1:], strict=True))
        path = f"current path {length:.2f} m" if n > 1 else "no path now"
        return (
            f"_every robot plans its own paths ({tel.planner_name}, iteration-bounded)_  \n"
            f"**robot {tel.shown_robot}** {count(tel.replans, 'plan')}"
            f" · {path}"
        )
    if tel.plan_stage is None:
        return "_no plan yet_"
    ms = f"{1e3 * tel.plan_time:.0f} ms, first solution {1e3 * tel.plan_first_solution_time:.1f} ms"
    lines = [f"**last plan** ({tel.plan_stage}) {ms} · {tel.plan_states} states"]
    if math.isfinite(tel.plan_length) and math.isfinite(tel.plan_shortest):
        ratio = tel.plan_length / tel.plan_shortest if tel.plan_shortest > 0 else 1.0
        lines.append(
            f"**length** {tel.plan_length:.2f} m · shortest {tel.plan_shortest:.2f} m "
            f"(×{ratio:.3f})"
        )
    elif math.isfinite(tel.plan_length) and math.isnan(tel.plan_shortest):  # on its way
        lines.append(f"**length** {tel.plan_length:.2f} m · shortest: computing…")
    elif math.isfinite(tel.plan_length):  # e.g. a start in an obstacle's margin: no reference
        lines.append(f"**length** {tel.plan_length:.2f} m · shortest: no exact route from here")
    if tel.plan_failure:
        lines.append(f"**failed** {tel.plan_failure}")
    return "  \n".join(lines)


def balance_markdown(tel: Telemetry) -> str:
    """The balance panel: loss-of-balance flag, stability margin, DCM error, ZMP offset."""
    flag = "⚠️ **loss of balance**" if tel.balance_flag else "✅ balanced"
    on = "on" if tel.stabilise else "off"
    if tel.recorded_balance is not None:  # a scrubbed instant: what the recording kept
        margin, sag, lat = tel.recorded_balance
        return "  \n".join(
            [
                f"{flag} · recorded at t {tel.t:.2f} s",
                f"**margin** {mm(margin)} mm · **ZMP offset** sag {mm(sag)} lat {mm(lat)} mm",
                "(DCM error and tilt are not recorded)",
            ]
        )
    b = tel.balance
    if b is None:
        if tel.mode == Mode.PHYSICS:
            return f"no balance estimate yet (Play or Step) · stabiliser {on}"
        return "balance estimate: physics mode only"
    e, d = b.dcm_error, b.zmp_offset
    return "  \n".join(
        [
            f"{flag} · stabiliser {on}",
            f"**margin** {mm(b.margin)} mm · **DCM err** ({mm(e[0])}, {mm(e[1])}) mm",
            f"**ZMP offset** sag {mm(d[0])} lat {mm(d[1])} mm · **tilt** "
            f"{math.degrees(b.tilt):.1f}°",
        ]
    )


def mm(v: float) -> str:
    """``v`` [m] in whole signed millimetres ("+0", never "-0"; "n/a" when not finite)."""
    if not math.isfinite(v):
        return "n/a"
    return f"{round(1e3 * v) + 0:+d}"


NO_ROBOTS = ("robot 0",)


def robot_labels(tel: Telemetry) -> tuple[str, ...]:
    """The robot picker's options: one per robot of a match ("robot 1 · red · approach")."""
    if not tel.robots:
        return NO_ROBOTS
    return tuple(f"robot {r.index} · {r.team} · {r.role}" for r in tel.robots)


def requests_markdown(tel: Telemetry, max_rows: int = 12) -> str:
    """The requests panel: current request, queue, decomposition and its estimated time."""
    reqs = tel.plan_requests
    if not reqs:
        return "_no plan_"
    cur = tel.current_request_index
    rows = []
    start = max(0, min(cur, len(reqs) - max_rows)) if cur >= 0 else 0
    for i in range(start, min(len(reqs), start + max_rows)):
        mark = "▶ **" if i == cur else ""
        end = "**" if i == cur else ""
        rows.append(f"{i + 1}. {mark}`{reqs[i]}`{end}")
    more = len(reqs) - (start + len(rows))
    if more > 0:
        rows.append(f"… {more} more")
    current = reqs[cur] if 0 <= cur < len(reqs) else "—"
    queued = len(reqs) - cur - 1 if cur >= 0 else len(reqs)
    head = (
        f"**current** `{current}`  \n**queued** {queued} · **plan** {count(len(reqs), 'request')}, "
        f"est. {tel.plan_estimated_time:.1f} s"
    )
    return head + "\n\n" + "\n".join(rows)


def _swatch(rgb: tuple[int, int, int] | str, label: str) -> str:
    color = rgb if isinstance(rgb, str) else "#{:02x}{:02x}{:02x}".format(*rgb)
    return f"<span style='color:{color}'>■</span> {label}"


def legend_markdown() -> str:
    """Legend of the scene's markers, lines and footprints, in the colours the scene uses."""
    items = [_swatch(PLOT_COLORS[k], PLOT_LABELS[k]) for k in PLOT_COLORS]
    items += [
        _swatch(COLOR["left_done"], "left foot"),
        _swatch(COLOR["left_plan"], "left planned"),
        _swatch(COLOR["right_done"], "right foot"),
        _swatch(COLOR["right_plan"], "right planned"),
        _swatch(COLOR["support"], "support polygon"),
        _swatch(COLOR["path"], "planned path"),
        _swatch(COLOR["next_waypoint"], "current request"),
        _swatch(COLOR["target"], "target"),
        _swatch(COLOR["contact_loaded"], "sole loaded"),
        _swatch(COLOR["inflated"], "inflated obstacle"),
    ]
    return " · ".join(items)


class PlaygroundGui:
    """All GUI controls; callbacks submit commands built by ``app.ui.handlers``."""

    def __init__(
        self,
        server: viser.ViserServer,
        *,
        submit: Callable[[Command], None],
        snapshot: Callable[[], Telemetry],
        bounds: Callable[[], h.Bounds],
        gait_base: Callable[[], GaitParams],
        scenarios: Sequence[str],
        scenario: str,
        selected_obstacle: Callable[[], int | None] = lambda: None,
    ) -> None:
        self.server = server
        self._submit = submit
        self._snapshot = snapshot
        self._bounds = bounds
        self._gait_base = gait_base
        self._selected_obstacle = selected_obstacle
        self.ui_message = ""
        self.board = h.MessageBoard()
        self._sync = threading.local()
        self._last_status = ""
        self._last_requests = ""
        self._seen: dict[str, Any] = {}
        self._preset_seen: tuple[GaitParams | None, str] = (None, NO_PRESET)
        self._rate = h.RateMeter()
        #: commands waiting for their controls to settle (app/ui/settle.py)
        self.settling = SettledCommands(
            self.guarded, self._set_quietly, lambda: getattr(self._sync, "active", False)
        )
        tel = snapshot()
        gui = server.gui
        self.viewer = Viewer.of(server)

        self.message_md = gui.add_markdown(self.board.observe(tel.events, tel.notice))
        with gui.add_folder("Simulation"):
            self.play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
            self.pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
            self.step = gui.add_button("Step")
            self.reset = gui.add_button("Reset")
            self.speed = gui.add_dropdown(
                "Speed", SPEED_OPTIONS, initial_value=speed_label(tel.speed_factor)
            )
            self.mode = gui.add_dropdown("Mode", h.MODES, initial_value=tel.mode)
            # a soccer match: whose telemetry, plots and requests the panels show
            labels = robot_labels(tel)
            self.robot = gui.add_dropdown("Robot", labels, initial_value=labels[0])
            self.robot.disabled = not tel.robots
            self.viewer.add_camera_controls(gui)
        with gui.add_folder("Scenario"):
            names = tuple(scenarios) or (scenario,)
            self.scenario = gui.add_dropdown(
                "Scenario", names, initial_value=scenario if scenario in names else names[0]
            )
        with gui.add_folder("Planner"):
            self.planner = gui.add_dropdown(
                "Algorithm",
                h.PLANNERS,
                initial_value=tel.planner_name
                if tel.planner_name in h.PLANNERS
                else DEFAULT_PLANNER,
            )
            label, lo, hi, st = h.PLANNER_SLIDERS["time_limit"]
            self.time_limit = _slider(gui, label, lo, hi, st, tel.planner_time_limit)
            label, lo, hi, st = h.PLANNER_SLIDERS["clearance"]
            self.clearance = _slider(gui, label, lo, hi, st, tel.clearance)
            self.auto_replan = gui.add_checkbox(
                "Auto-replan",
                tel.auto_replan,
                hint="plan again on every change of the target or the obstacles (a drag too)",
            )
            self.replan = gui.add_button("Replan now")
            self.plan_stats_md = gui.add_markdown(plan_stats_markdown(tel))
        self.entry = PoseEntry(snapshot, bounds, selected_obstacle, self.guarded)
        with gui.add_folder("Target", expand_by_default=False):
            self.entry.add_target_controls(gui)
        with gui.add_folder("Obstacles"):
            self.add_obstacle = gui.add_button("Add obstacle")
            self.remove_obstacle = gui.add_button("Remove selected/last")
            self.entry.add_obstacle_controls(gui)
        with gui.add_folder("Gait", expand_by_default=False):
            self.gait: dict[str, viser.GuiSliderHandle] = {}
            values = h.gait_slider_values(gait_base())
            for label, (_n, lo, hi, st, _s) in h.GAIT_SLIDERS.items():
                self.gait[label] = _slider(gui, label, lo, hi, st, values[label])
            # static/gaits/*.toml; choosing one sets the whole gait (sliders follow)
            self.preset = gui.add_dropdown(
                "Preset", (NO_PRESET, *list_presets()), initial_value=NO_PRESET
            )
        with gui.add_folder("Balance", expand_by_default=False):
            self.balance_md = gui.add_markdown(balance_markdown(tel))
            self.balance_plot = BalancePlot(server)
            self.stabilise = gui.add_checkbox(
                "Stabiliser",
                tel.stabilise,
                hint="balance feedback in physics; in kinematic mode kept for the next switch",
            )
            self.push = PushControls(gui)
        with gui.add_folder("Requests"):
            self.requests_md = gui.add_markdown(requests_markdown(tel))
        with gui.add_folder("Status"):
            self.status_md = gui.add_markdown(status_markdown(tel))
            self.legend_md = gui.add_markdown(legend_markdown())
        with gui.add_folder("Layers", expand_by_default=False):
            self.layer_boxes = self.viewer.add_layer_controls(gui)
            # a soccer match: one checkbox per robot, made when its robots are known
            self.footprint_folder = gui.add_folder("Robots' footprints")
        self.footprint_boxes: dict[int, viser.GuiCheckboxHandle] = {}
        self._footprint_key: tuple = ()
        self._sync_footprint_boxes(tel)
        self._refusing: tuple[bool, bool] | None = None
        self._sync_refused_controls(tel)
        self._bind()

    def match_refused_controls(self) -> list[Any]:
        """The controls a soccer match refuses (app/soccer/live.py: every robot plans its own
        paths to its own goal): the planner, the target, adding and removing obstacles (the
        selected obstacle's inputs stay: the ball is obstacle 0), the push."""
        return [
            self.planner, self.time_limit, self.clearance, self.auto_replan, self.replan,
            *self.entry.target.values(), self.entry.apply_target,
            self.add_obstacle, self.remove_obstacle, *self.physics_only_controls(),
        ]  # fmt: skip

    def physics_only_controls(self) -> list[Any]:
        """The controls kinematic mode refuses (a push needs physics): the push's."""
        return self.push.controls

    def _sync_refused_controls(self, tel: Telemetry) -> None:
        """Grey out what the session would refuse, so a click there is not a refusal in the
        message line: in a match what a match refuses, in kinematic mode the push (the
        session's own checks stay)."""
        key = (bool(tel.robots), tel.mode == Mode.PHYSICS)
        if key == self._refusing:
            return
        self._refusing = key
        in_match, physics = key
        for handle in self.match_refused_controls():
            handle.disabled = in_match
        for handle in self.physics_only_controls():
            handle.disabled = in_match or not physics

    # ----------------------------------------------------------------- guard and submit
    def show_message(self, text: str) -> None:
        """Show ``text`` (a refused action, an internal error) in the message line at once; it
        replaces whatever the line showed."""
        self.ui_message = text
        self.message_md.content = self.board.refuse(text)

    def _accepted_action(self) -> None:
        """A user action went through: a refusal on the message line is no longer true."""
        self.ui_message = ""
        self.board.accepted()
        if self.message_md.content != self.board.text:
            self.message_md.content = self.board.text

    def guarded(self, fn: Callable[..., Command | None]) -> Callable[[Any], None]:
        """Wrap a callback: its returned command is submitted, errors become messages."""

        @functools.wraps(fn)
        def run(event: Any = None) -> None:
            if getattr(self._sync, "active", False):
                return
            try:
                cmd = fn(event)
                if cmd is not None:
                    self._submit(cmd)
                    self._accepted_action()
            except h.UiInputError as exc:
                self.show_message(str(exc))
                # the refused value stays in its control: the next sync shows the session's
                self._seen.clear()
            except Exception as exc:  # noqa: BLE001 - the server must survive any user action
                log.exception("UI callback %s failed", fn.__name__)
                self.show_message(f"internal error in {fn.__name__}: {exc}")

        return run

    # ----------------------------------------------------------------- bindings
    def gait_values(self) -> dict[str, float]:
        """Current GUI values of the gait sliders (GUI units)."""
        return {label: float(s.value) for label, s in self.gait.items()}

    def _bind(self) -> None:
        g = self.guarded
        self.play.on_click(g(lambda _e: Play()))
        self.pause.on_click(g(lambda _e: Pause()))
        self.step.on_click(g(lambda _e: StepOnce()))
        self.reset.on_click(g(lambda _e: Reset()))
        self.speed.on_update(g(lambda _e: h.speed_command(speed_from_label(self.speed.value))))
        self.mode.on_update(g(lambda _e: h.mode_command(self.mode.value)))
        self.scenario.on_update(g(lambda _e: LoadScenario(name=self.scenario.value)))
        self.robot.on_update(
            g(lambda _e: SelectRobot(robot_labels(self._snapshot()).index(self.robot.value)))
        )
        self.planner.on_update(g(lambda _e: h.planner_command(name=self.planner.value)))
        settled = self.settling.callback
        self.time_limit.on_update(
            settled(
                "time_limit", lambda: h.planner_command(time_limit=float(self.time_limit.value))
            )
        )
        self.clearance.on_update(
            settled("clearance", lambda: h.planner_command(clearance=float(self.clearance.value)))
        )
        self.auto_replan.on_update(
            g(lambda _e: h.planner_command(auto_replan=bool(self.auto_replan.value)))
        )
        self.replan.on_click(g(lambda _e: ReplanNow()))
        self.stabilise.on_update(g(lambda _e: SetBalance(bool(self.stabilise.value))))
        self.push.bind(g, settled, lambda: float(self._snapshot().pose[2]), self._accepted_action)
        self.add_obstacle.on_click(g(self._add_obstacle))
        self.remove_obstacle.on_click(g(self._remove_obstacle))
        for slider in self.gait.values():  # one command for all gait sliders, once they settle
            slider.on_update(
                settled("gait", lambda: h.gait_command(self._gait_base(), self.gait_values()))
            )
        self.preset.on_update(g(self._preset))
        for slider in (self.time_limit, self.clearance, *self.gait.values()):
            slider.on_update(self.settling.box_sent)

    def flush(self, now: float) -> None:
        """Submit the commands whose controls settled by ``now`` [s, monotonic] (the server
        calls it every frame; ``math.inf`` submits every waiting one): ``SettledCommands``."""
        self.settling.flush(now)

    def _preset_of(self, gait: GaitParams) -> str:
        """The name of the preset whose gait ``gait`` is (NO_PRESET if none)."""
        if self._preset_seen[0] != gait:
            name = next(
                (n for n in self.preset.options if n != NO_PRESET and _preset_gait(n) == gait),
                NO_PRESET,
            )
            self._preset_seen = (gait, name)
        return self._preset_seen[1]

    def _preset(self, _event: Any) -> Command | None:
        if self.preset.value == NO_PRESET:
            return None
        try:
            return preset_command(self.preset.value)
        except InvalidCommand as e:
            raise h.UiInputError(str(e)) from None

    def _add_obstacle(self, _event: Any) -> Command:
        tel = self._snapshot()
        return h.add_obstacle_command(tel.pose, tel.target, tel.obstacles, self._bounds())

    def _remove_obstacle(self, _event: Any) -> Command:
        tel = self._snapshot()
        return h.remove_obstacle_command(self._selected_obstacle(), len(tel.obstacles))

    def _sync_footprint_boxes(self, tel: Telemetry) -> None:
        """One checkbox per robot of the match ("robot 2 · red"), re-made (all ticked) when another
        match is loaded; ticking one shows that robot's footprints (executed, and planned
        for the shown robot) in every tab."""
        robots = tuple((r.index, r.team) for r in tel.robots)
        key = (tel.scenario, robots) if robots else ()
        if key == self._footprint_key:
            return
        self._footprint_key = key
        for box in self.footprint_boxes.values():
            box.remove()
        self.footprint_boxes = {}
        self.viewer.hidden_footprints = frozenset()
        n = len(robots)
        with self.footprint_folder:
            for index, team in robots:
                box = self.server.gui.add_checkbox(h.footprint_label(index, team), True)
                box.on_update(
                    self.guarded(
                        lambda _e, i=index, b=box: self.viewer.show_footprints(i, b.value, n)
                    )
                )
                self.footprint_boxes[index] = box
        self.footprint_folder.visible = bool(key)

    # ----------------------------------------------------------------- refresh
    def _set_quietly(self, handle: Any, value: Any) -> None:
        if handle.value == value:
            return
        self._sync.active = True
        try:
            handle.value = value
        finally:
            self._sync.active = False

    def _widen(self, handle: viser.GuiSliderHandle, lo: float, hi: float, value: float) -> float:
        """Stretch ``handle`` from its extent [lo, hi] to the session's ``value`` (back to
        [lo, hi] once ``value`` is inside); returns the value the slider shows."""
        low, high = _extent(lo, hi, value)
        if (handle.min, handle.max) != (low, high):
            self._sync.active = True
            try:
                handle.min, handle.max = low, high
            finally:
                self._sync.active = False
        return _clip(value, low, high)

    def sync_controls(self, tel: Telemetry, gait: GaitParams | None = None) -> None:
        """Bring the controls in line with the session without submitting anything.

        A control is set only when the session's value changed since the last sync, so a value
        the user just chose is not reverted while its command waits on the session's queue.
        """
        wanted: dict[str, tuple[Any, Any]] = {
            "mode": (self.mode, tel.mode),
            "speed": (self.speed, speed_label(tel.speed_factor)),
            "time_limit": (self.time_limit, tel.planner_time_limit),
            "clearance": (self.clearance, tel.clearance),
            "auto_replan": (self.auto_replan, bool(tel.auto_replan)),
            "stabilise": (self.stabilise, bool(tel.stabilise)),
        }
        if tel.planner_name in h.PLANNERS:
            wanted["planner"] = (self.planner, tel.planner_name)
        if tel.scenario in self.scenario.options:
            wanted["scenario"] = (self.scenario, tel.scenario)
        self._sync_footprint_boxes(tel)
        self._sync_refused_controls(tel)
        labels = robot_labels(tel)
        if tuple(self.robot.options) != labels:
            self._sync.active = True
            try:
                self.robot.options = labels
                self.robot.disabled = not tel.robots
            finally:
                self._sync.active = False
        if tel.robots and 0 <= tel.shown_robot < len(labels):
            wanted["robot"] = (self.robot, labels[tel.shown_robot])
        if gait is not None:
            for label, v in h.gait_slider_values(gait).items():
                wanted[label] = (self.gait[label], v)
            # the preset the gait is, or "(sliders)" once a slider moved it off every preset
            wanted["preset"] = (self.preset, self._preset_of(gait))
        extents = {k: v[1:3] for k, v in h.PLANNER_SLIDERS.items()}
        extents.update({k: v[1:3] for k, v in h.GAIT_SLIDERS.items()})
        for key, (handle, value) in wanted.items():
            # a refused gait change leaves the session's gait as it was: snap the sliders back
            seen = (value, tel.gait_refusals) if key in h.GAIT_SLIDERS else value
            if self._seen.get(key) != seen:
                if key in extents:  # a slider shows the session's value, beyond its extent too
                    value = self._widen(handle, *extents[key], value)
                self._set_quietly(handle, value)
                self._seen[key] = seen

    def update(self, tel: Telemetry) -> None:
        """Refresh the text panels (content is sent only when it changed)."""
        message = self.board.observe(tel.events, tel.notice)
        if message != self.message_md.content:
            self.message_md.content = message
        achieved = self._rate.add(time.monotonic(), tel.t, tel.playing)
        status = status_markdown(tel, achieved)
        if status != self._last_status:
            self.status_md.content = status
            self._last_status = status
        stats = plan_stats_markdown(tel)
        if stats != self.plan_stats_md.content:
            self.plan_stats_md.content = stats
        bal = balance_markdown(tel)
        if bal != self.balance_md.content:
            self.balance_md.content = bal
        reqs = requests_markdown(tel)
        if reqs != self._last_requests:
            self.requests_md.content = reqs
            self._last_requests = reqs
        self.entry.update(tel)


def _slider(
    gui: viser.GuiApi, label: str, lo: float, hi: float, step: float, v: float
) -> viser.GuiSliderHandle:
    """A slider over [lo, hi], stretched to show the session's value ``v`` (``_extent``)."""
    low, high = _extent(lo, hi, v)
    return gui.add_slider(label, low, high, step, _clip(v, low, high))


@functools.lru_cache(maxsize=64)
def _preset_gait(name: str) -> GaitParams | None:
    """The gait of preset ``name`` (None if it no longer loads)."""
    try:
        return preset_command(name).params
    except InvalidCommand:
        return None


def _extent(lo: float, hi: float, v: float) -> tuple[float, float]:
    """A slider's [lo, hi] stretched to hold the session's value ``v`` (when it is finite)."""
    if not math.isfinite(v):
        return lo, hi
    return min(lo, v), max(hi, v)


def _clip(v: float, lo: float, hi: float) -> float:
    if not math.isfinite(v):
        return lo
    return min(max(v, lo), hi)
