"""SIGINT and SIGTERM as a request to stop, for the long-running ``playground serve``.

A light module (the standard library only), so that the command line can install the handlers
before it imports the server's heavy dependencies: a Ctrl-C during those imports was swallowed
(trimesh wraps its optional imports in ``except BaseException``) or ended in a traceback.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any


@contextmanager
def stop_on_signals(stop: threading.Event) -> Iterator[None]:
    """Within the block SIGINT and SIGTERM set ``stop``; a second one exits at once (the first
    one's clean shutdown is hanging). Outside the main thread this does nothing."""

    def handle(signum: int, _frame: Any) -> None:
        if stop.is_set():
            raise SystemExit(128 + signum)
        stop.set()

    main = threading.current_thread() is threading.main_thread()
    signals = (signal.SIGINT, signal.SIGTERM) if main else ()
    old = {s: signal.signal(s, handle) for s in signals}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
