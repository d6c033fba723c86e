"""SIGTERM and SIGINT (issue 11): ``playground serve`` and ``playground run --workers 2`` stop
without a traceback and leave no process behind (checked with psutil if installed, else /proc).

Each test starts the command in a session of its own, records its descendants once they are up,
sends the signal to the command only, and then requires every descendant to be gone.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from app.pacing import wait_for as poll

try:
    import psutil
except ImportError:  # /proc is enough on Linux
    psutil = None

pytestmark = pytest.mark.skipif(not Path("/proc").is_dir() and psutil is None, reason="no /proc")


def descendants(pid: int) -> set[int]:
    """Every live process below ``pid`` (zombies count as gone)."""
    if psutil is not None:
        try:
            kids = psutil.Process(pid).children(recursive=True)
        except psutil.NoSuchProcess:
            return set()
        return {k.pid for k in kids if _alive(k.pid)}
    parent: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            parent[int(entry)] = int(stat[stat.rindex(")") + 2 :].split()[1])
    found, todo = set(), [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        found.update(kids)
        todo += kids
    return {p for p in found if _alive(p)}


def _alive(pid: int) -> bool:
    if psutil is not None:
        try:
            return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
        except psutil.NoSuchProcess:
            return False
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2] != "Z"


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(condition, timeout: float, what: str) -> None:
    if not poll(condition, timeout, period=0.1):
        raise AssertionError(f"timed out waiting for {what}")


def interrupt(cmd: list[str], tmp_path: Path, sig: int, ready, n_children: int):
    """Start ``cmd``, wait for ``ready(stdout text)`` and ``n_children`` descendants, send ``sig``;
    returns (exit status, stdout, stderr, descendants that outlived it)."""
    out, err = tmp_path / "stdout.txt", tmp_path / "stderr.txt"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    with open(out, "w") as fo, open(err, "w") as fe:
        p = subprocess.Popen(cmd, stdout=fo, stderr=fe, env=env, start_new_session=True)
    kids: set[int] = set()
    try:
        wait_for(lambda: ready(out.read_text()) or p.poll() is not None, 120, "start-up")
        assert p.poll() is None, err.read_text()

        def up() -> bool:
            kids.update(descendants(p.pid))
            return len(kids) >= n_children

        wait_for(up, 60, f"{n_children} child processes")
        p.send_signal(sig)
        rc = p.wait(timeout=60)
        end = time.monotonic() + 10  # the resource tracker leaves when its pipe closes
        while any(_alive(k) for k in kids) and time.monotonic() < end:
            time.sleep(0.1)
        left = {k for k in kids if _alive(k)}
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
        for k in kids | descendants(p.pid):
            if _alive(k):
                os.kill(k, signal.SIGKILL)  # only what this test started
    return rc, out.read_text(), err.read_text(), left


def assert_stopped_by(sig: int, rc: int, out: str, err: str, left: set, said: bool = True):
    """The command stopped on ``sig``: exit 128 + sig, no traceback, nothing left running and
    (``said``) the one line naming the signal."""
    assert rc == 128 + sig, err
    assert "Traceback" not in out + err
    if said:
        assert f"interrupted by {signal.Signals(sig).name}" in err
    assert not left, f"processes left behind: {left}"


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_serve_stops_cleanly(tmp_path: Path, sig: int):
    cmd = [sys.executable, "-m", "app.cli", "serve", "--port", str(free_port())]
    cmd += ["--mode", "kinematic"]
    # resource tracker, forkserver and the planning worker forked from it
    rc, out, err, left = interrupt(cmd, tmp_path, sig, lambda o: "playground: http" in o, 3)
    assert rc == 0, err
    assert "Traceback" not in out + err
    assert "playground: stopped" in out
    assert not left, f"processes left behind: {left}"


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_run_with_workers_stops_cleanly(tmp_path: Path, sig: int):
    cmd = [sys.executable, "-m", "app.cli", "run", "cross_field", "narrow_gap"]
    cmd += ["--mode", "kinematic", "--workers", "2", "--out", str(tmp_path / "out")]
    # resource tracker and two workers
    rc, out, err, left = interrupt(cmd, tmp_path, sig, lambda o: "0%" in o, 3)
    assert_stopped_by(sig, rc, out, err, left)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_bench_with_a_planning_worker_stops_cleanly(tmp_path: Path, sig: int):
    """SIGTERM killed `bench drag` alone: its planning forkserver, the worker and the resource
    tracker ran on, orphaned (one 14 min later); SIGINT was clean."""
    cmd = [sys.executable, "-m", "app.cli", "bench", "drag", "--out", str(tmp_path / "b")]
    # resource tracker, forkserver and the planning worker forked from it
    rc, out, err, left = interrupt(cmd, tmp_path, sig, lambda o: True, 3)
    assert_stopped_by(sig, rc, out, err, left, said=False)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_signal_while_ray_starts_stops_the_run_cleanly(tmp_path: Path, sig: int):
    """Inside ray.init: SIGTERM met Ray's own handler (sys.exit(15): exit 15, no message, or the
    signal lost), SIGINT a segmentation fault 4 s later or Ray's agents left running, orphaned.
    Sent once the GCS and the raylet are up, before ray.init returns."""
    cmd = [sys.executable, "-m", "app.cli", "run", "paper_fig3_forward", "spl_sidestep"]
    cmd += ["--backend", "ray", "--workers", "2", "--out", str(tmp_path / "out")]
    rc, out, err, left = interrupt(cmd, tmp_path, sig, lambda o: True, 2)
    assert_stopped_by(sig, rc, out, err, left)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_serve_signalled_while_starting_stops_without_a_traceback(tmp_path: Path, sig: int):
    """A Ctrl-C to the terminal's process group as the planning worker starts: the forkserver
    died of it and the server's start ended in an EOFError traceback (exit 1); during the
    server's imports it was swallowed and the server came up."""
    cmd = [sys.executable, "-m", "app.cli", "serve", "--port", str(free_port())]
    cmd += ["--mode", "kinematic"]
    err = tmp_path / "stderr.txt"
    with open(tmp_path / "stdout.txt", "w") as fo, open(err, "w") as fe:
        p = subprocess.Popen(cmd, stdout=fo, stderr=fe, start_new_session=True)
    kids: set[int] = set()
    try:

        def forkserver() -> bool:
            kids.update(descendants(p.pid))
            return any("forkserver" in _cmdline(k) for k in kids)

        wait_for(forkserver, 60, "the planning forkserver")
        time.sleep(0.05)  # while the server waits for the worker to answer
        os.killpg(p.pid, sig)  # the whole group, as a terminal's Ctrl-C
        rc = p.wait(timeout=60)
        end = time.monotonic() + 10
        while any(_alive(k) for k in kids | descendants(p.pid)) and time.monotonic() < end:
            time.sleep(0.1)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
        for k in kids | descendants(p.pid):
            if _alive(k):
                os.kill(k, signal.SIGKILL)
    out, said = (tmp_path / "stdout.txt").read_text(), err.read_text()
    # the parent's own end (a child killed as its interpreter starts may print its own fatal
    # error: the group's signal reached it too, which no code of ours runs in yet)
    assert rc == 0 and "playground: stopped" in out, (rc, out, said)
    assert "EOFError" not in said and "popen_forkserver" not in said, said
    assert not any(_alive(k) for k in kids | descendants(p.pid))
