"""Lightweight viser clients for the UI bench: websockets that only drain what the server sends.

A browser tab on this 2-core machine renders WebGL on SwiftShader (CPU) and so competes with the
server for the cores; these clients cost almost nothing, so with them the bench measures the
server's own fan-out cost. Each client opens the viser websocket with the subprotocol a browser
uses (``viser-v<version>``; the server refuses other versions), receives every message window
and counts windows and bytes. They send nothing (no camera), so the server sees k connected
clients whose cameras never move.

``drain_clients`` runs in a separate process (``multiprocessing`` spawn context) so that its
Python work does not take the server process's GIL; it imports only ``websockets`` and ``viser``'s
version string.
"""

from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass
from typing import Any

from app.errors import InvalidArgument


@dataclass(frozen=True)
class ClientCounts:
    """What one drain client received during the measurement window."""

    windows: int  # websocket messages (one message window each) received
    nbytes: int  # payload bytes received
    seconds: float  # length of the measurement window [s]


async def _client(
    url: str, subprotocol: str, warmup: float, seconds: float, t_start: float
) -> ClientCounts:
    from websockets.asyncio.client import connect

    async with connect(
        url, subprotocols=[subprotocol], max_size=None, compression=None, open_timeout=30
    ) as ws:
        windows = nbytes = 0
        t_end = t_start + seconds
        while True:
            now = time.monotonic()
            if now >= t_end:
                break
            try:
                msg = await asyncio.wait_for(ws.recv(), timeout=max(1e-3, t_end - now))
            except TimeoutError:
                break
            if time.monotonic() >= t_start:  # the scene backlog arrives during the warm-up
                windows += 1
                nbytes += len(msg)
        return ClientCounts(windows, nbytes, seconds)


async def _run(url: str, clients: int, warmup: float, seconds: float, started: Any) -> list:
    import viser

    sub = f"viser-v{viser.__version__}"
    t_start = time.monotonic() + warmup
    tasks = [
        asyncio.create_task(_client(url, sub, warmup, seconds, t_start)) for _ in range(clients)
    ]
    await asyncio.sleep(max(0.0, t_start - time.monotonic()))
    started.set()
    return await asyncio.gather(*tasks)


def drain_clients(
    url: str, clients: int, *, warmup: float, seconds: float, started: Any, results: Any
) -> None:
    """Connect ``clients`` websockets to ``url`` (ws://host:port), drain for ``warmup`` [s], then
    count windows and bytes for ``seconds`` [s]; ``started.set()`` marks the window's start and
    the list of :class:`ClientCounts` is put on ``results``."""
    if clients < 1 or warmup < 0.0 or seconds <= 0.0:
        raise InvalidArgument(f"need clients >= 1, warmup >= 0, seconds > 0; got {clients}, "
                         f"{warmup}, {seconds}")  # fmt: skip
    results.put(asyncio.run(_run(url, clients, warmup, seconds, started)))
