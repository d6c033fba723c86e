"""Live plots of the playground: COM, desired ZMP, LIP ZMP and measured COP over time, the
measured normal force under each foot, and the balance estimate (uPlot).

``plot_series`` and ``force_series`` are pure (recorded rows in, plot arrays out);
``LivePlots`` owns the three ``add_uplot`` handles and sets their ``data`` at ~10 Hz from the
scene loop, from the recorded rows the timeline shows (live: the newest ones); ``BalancePlot``
(stability margin, ZMP offset, flag) sits in the GUI's Balance folder and is fed the same rows.
"""

from __future__ import annotations

import numpy as np
import viser
import viser.uplot as uplot

from app.errors import InvalidArgument
from app.telemetry import HISTORY_COLUMNS, Recording
from sim.sides import SIDES, Side

#: Series colours, shared with the scene's markers so the legend reads the same in both.
COLORS = {
    "com": "#1f77b4",
    "zmp_des": "#ff7f0e",
    "zmp_lip": "#2ca02c",
    "cop": "#d62728",
}
LABELS = {"com": "COM", "zmp_des": "desired ZMP", "zmp_lip": "LIP ZMP", "cop": "COP"}
#: Per-foot colours (the executed footprints and the force plot use the same).
FOOT_COLORS = {Side.LEFT: "#143cbe", Side.RIGHT: "#be1919"}


def plot_series(history: np.ndarray, axis: str, window: float = 6.0) -> tuple[np.ndarray, ...]:
    """Plot arrays (t, COM, desired ZMP, LIP ZMP, COP) along ``axis`` 'x' or 'y' [m] over the
    last ``window`` [s] of ``history`` (H, 9). At least two samples are returned (uPlot needs
    them); NaN COP samples (airborne) are kept as NaN so the line breaks there."""
    if axis not in ("x", "y"):
        raise InvalidArgument(f"axis must be 'x' or 'y', got {axis!r}")
    h = np.asarray(history, dtype=float)
    if h.ndim != 2 or h.shape[1] != len(HISTORY_COLUMNS):
        raise InvalidArgument(f"history must have shape (H, {len(HISTORY_COLUMNS)}), got {h.shape}")
    if h.shape[0] > 0:
        h = h[h[:, 0] >= h[-1, 0] - window]
    if h.shape[0] < 2:
        t0 = float(h[0, 0]) if h.shape[0] else 0.0
        h = np.full((2, len(HISTORY_COLUMNS)), np.nan)
        h[:, 0] = (t0, t0 + 1e-3)
    cols = [HISTORY_COLUMNS.index(f"{k}_{axis}") for k in COLORS]
    return (h[:, 0].copy(), *(h[:, c].copy() for c in cols))


def newest_subsample(n: int, max_points: int) -> np.ndarray:
    """Indices (ascending) of at most ``max_points`` of ``n`` samples, evenly strided and always
    keeping the newest one (index n − 1), so the line ends at the current value."""
    if max_points < 2:
        raise InvalidArgument(f"max_points must be >= 2, got {max_points}")
    if n <= max_points:
        return np.arange(n)
    stride = -(-(n - 1) // (max_points - 1))  # ceil((n - 1) / (max_points - 1))
    return np.arange(n - 1, -1, -stride)[::-1]


def force_series(
    t: np.ndarray, left: np.ndarray, right: np.ndarray, window: float = 6.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Plot arrays (t [s], left normal force [N], right normal force [N]) over the last
    ``window`` [s]; at least two samples (NaN forces when there is nothing recorded)."""
    t, fl, fr = (np.asarray(a, dtype=float).reshape(-1) for a in (t, left, right))
    if not t.shape == fl.shape == fr.shape:
        raise InvalidArgument(
            f"times and forces differ in length: {t.shape}, {fl.shape}, {fr.shape}"
        )
    if t.shape[0]:
        keep = t >= t[-1] - window
        t, fl, fr = t[keep], fl[keep], fr[keep]
    if t.shape[0] < 2:
        t0 = float(t[0]) if t.shape[0] else 0.0
        return np.array([t0, t0 + 1e-3]), np.full(2, np.nan), np.full(2, np.nan)
    return t.copy(), fl.copy(), fr.copy()


class LivePlots:
    """Three uPlot charts in the GUI (y, x, foot forces), updated from recorded rows."""

    def __init__(
        self, server: viser.ViserServer, window: float = 6.0, max_points: int = 240
    ) -> None:
        """``max_points`` samples per series at most are sent (the charts are ~400 px wide; at
        100 Hz a 6 s window has 600): the plots were most of the bytes each tab received."""
        if max_points < 2:
            raise InvalidArgument(f"max_points must be >= 2, got {max_points}")
        self.window = window
        self.max_points = max_points
        self.handles: dict[str, viser.GuiUplotHandle] = {}
        empty = plot_series(np.zeros((0, len(HISTORY_COLUMNS))), "x")
        for axis in ("y", "x"):
            series = (
                uplot.Series(label="t [s]"),
                *(
                    uplot.Series(
                        label=f"{LABELS[k]} {axis} [m]",
                        stroke=COLORS[k],
                        width=1.5 if k != "cop" else 1.0,
                        spanGaps=False,
                    )
                    for k in COLORS
                ),
            )
            self.handles[axis] = server.gui.add_uplot(
                data=empty,
                series=series,
                title=f"{axis} over the last {window:g} s",
                scales={"x": uplot.Scale(time=False, auto=True), "y": uplot.Scale(auto=True)},
                legend=uplot.Legend(show=True),
                aspect=1.6,
            )

        self.handles["force"] = server.gui.add_uplot(
            data=force_series(np.zeros(0), np.zeros(0), np.zeros(0)),
            series=(
                uplot.Series(label="t [s]"),
                *(
                    uplot.Series(label=f"{side} foot [N]", stroke=FOOT_COLORS[side], width=1.5)
                    for side in SIDES
                ),
            ),
            title=f"normal force under each foot over the last {window:g} s",
            scales={"x": uplot.Scale(time=False, auto=True), "y": uplot.Scale(auto=True)},
            legend=uplot.Legend(show=True),
            aspect=1.6,
        )

    def update(self, rows: Recording) -> None:
        """Set the charts' data from recorded ``rows`` (the window ends at the last row)."""
        history = rows.history
        for axis in ("y", "x"):
            self._send(self.handles[axis], plot_series(history, axis, self.window))
        forces = force_series(
            rows.times, rows.column("force_left"), rows.column("force_right"), self.window
        )
        self._send(self.handles["force"], forces)

    def _send(self, handle: viser.GuiUplotHandle, series: tuple[np.ndarray, ...]) -> None:
        send_series(handle, series, self.max_points)


def send_series(
    handle: viser.GuiUplotHandle, series: tuple[np.ndarray, ...], max_points: int
) -> None:
    """Set ``handle``'s data to at most ``max_points`` samples of ``series`` (newest kept)."""
    keep = newest_subsample(series[0].shape[0], max_points)
    handle.data = tuple(a[keep] for a in series)


#: The balance plot's series: recorded column -> (label, colour); values in mm.
BALANCE_SERIES = {
    "balance_margin": ("stability margin [mm]", "#9467bd"),
    "zmp_off_sag": ("ZMP offset sagittal [mm]", "#8c564b"),
    "zmp_off_lat": ("ZMP offset lateral [mm]", "#e377c2"),
    "balance_flag": ("loss-of-balance flag (×50 mm)", "#d62728"),
}
#: The flag (0/1) is drawn at this height [mm] so it reads against the margin.
FLAG_HEIGHT_MM = 50.0


def balance_series(rows: Recording, window: float = 6.0) -> tuple[np.ndarray, ...]:
    """Plot arrays (t [s], margin, sagittal and lateral ZMP offset [mm], flag × 50 mm) over the
    last ``window`` [s] of ``rows``; at least two samples (NaN where there is no estimate)."""
    t = rows.times
    cols = [np.asarray(rows.column(c), dtype=float) for c in BALANCE_SERIES]
    if t.shape[0]:
        keep = t >= t[-1] - window
        t, cols = t[keep], [c[keep] for c in cols]
    if t.shape[0] < 2:
        t0 = float(t[0]) if t.shape[0] else 0.0
        return (np.array([t0, t0 + 1e-3]), *(np.full(2, np.nan) for _ in BALANCE_SERIES))
    scale = [1e3, 1e3, 1e3, FLAG_HEIGHT_MM]
    return (t.copy(), *(c * k for c, k in zip(cols, scale, strict=True)))


class BalancePlot:
    """One uPlot chart of the balance estimate (margin, ZMP offset, flag) over time; made
    inside the GUI's Balance folder, next to the balance-state indicator."""

    def __init__(
        self, server: viser.ViserServer, window: float = 6.0, max_points: int = 240
    ) -> None:
        if max_points < 2:
            raise InvalidArgument(f"max_points must be >= 2, got {max_points}")
        self.window = window
        self.max_points = max_points
        empty = (np.array([0.0, 1e-3]), *(np.full(2, np.nan) for _ in BALANCE_SERIES))
        self.handle = server.gui.add_uplot(
            data=empty,
            series=(
                uplot.Series(label="t [s]"),
                *(
                    uplot.Series(label=label, stroke=color, width=1.5, spanGaps=False)
                    for label, color in BALANCE_SERIES.values()
                ),
            ),
            title=f"balance over the last {window:g} s",
            scales={"x": uplot.Scale(time=False, auto=True), "y": uplot.Scale(auto=True)},
            legend=uplot.Legend(show=True),
            aspect=1.6,
        )

    def update(self, rows: Recording) -> None:
        """Set the chart's data from recorded ``rows`` (the window ends at the last row)."""
        send_series(self.handle, balance_series(rows, self.window), self.max_points)
