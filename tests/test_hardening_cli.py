"""Bad command lines (issue 11): one line on stderr, exit 2, no traceback, nothing written."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from app.scenario import SCENARIO_DIR


def playground(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "app.cli", *args], capture_output=True, text=True, timeout=120
    )


@pytest.mark.parametrize(
    ("args", "says"),
    [
        # viser retried the next port for ever on an address it cannot bind
        (("serve", "--host", "203.0.113.7", "--port", "8123"), "cannot listen on 203.0.113.7"),
        (("serve", "--port", "70000"), "--port: must be within 0..65535"),
        (("serve", "--scenario", ""), "--scenario: expected a scenario name or file"),
        (("run", "goal_in_obstacle", "--workers", "0"), "--workers: must be within 1..64"),
    ],
)
def test_bad_arguments_are_one_line(args, says):
    r = playground(*args)
    assert r.returncode == 2
    assert says in r.stderr and "Traceback" not in r.stderr


def test_run_refuses_duplicate_names_and_a_file_as_out(tmp_path: Path):
    out = tmp_path / "out"
    r = playground(
        "run", "goal_in_obstacle", str(SCENARIO_DIR / "goal_in_obstacle.toml"), "--out", str(out)
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "[name] 'goal_in_obstacle' is also" in r.stderr
    # on the line of the file's name key (it said line 1, a comment)
    lines = (SCENARIO_DIR / "goal_in_obstacle.toml").read_text().split("\n")
    line = next(i for i, ln in enumerate(lines, 1) if ln.startswith("name ="))
    assert f"goal_in_obstacle.toml:{line}: [name]" in r.stderr and line != 1
    assert not out.exists()
    out.write_text("")
    r = playground("run", "goal_in_obstacle", "--out", str(out))
    assert r.returncode == 2 and "is not a folder" in r.stderr


OPTIMISE = ("optimise", "--course", "cheap", "--mode", "kinematic", "--generations", "1",
            "--popsize", "4")  # fmt: skip


@pytest.mark.parametrize(
    ("args", "flag"),
    [
        (("run", "goal_in_obstacle", "--out", "{bad}"), "--out"),
        ((*OPTIMISE, "--out", "{bad}", "--preset-dir", "{tmp}/presets"), "--out"),
        ((*OPTIMISE, "--out", "{tmp}/o/p", "--preset-dir", "{bad}"), "--preset-dir"),
        (("figures", "--out", "{bad}"), "--out"),
        (("bench", "gait", "--out", "{bad}"), "--out"),
    ],
)
def test_an_output_folder_that_cannot_be_made_is_one_line_before_any_work(tmp_path, args, flag):
    """A file in the way of the output folder: one line naming the flag, exit 2, no traceback,
    and no folder left behind (before: run played the scenario and called it crashed, optimise
    and figures ended in a traceback, optimise wrote --preset-dir only after the search)."""
    blocker = tmp_path / "file"
    blocker.write_text("")
    bad = str(blocker / "sub")
    r = playground(*(a.format(bad=bad, tmp=tmp_path) for a in args))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert f"{flag} {bad}: cannot write there" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]  # nothing made


def test_an_unknown_bench_preset_is_refused_before_any_part_runs(tmp_path: Path):
    """It was read after the default preset's unseen course had played (about a minute), and
    the --out folder stayed behind."""
    out = tmp_path / "bench"
    r = playground("bench", "gait", "optimise", "--preset", "nosuch", "--out", str(out))
    assert r.returncode == 2 and "nosuch.toml" in r.stderr and "no such preset" in r.stderr
    assert "== " not in r.stdout and not out.exists()  # no part ran, nothing was written


@pytest.mark.parametrize(
    "args",
    [
        ("run", "goal_in_obstacle", "--out", ""),
        ("figures", "--out", " "),
        ("bench", "gait", "--out", ""),
        (*OPTIMISE, "--out", "", "--preset-dir", "{tmp}/presets"),
        (*OPTIMISE, "--out", "{tmp}/o", "--preset-dir", ""),
    ],
)
def test_an_empty_output_folder_is_refused(tmp_path: Path, args):
    """``Path("")`` is the current folder: ``--out ""`` wrote the outputs where the command ran."""
    r = subprocess.run(
        [sys.executable, "-m", "app.cli", *(a.format(tmp=tmp_path) for a in args)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert r.returncode == 2 and "expected a folder, got an empty value" in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (("bench", "gait", "--sweep"), "--sweep is an option of the physics part"),
        (("bench", "gait", "--preset", "fast"), "--preset is an option of the optimise part"),
        (("bench", "nosuch"), "unknown bench part(s) nosuch"),
    ],
)
def test_a_bench_option_no_chosen_part_reads_is_refused(tmp_path: Path, args, says):
    """Before, ``--sweep`` and ``--preset`` were silently ignored by the other parts, and an
    unknown part was a line on stdout."""
    out = tmp_path / "bench"
    r = playground(*args, "--out", str(out))
    assert r.returncode == 2 and f"playground: {says}" in r.stderr, r.stderr
    assert "== " not in r.stdout and not out.exists()


def test_a_closed_pipe_ends_the_listing_quietly():
    """``playground scenarios | head -1`` ended in a BrokenPipeError traceback. Unbuffered (as
    this machine's PYTHONUNBUFFERED, set here whatever the caller's), each line is written as
    its scenario is loaded, so lines are still to come when the reader leaves."""
    import os

    p = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "scenarios"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    p.stdout.readline()
    p.stdout.close()  # the reader leaves after one line
    _, err = p.communicate(timeout=120)
    assert b"Traceback" not in err and b"BrokenPipe" not in err, err
    assert p.returncode == 141


def test_no_pybullet_banner_on_the_command_line():
    """PyBullet prints "pybullet build time: ..." to stderr as it initialises: every command,
    --help included, began with it. sim.physics imports it quietly (sim/physics/quiet_import.py);
    what is written to stderr before and after still shows."""
    r = playground("--help")
    assert r.returncode == 0 and "pybullet build time" not in r.stderr + r.stdout
    code = (
        "import sys; print('before', file=sys.stderr, flush=True); import sim.physics; "
        "print('after', file=sys.stderr)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stderr.split() == ["before", "after"], r.stderr
