"""Immutable telemetry snapshots: everything a user face may read about the running session.

``Telemetry`` is the snapshot of one instant. ``TelemetryRecorder`` keeps the last
``RECORD_SECONDS`` of per-tick samples (plotted signals, per-foot contact and force, robot state)
in a fixed-size ring buffer, for the browser's pause-and-scrub timeline and its CSV export; a
reader gets an immutable ``Recording`` copy of it.
"""

from __future__ import annotations

import io
import math
import threading
from dataclasses import dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

from app.errors import InvalidArgument
from app.scenario import ObstacleSpec
from planner.field import FieldKind
from planner.limits import DEFAULT_ROBOT_RADIUS
from planner.ompl_planner import PathStatus
from sim.balance.estimate import BalanceState
from sim.gait.params import GaitParams
from sim.gait.types import Footstep, GaitSample
from sim.physics.world import Mode
from sim.sides import SIDES

if TYPE_CHECKING:
    from app.planning import PlanStage
    from sim.physics.world import Measurement


class EventKind(StrEnum):
    """What a logged event says: a plan (first or again), a goal passed, a fall, no path, an
    error, a note, a loss-of-balance flag, a reflex step, a goal scored (soccer)."""

    PLANNED = "planned"
    REPLANNED = "replanned"
    REACHED = "reached"
    FELL = "fell"
    NO_PATH = "no_path"
    ERROR = "error"
    INFO = "info"
    BALANCE = "balance"
    REFLEX = "reflex"
    GOAL = "goal"


@dataclass(frozen=True)
class Event:
    """At simulation time ``t`` [s] an event of ``kind`` with its ``message``."""

    t: float
    kind: EventKind
    message: str


@dataclass(frozen=True)
class RobotView:
    """One robot of a soccer match as drawn: index, team, role, behaviour state, measured pose
    (x, y, yaw), torso position (3,) and orientation (4,), joint angles (JOINT_NAMES order), and
    its latest executed footholds."""

    index: int
    team: str
    role: str
    state: str
    pose: np.ndarray
    base_position: np.ndarray
    base_wxyz: np.ndarray
    joint_angles: np.ndarray
    footsteps: tuple[Footstep, ...] = ()


@dataclass(frozen=True)
class Telemetry:
    """One snapshot. Arrays are read-only copies; times in s, lengths in m, angles in rad.

    ``history`` holds the last few seconds for plots: columns
    t, com_x, com_y, zmp_des_x, zmp_des_y, zmp_lip_x, zmp_lip_y, cop_x, cop_y (NaN when no contact).
    """

    t: float
    mode: Mode
    playing: bool
    speed_factor: float
    scenario: str
    field_kind: FieldKind
    pose: np.ndarray  # (3,) measured x, y, yaw
    base_position: np.ndarray  # (3,) torso link origin, field frame
    base_wxyz: np.ndarray  # (4,) torso orientation quaternion
    joint_names: tuple[str, ...]
    joint_angles: np.ndarray  # (len(joint_names),) rad
    gait: GaitSample | None
    com_measured: np.ndarray  # (3,)
    cop: np.ndarray  # (2,) total measured centre of pressure, NaN if airborne
    support_polygon: np.ndarray  # (K, 2) convex hull of loaded soles
    target: np.ndarray  # (3,) x, y, yaw
    obstacles: tuple[ObstacleSpec, ...]
    path: np.ndarray  # (N, 3) planned waypoints, field frame
    path_status: PathStatus | None  # None: no plan (none yet, or the goal is reached)
    plan_requests: tuple[str, ...]  # repr of each request of the current plan
    plan_estimated_time: float
    current_request_index: int  # index into plan_requests, -1 if none
    footsteps_executed: tuple[Footstep, ...]
    footsteps_planned: tuple[Footstep, ...]
    com_trail: np.ndarray  # (M, 3)
    history: np.ndarray  # (H, 9), see class docstring
    events: tuple[Event, ...]  # most recent last, bounded
    speed: float  # m/s, smoothed
    distance_to_goal: float
    replans: int
    falls: int
    last_error: str
    notice: str  # e.g. "gait change takes effect at the next walk start"
    planner_name: str
    planner_time_limit: float
    clearance: float
    auto_replan: bool
    #: (2, 3) poses (x, y, yaw) before and after the request being executed, field frame, as
    #: the plan expects them; (0, 3) when no request is running.
    current_request_span: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    #: The gait parameters in force (a change made while walking shows here at the next start).
    gait_params: GaitParams | None = None
    #: A gait chosen while walking, in force from the next walk start (None: none waiting).
    gait_pending: GaitParams | None = None
    #: Statistics of the newest plan handed back (app/planning.py ``PlanStats``): the
    #: ``PlanStage`` (None before any plan), tour length and the exact shortest route [m],
    #: planning and first-solution time [s], planner-data states, why it failed ('' if not).
    plan_stage: PlanStage | None = None
    plan_length: float = float("nan")
    plan_shortest: float = float("nan")
    plan_time: float = float("nan")
    plan_first_solution_time: float = float("nan")
    plan_states: int = 0
    plan_failure: str = ""
    #: Gait changes refused so far (the GUI snaps its sliders back to ``gait_params`` on each).
    gait_refusals: int = 0
    #: Targets the planner refused so far (the GUI's target inputs return to ``target`` on
    #: each, even when no snapshot showed the refused one).
    target_refusals: int = 0
    #: Per foot (left, right): measured normal force [N], loaded flag, centre of pressure
    #: (x, y) [m] (NaN when unloaded), and the measured sole (x, y, z, yaw) [m, rad].
    foot_force: np.ndarray = field(default_factory=lambda: np.zeros(2))
    foot_contact: tuple[bool, bool] = (False, False)
    foot_cop: np.ndarray = field(default_factory=lambda: np.full((2, 2), np.nan))
    feet: np.ndarray = field(default_factory=lambda: np.zeros((2, 4)))
    #: Robot disc radius [m] the planner grows obstacles by (with ``clearance``).
    robot_radius: float = DEFAULT_ROBOT_RADIUS
    #: The balance estimate of the last tick (physics mode; None in kinematic mode), the
    #: loss-of-balance flag and whether the stabiliser is on (sim.balance).
    balance: BalanceState | None = None
    balance_flag: bool = False
    #: A scrubbed instant's recorded balance (margin, sagittal and lateral ZMP offset [m]; the
    #: recording keeps no DCM error or tilt); None for the live state.
    recorded_balance: tuple[float, float, float] | None = None
    stabilise: bool = True
    #: A soccer match (app/soccer/live.py): every robot, the one the rest of the snapshot shows,
    #: and the score line; empty for a one-robot session.
    robots: tuple[RobotView, ...] = ()
    shown_robot: int = -1
    score: str = ""


# ---------------------------------------------------------------------------- the recorder

#: Seconds of per-tick telemetry the recorder keeps (scrub timeline, CSV export).
RECORD_SECONDS = 60.0

#: Columns of ``Telemetry.history``; they are also the first columns of every recorded row.
HISTORY_COLUMNS: tuple[str, ...] = (
    "t",
    "com_x",
    "com_y",
    "zmp_des_x",
    "zmp_des_y",
    "zmp_lip_x",
    "zmp_lip_y",
    "cop_x",
    "cop_y",
)

#: Every scalar the recorder keeps per tick, in row order: name -> unit (CSV header
#: ``name [unit]``). ``com_*`` is the LIP COM of the gait sample, ``com_meas_*`` the measured
#: whole-body COM; ``pose_*`` the measured torso point on the ground; ``base_*`` the torso
#: link frame (position, quaternion w x y z); ``foot_*`` the measured soles (z = sole height).
#: ``balance_*``/``zmp_off_*`` are the balance estimate (``sim.balance.estimate.BalanceState``:
#: stability margin, ZMP offset from the plan in the support frame) and the loss-of-balance flag,
#: NaN (flag 0) without an estimate (kinematic mode); ``sole_<side>_x<i>``/``_y<i>`` the four
#: ground corners of each measured sole (``Measurement.sole_corners``: from the foot's full pose,
#: so a tilted sole's lie beside the flat sole under its ankle). The joint angles follow as
#: ``q_<joint>`` [rad].
RECORD_UNITS: dict[str, str] = {
    "t": "s",
    "com_x": "m",
    "com_y": "m",
    "zmp_des_x": "m",
    "zmp_des_y": "m",
    "zmp_lip_x": "m",
    "zmp_lip_y": "m",
    "cop_x": "m",
    "cop_y": "m",
    "force_left": "N",
    "force_right": "N",
    "contact_left": "0/1",
    "contact_right": "0/1",
    "cop_left_x": "m",
    "cop_left_y": "m",
    "cop_right_x": "m",
    "cop_right_y": "m",
    "com_meas_x": "m",
    "com_meas_y": "m",
    "com_meas_z": "m",
    "pose_x": "m",
    "pose_y": "m",
    "pose_yaw": "rad",
    "base_x": "m",
    "base_y": "m",
    "base_z": "m",
    "base_qw": "1",
    "base_qx": "1",
    "base_qy": "1",
    "base_qz": "1",
    "foot_left_x": "m",
    "foot_left_y": "m",
    "foot_left_z": "m",
    "foot_left_yaw": "rad",
    "foot_right_x": "m",
    "foot_right_y": "m",
    "foot_right_z": "m",
    "foot_right_yaw": "rad",
    "balance_margin": "m",
    "zmp_off_sag": "m",
    "zmp_off_lat": "m",
    "balance_flag": "0/1",
    **{f"sole_{s}_{a}{i}": "m" for s in SIDES for i in range(4) for a in ("x", "y")},
}


def measured_fields(m: Measurement) -> dict:
    """The ``Telemetry`` fields read off one world measurement ``m``, as copies: torso frame,
    joints, measured COM, total COP, support polygon and the per-foot force, contact, COP and
    sole pose. The one-robot session and a soccer match's shown robot both use it."""
    return {
        "base_position": np.array(m.base_position, dtype=float),
        "base_wxyz": np.array(m.base_wxyz, dtype=float),
        "joint_names": tuple(m.joint_names),
        "joint_angles": np.array(m.joint_angles, dtype=float),
        "com_measured": np.array(m.com, dtype=float),
        "cop": np.asarray(m.cop, dtype=float)[:2].copy(),
        "support_polygon": np.array(m.support_polygon, dtype=float).reshape(-1, 2),
        "foot_force": np.array([m.force_left, m.force_right], dtype=float),
        "foot_contact": (bool(m.contact_left), bool(m.contact_right)),
        "foot_cop": np.array([m.cop_left[:2], m.cop_right[:2]], dtype=float),
        "feet": np.array(m.feet, dtype=float),
    }


def _col(name: str) -> int:
    return tuple(RECORD_UNITS).index(name)


@dataclass(frozen=True)
class Instant:
    """The recorded state at one tick (field frame, SI units): what the scrub timeline shows."""

    t: float
    com_lip: np.ndarray  # (2,)
    zmp_desired: np.ndarray  # (2,)
    zmp_lip: np.ndarray  # (2,)
    cop: np.ndarray  # (2,) NaN when airborne
    foot_force: np.ndarray  # (2,) [N]
    foot_contact: tuple[bool, bool]
    foot_cop: np.ndarray  # (2, 2)
    com_measured: np.ndarray  # (3,)
    pose: np.ndarray  # (3,)
    base_position: np.ndarray  # (3,)
    base_wxyz: np.ndarray  # (4,)
    feet: np.ndarray  # (2, 4)
    sole_corners: np.ndarray  # (2, 4, 2)
    joint_names: tuple[str, ...]
    joint_angles: np.ndarray
    balance: np.ndarray  # (3,) margin, ZMP offset sagittal, lateral [m]; NaN without estimate
    balance_flag: bool

    def __repr__(self) -> str:
        x, y, yaw = self.pose
        return (
            f"Instant(t={self.t:.3f} pose=({x:+.3f},{y:+.3f},{math.degrees(yaw):+.1f}deg) "
            f"F=({self.foot_force[0]:.1f},{self.foot_force[1]:.1f})N)"
        )


@dataclass(frozen=True)
class Recording:
    """An immutable copy of recorded rows, oldest first: ``data`` (N, len(columns)), read-only.

    ``columns`` are the names of ``RECORD_UNITS`` followed by ``q_<joint>``; ``units`` theirs.
    """

    columns: tuple[str, ...]
    units: tuple[str, ...]
    data: np.ndarray

    def __len__(self) -> int:
        return int(self.data.shape[0])

    def column(self, name: str) -> np.ndarray:
        """The column ``name`` (N,)."""
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise InvalidArgument(f"no recorded column {name!r}") from None

    @property
    def times(self) -> np.ndarray:
        return self.data[:, 0]

    @property
    def span(self) -> float:
        """Time [s] from the oldest to the newest row (0 with fewer than two)."""
        return float(self.data[-1, 0] - self.data[0, 0]) if len(self) >= 2 else 0.0

    @property
    def history(self) -> np.ndarray:
        """The rows in ``Telemetry.history``'s columns (N, len(HISTORY_COLUMNS))."""
        return self.data[:, : len(HISTORY_COLUMNS)]

    def index_at(self, t: float) -> int:
        """Index of the row nearest to time ``t`` [s] (the recording must not be empty)."""
        if len(self) == 0:
            raise InvalidArgument("the recording is empty")
        return int(np.argmin(np.abs(self.times - t)))

    def instant(self, i: int) -> Instant:
        """Row ``i`` as an ``Instant``."""
        r = self.data[i]

        def v(name: str, n: int) -> np.ndarray:
            k = _col(name)
            return np.array(r[k : k + n], dtype=float)

        nq = len(self.columns) - len(RECORD_UNITS)
        return Instant(
            t=float(r[0]),
            com_lip=v("com_x", 2),
            zmp_desired=v("zmp_des_x", 2),
            zmp_lip=v("zmp_lip_x", 2),
            cop=v("cop_x", 2),
            foot_force=v("force_left", 2),
            foot_contact=(bool(r[_col("contact_left")]), bool(r[_col("contact_right")])),
            foot_cop=v("cop_left_x", 4).reshape(2, 2),
            com_measured=v("com_meas_x", 3),
            pose=v("pose_x", 3),
            base_position=v("base_x", 3),
            base_wxyz=v("base_qw", 4),
            feet=v("foot_left_x", 8).reshape(2, 4),
            sole_corners=v("sole_left_x0", 16).reshape(2, 4, 2),
            joint_names=tuple(c[2:] for c in self.columns[len(RECORD_UNITS) :]),
            joint_angles=np.array(r[len(RECORD_UNITS) : len(RECORD_UNITS) + nq], dtype=float),
            balance=v("balance_margin", 3),
            balance_flag=bool(r[_col("balance_flag")]),
        )

    def to_csv(self) -> str:
        """The rows as CSV text: a header ``name [unit]`` per column, one line per tick;
        booleans as 0/1, missing values (a COP in the air) as ``nan``."""
        out = io.StringIO()
        out.write(",".join(f"{c} [{u}]" for c, u in zip(self.columns, self.units, strict=True)))
        out.write("\n")
        if len(self):
            np.savetxt(out, self.data, fmt="%.9g", delimiter=",")
        return out.getvalue()


class TelemetryRecorder:
    """Fixed-size ring buffer of one row per session tick over the last ``seconds`` [s].

    The capacity is ``ceil(seconds / sample_time) + 1`` rows, allocated once: memory does not grow
    however long the session runs (the oldest row is overwritten). ``append`` runs on the session
    thread, ``recording`` on any other; a lock keeps a reader from seeing a half-written row.
    """

    def __init__(
        self, sample_time: float, joint_names: tuple[str, ...], seconds: float = RECORD_SECONDS
    ) -> None:
        if not (math.isfinite(sample_time) and 1e-4 <= sample_time <= 1.0):
            raise InvalidArgument(f"sample_time must lie in [1e-4, 1] s, got {sample_time!r}")
        if not (math.isfinite(seconds) and 0.0 < seconds <= 3600.0):
            raise InvalidArgument(f"seconds must lie in (0, 3600] s, got {seconds!r}")
        self.sample_time = float(sample_time)
        self.seconds = float(seconds)
        self.joint_names = tuple(joint_names)
        self.columns = (*RECORD_UNITS, *(f"q_{n}" for n in self.joint_names))
        self.units = (*RECORD_UNITS.values(), *("rad",) * len(self.joint_names))
        self.capacity = int(math.ceil(self.seconds / self.sample_time - 1e-9)) + 1
        self._data = np.full((self.capacity, len(self.columns)), np.nan)
        self._written = 0
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return min(self._written, self.capacity)

    def append(
        self,
        t: float,
        sample: GaitSample,
        m: Measurement,
        pose: np.ndarray,
        *,
        balance: BalanceState | None = None,
        flag: bool = False,
    ) -> None:
        """Record tick time ``t`` [s]: the gait ``sample``, the world's measurement ``m``, the
        measured ``pose`` (x, y, yaw) and the balance estimate and flag (if any)."""
        q = np.asarray(m.joint_angles, dtype=float).reshape(-1)
        if q.shape[0] != len(self.joint_names):
            raise InvalidArgument(
                f"{q.shape[0]} joint angles for {len(self.joint_names)} recorded joints"
            )
        feet = np.asarray(m.feet, dtype=float)
        row = (
            t,
            *sample.com[:2],
            *sample.zmp_desired[:2],
            *sample.zmp_lip[:2],
            *np.asarray(m.cop, dtype=float)[:2],
            m.force_left,
            m.force_right,
            float(m.contact_left),
            float(m.contact_right),
            *np.asarray(m.cop_left, dtype=float)[:2],
            *np.asarray(m.cop_right, dtype=float)[:2],
            *np.asarray(m.com, dtype=float)[:3],
            *np.asarray(pose, dtype=float)[:3],
            *np.asarray(m.base_position, dtype=float)[:3],
            *np.asarray(m.base_wxyz, dtype=float)[:4],
            *feet[0, :4],
            *feet[1, :4],
            *(
                (balance.margin, *balance.zmp_offset[:2])
                if balance is not None
                else (math.nan, math.nan, math.nan)
            ),
            float(bool(flag)),
            *np.asarray(m.sole_corners, dtype=float).reshape(16),
        )
        with self._lock:
            i = self._written % self.capacity
            self._data[i, : len(RECORD_UNITS)] = row
            self._data[i, len(RECORD_UNITS) :] = q
            self._written += 1

    @property
    def written(self) -> int:
        """Rows appended since construction (a reader can tell whether anything changed)."""
        return self._written

    def _rows(self, seconds: float | None, t_end: float | None) -> np.ndarray:
        """Buffer indices, oldest first, of the rows within ``seconds`` [s] before ``t_end``
        (default: the newest row) and none after it; all rows when both are None. Call
        with the lock held."""
        n = len(self)
        idx = (self._written - n + np.arange(n)) % self.capacity
        if n == 0 or (seconds is None and t_end is None):
            return idx
        times = self._data[idx, 0]
        end = float(times[-1]) if t_end is None else float(t_end)
        keep = times <= end + 1e-9
        if seconds is not None:
            keep &= times >= end - float(seconds) - 1e-9
        return idx[keep]

    def recording(self, seconds: float | None = None, t_end: float | None = None) -> Recording:
        """An immutable copy of the rows, oldest first; with ``seconds`` only those within
        ``seconds`` [s] before ``t_end`` (default: the newest row), and none after ``t_end``."""
        with self._lock:
            data = self._data[self._rows(seconds, t_end)]
        data.setflags(write=False)
        return Recording(self.columns, self.units, data)

    def history(self, seconds: float) -> np.ndarray:
        """The last ``seconds`` [s] in ``Telemetry.history``'s columns (a writable copy)."""
        with self._lock:
            return self._data[self._rows(seconds, None), : len(HISTORY_COLUMNS)]
