"""Progress bars on a terminal (tqdm), shared by the runner and the optimiser.

On a terminal each caller draws tqdm bars; in a log (stdout not a terminal) it prints its own
milestone lines instead. A pseudo-terminal can report a 0 × 0 size (``script``, some CI ttys),
with which tqdm draws nothing: the size falls back to 100 × 24.
"""

from __future__ import annotations

import shutil
import sys
from typing import Any


def on_terminal() -> bool:
    """Draw bars (stdout is a terminal) rather than log lines."""
    return sys.stdout.isatty()


def terminal_bar(*, total: float, desc: str, bar_format: str, rows: int = 1, **kw: Any) -> Any:
    """A tqdm bar on stdout sized to the terminal (``rows``: how many bars share the screen)."""
    from tqdm import tqdm

    size = shutil.get_terminal_size((100, 24))
    return tqdm(
        total=total, desc=desc, bar_format=bar_format, file=sys.stdout, ascii=" #",
        ncols=size.columns, nrows=max(size.lines, rows + 1), **kw,
    )  # fmt: skip
