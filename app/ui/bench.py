"""UI bench: drag-to-new-path latency and the scene update rate with 1 and 4 browser clients.

``run_bench()`` prints a table. Latency: a target drag released (the same call path a browser
drag takes, ``PlaygroundServer._on_target``) until the session's telemetry shows a new path that
ends at the new target. Rate: scene frames per second the 50 Hz loop achieved while k headless
chromium tabs were connected and the robot walked.
"""

from __future__ import annotations

import math
import time

import numpy as np

from app.ui import handlers as h
from app.ui.browser import chromium, open_playground
from app.ui.server import PlaygroundServer, serve

#: Alternating targets [m, m, rad] for the latency trials (free spots on the 3D field).
TARGETS = ((4.0, 2.0, 0.0), (3.0, -2.5, 1.0), (5.0, 0.5, -0.5), (2.5, 3.0, 2.0))


def _path_ends_at(tel: object, x: float, y: float, tol: float = 0.05) -> bool:
    path = np.asarray(tel.path).reshape(-1, 3)  # type: ignore[attr-defined]
    return path.shape[0] >= 2 and math.hypot(path[-1, 0] - x, path[-1, 1] - y) <= tol


def drag_latencies(server: PlaygroundServer, trials: int = 20, timeout: float = 5.0) -> np.ndarray:
    """Seconds from a released target drag to the telemetry showing the new path (NaN: none)."""
    out = []
    for k in range(trials):
        x, y, yaw = TARGETS[k % len(TARGETS)]
        x += 0.01 * k  # a new target each trial, so each trial needs a new plan
        t0 = time.perf_counter()
        server._on_target("end", np.array([x, y, 0.0]), h.wxyz_from_yaw(yaw))
        lat = math.nan
        while time.perf_counter() - t0 < timeout:
            if _path_ends_at(server.session.snapshot(), x, y):
                lat = time.perf_counter() - t0
                break
            time.sleep(0.001)
        out.append(lat)
    return np.asarray(out)


def scene_rate(server: PlaygroundServer, clients: int, seconds: float = 5.0) -> tuple[float, float]:
    """Scene update rate [Hz] and p95 frame build time [ms] with ``clients`` chromium tabs."""
    with chromium(width=960, height=640) as ctx:
        pages = [open_playground(ctx, server.url, server.viser) for _ in range(clients)]
        time.sleep(2.0)
        start_frames, t0 = server.frames, time.monotonic()
        time.sleep(seconds)
        rate = (server.frames - start_frames) / (time.monotonic() - t0)
        n = int(rate * seconds)
        durations = np.asarray(list(server.frame_durations)[-n:]) * 1e3
        for p in pages:
            p.close()
    return rate, float(np.percentile(durations, 95)) if durations.size else math.nan


def run_bench() -> None:
    """Print drag-to-new-path latency p50/p95 and scene rates with 1 and 4 clients."""
    server = serve(port=8640, block=False)
    try:
        lat = drag_latencies(server)
        ok = lat[np.isfinite(lat)]
        from app.commands import Play

        server.submit(Play())
        rates = {k: scene_rate(server, k) for k in (1, 4)}
    finally:
        server.stop()
    print("| measure                         | value       |")
    print("|---------------------------------|-------------|")
    if ok.size:
        p50, p95 = np.percentile(ok, 50) * 1e3, np.percentile(ok, 95) * 1e3
        print(f"| drag -> new path p50            | {p50:8.1f} ms |")
        print(f"| drag -> new path p95            | {p95:8.1f} ms |")
    print(f"| drag trials with a new path     | {ok.size:4d} / {lat.size:<4d} |")
    for k, (r, d95) in rates.items():
        print(f"| scene updates, {k} client(s)      | {r:7.1f} Hz  |")
        print(f"| frame build p95, {k} client(s)    | {d95:8.2f} ms |")
    print(f"| scene loop target               | {50.0:7.1f} Hz  |")


if __name__ == "__main__":
    run_bench()
