"""Polling for a condition another thread (a server loop, a browser) makes true."""

from __future__ import annotations

import time
from collections.abc import Callable


def wait_for(pred: Callable[[], bool], timeout: float = 15.0) -> bool:
    """Poll ``pred`` every 50 ms until it holds (True) or ``timeout`` [s] passes (False)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.05)
    return False
