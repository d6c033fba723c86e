"""Issue 13: ``playground optimise`` stops on SIGTERM and SIGINT with its workers, on the local
pool and on a local Ray (whose GCS, raylet and workers must all end), keeps its checkpoint and
prints one line, no traceback."""

from __future__ import annotations

import signal
import sys
from pathlib import Path

import pytest
from test_hardening_signals import interrupt

from app.optimise.cmaes import CHECKPOINT


def _cmd(tmp_path: Path, *extra: str) -> list[str]:
    return [
        sys.executable, "-m", "app.cli", "optimise", "--course", "cheap", "--mode", "kinematic",
        "--generations", "500", "--popsize", "6", "--out", str(tmp_path / "out"),
        "--preset-dir", str(tmp_path / "presets"), *extra,
    ]  # fmt: skip


@pytest.mark.parametrize(
    ("sig", "backend", "n_children"),
    [(signal.SIGTERM, "local", 3), (signal.SIGINT, "ray", 4)],
    ids=["SIGTERM-local", "SIGINT-ray"],
)
def test_optimise_stops_cleanly(tmp_path: Path, sig: int, backend: str, n_children: int):
    cmd = _cmd(tmp_path, "--backend", backend, "--workers", "2")
    # local: resource tracker and two workers; Ray: GCS, raylet and its workers (at least 4)
    rc, out, err, left = interrupt(cmd, tmp_path, sig, lambda o: "gen   1/500" in o, n_children)
    assert rc == 128 + sig, err
    assert "Traceback" not in out + err, err
    assert f"interrupted by {signal.Signals(sig).name}: workers stopped, checkpoint kept" in err
    assert (tmp_path / "out" / CHECKPOINT).is_file()
    assert not (tmp_path / "presets").exists()  # nothing is written before the end
    assert not left, f"processes left behind: {left}"
