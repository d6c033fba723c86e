"""A local-pool worker that dies (SIGKILL: what the OOM killer or a crash in PyBullet/OMPL does)
must not hang ``map`` (multiprocessing.Pool, used before, replaced the process but never
finished its task, and its terminate could block on a lock the dead worker held). The pool
notices, runs the unfinished tasks again on a fresh pool of its size, then (a second death)
one at a time, and names the task that kills its worker again. Real spawned processes, real
signals."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

from app.errors import WorkerLost
from app.optimise.backends import LOST, LocalPool


def square_or_die(x: int, die: int, once: str = "") -> int:
    """x², except for ``x == die``: that task kills its worker (every time, or with ``once``
    only the first time: the marker file says it already did)."""
    time.sleep(0.05)
    if x == die and not (once and Path(once).exists()):
        if once:
            Path(once).write_text("died")
        os.kill(os.getpid(), signal.SIGKILL)
    return x * x


def test_a_task_that_kills_its_worker_is_lost_and_the_others_finish(tmp_path: Path) -> None:
    pool = LocalPool(2)
    try:
        done: list[int] = []
        got = pool.map(
            square_or_die,
            [(x, 3) for x in range(6)],
            on_done=lambda i, _r: done.append(i),
            on_lost=lambda i, why: f"lost {i}: {why}",
        )
        assert got == [0, 1, 4, f"lost 3: {LOST}", 16, 25]
        assert sorted(done) == [0, 1, 2, 4, 5]
        # the pool works again at full size for the next map
        assert pool.map(square_or_die, [(x, -1) for x in range(4)]) == [0, 1, 4, 9]
        assert len(pool._pool._processes) == 2  # ProcessPoolExecutor's worker processes
        with pytest.raises(WorkerLost, match=r"task 2 of 3: its worker process died"):
            pool.map(square_or_die, [(x, 1) for x in range(3)])
    finally:
        pool.close()


def square_noting_pid(x: int, die: int, once: str, notes: str) -> int:
    """:func:`square_or_die`; a task that starts after the death takes 0.3 s and notes which
    process ran it, from when to when."""
    if not Path(once).exists():
        return square_or_die(x, die, once)
    t0 = time.monotonic()
    time.sleep(0.3)
    Path(notes, f"{x}").write_text(f"{os.getpid()} {t0} {time.monotonic()}")
    return x * x


def test_a_task_whose_worker_died_once_is_run_again_in_parallel(tmp_path: Path) -> None:
    """The first death is not blamed on anyone: the unfinished tasks run again, on a fresh
    pool of the same size, so two of them run at the same time in two processes (before, one
    process ran them one after the other)."""
    pool = LocalPool(2)
    try:
        marker, notes = str(tmp_path / "died-once"), tmp_path / "notes"
        notes.mkdir()
        got = pool.map(square_noting_pid, [(x, 0, marker, str(notes)) for x in range(8)])
        assert got == [x * x for x in range(8)] and Path(marker).exists()
        runs = [p.read_text().split() for p in notes.iterdir()]
        runs = [(pid, float(a), float(b)) for pid, a, b in runs]
        assert len(runs) >= 5
        overlap = any(p != q and a < d and c < b for p, a, b in runs for q, c, d in runs)
        assert overlap, runs
    finally:
        pool.close()
