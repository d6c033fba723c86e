"""UI bench: drag-to-new-path latency, frame build time and the scene rate with 1 and 4 clients.

``run_bench()`` prints a table. Latency: a target drag released (the same call path a browser
drag takes, ``PlaygroundServer._on_target``) until the session's telemetry shows a new path that
ends at the new target. Frame build: wall time of one scene frame (snapshot, scene update, panels)
with no client, while the robot walks. Rate: scene frames per second the 50 Hz loop achieved
while k clients were connected and the robot walked, for two kinds of client:

- ``ws``: k lightweight websocket clients in a separate process (``app.ui.wsprobe``) that only
  drain what viser sends; they also report the message windows and bytes per second each
  received. This is the server's own cost of serving k tabs.
- ``chromium``: k real headless chromium tabs. On 2 cores their WebGL runs on SwiftShader (CPU)
  and takes the cores from the server, so this is an end-to-end figure for this machine, not
  the server's capacity.
"""

from __future__ import annotations

import math
import multiprocessing
import queue
import time
from dataclasses import dataclass

import numpy as np

from app.errors import InvalidArgument
from app.ui import handlers as h
from app.ui.browser import chromium, open_playground
from app.ui.server import PlaygroundServer, serve
from app.ui.wsprobe import drain_clients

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


@dataclass(frozen=True)
class RateResult:
    """Scene loop figures over one measurement window with ``clients`` clients of ``kind``."""

    kind: str  # "none", "ws" or "chromium"
    clients: int
    rate: float  # scene frames per second the loop produced [Hz]
    build_p50: float  # frame build time [ms]
    build_p95: float  # [ms]
    windows_per_s: float = math.nan  # message windows each ws client received per second (mean)
    bytes_per_s: float = math.nan  # bytes each ws client received per second (mean)


def _window(server: PlaygroundServer, seconds: float) -> tuple[float, np.ndarray]:
    """Frames per second and frame build times [ms] over the next ``seconds`` [s]."""
    start_frames, t0 = server.frames, time.monotonic()
    time.sleep(seconds)
    n = server.frames - start_frames
    rate = n / (time.monotonic() - t0)
    return rate, np.asarray(list(server.frame_durations)[-n:] if n else []) * 1e3


def _result(kind: str, clients: int, rate: float, ms: np.ndarray, **extra: float) -> RateResult:
    p50, p95 = np.percentile(ms, (50, 95)) if ms.size else (math.nan, math.nan)
    return RateResult(kind, clients, rate, float(p50), float(p95), **extra)


def frame_build(server: PlaygroundServer, seconds: float = 5.0) -> RateResult:
    """Scene rate and frame build time with no client connected."""
    if server.viser.get_clients():
        raise InvalidArgument("frame_build measures with no client connected")
    return _result("none", 0, *_window(server, seconds))


def ws_scene_rate(server: PlaygroundServer, clients: int, seconds: float = 5.0) -> RateResult:
    """Scene rate with ``clients`` draining websocket clients in a separate process, and the
    windows and bytes per second each received."""
    if clients < 1 or seconds <= 0.0:
        raise InvalidArgument(f"need clients >= 1 and seconds > 0, got {clients}, {seconds}")
    ctx = multiprocessing.get_context("spawn")
    started, results = ctx.Event(), ctx.Queue()
    url = server.url.replace("http://", "ws://")
    proc = ctx.Process(
        target=drain_clients,
        args=(url, clients),
        kwargs={"warmup": 3.0, "seconds": seconds, "started": started, "results": results},
        daemon=True,
    )
    proc.start()
    try:
        if not started.wait(timeout=60.0):
            raise TimeoutError("the websocket clients did not start")
        rate, ms = _window(server, seconds)
        counts = results.get(timeout=30.0)
    except queue.Empty as e:
        raise TimeoutError("the websocket clients reported nothing") from e
    finally:
        proc.join(timeout=10.0)
        if proc.is_alive():
            proc.terminate()
    wps = float(np.mean([c.windows / c.seconds for c in counts]))
    bps = float(np.mean([c.nbytes / c.seconds for c in counts]))
    return _result("ws", clients, rate, ms, windows_per_s=wps, bytes_per_s=bps)


def scene_rate(server: PlaygroundServer, clients: int, seconds: float = 5.0) -> RateResult:
    """Scene rate and frame build time with ``clients`` headless chromium tabs."""
    if clients < 1 or seconds <= 0.0:
        raise InvalidArgument(f"need clients >= 1 and seconds > 0, got {clients}, {seconds}")
    with chromium(width=960, height=640) as ctx:
        pages = [open_playground(ctx, server.url, server.viser) for _ in range(clients)]
        time.sleep(2.0)
        rate, ms = _window(server, seconds)
        for p in pages:
            p.close()
    return _result("chromium", clients, rate, ms)


def run_bench() -> None:
    """Print drag-to-new-path latency p50/p95, frame build time and scene rates with 1 and 4
    websocket and chromium clients."""
    from app.commands import Play

    server = serve(port=8640, block=False)
    try:
        lat = drag_latencies(server)
        ok = lat[np.isfinite(lat)]
        server.submit(Play())
        time.sleep(1.0)
        rates = [frame_build(server)]
        rates += [ws_scene_rate(server, k) for k in (1, 4)]
        rates += [scene_rate(server, k) for k in (1, 4)]
    finally:
        server.stop()
    print("| measure                         | value       |")
    print("|---------------------------------|-------------|")
    if ok.size:
        p50, p95 = np.percentile(ok, 50) * 1e3, np.percentile(ok, 95) * 1e3
        print(f"| drag -> new path p50            | {p50:8.1f} ms |")
        print(f"| drag -> new path p95            | {p95:8.1f} ms |")
    print(f"| drag trials with a new path     | {ok.size:4d} / {lat.size:<4d} |")
    print(f"| scene loop target               | {50.0:7.1f} Hz  |")
    print()
    print("| clients      | scene rate | build p50 | build p95 | windows/s/client | kB/s/client |")
    print("|--------------|------------|-----------|-----------|------------------|-------------|")
    for r in rates:
        who = "none" if r.clients == 0 else f"{r.clients} x {r.kind}"
        wps = "" if math.isnan(r.windows_per_s) else f"{r.windows_per_s:.1f}"
        kbs = "" if math.isnan(r.bytes_per_s) else f"{r.bytes_per_s / 1e3:.1f}"
        print(
            f"| {who:<12} | {r.rate:7.1f} Hz | {r.build_p50:6.2f} ms | {r.build_p95:6.2f} ms "
            f"| {wps:>16} | {kbs:>11} |"
        )
    print(
        "\nws: draining websocket clients in one separate process (the server's own cost of k "
        "tabs).\nchromium: real headless tabs; on 2 cores their SwiftShader WebGL takes CPU from "
        "the server,\nso their rate is this machine's end-to-end figure, not the server's limit."
    )


if __name__ == "__main__":
    run_bench()
