"""Issue 13: the same tasks give the same numbers in this process, in a spawned local pool and
in Ray workers (a local Ray with 2 CPUs, started once for the module); ``playground run
--backend ray`` plays scenarios like the local pool; an unreachable Ray address is a one-line
error. Real PyBullet, real Ray."""

from __future__ import annotations

import json
import math
from dataclasses import astuple, replace

import pytest

from app.cli import main
from app.errors import InvalidArgument
from app.optimise.backends import LocalPool, RayBackend, check_address
from app.optimise.harness import COURSES, Evaluation, evaluate_item, gait_values
from app.runner import WALL_CLOCK_METRICS, run_scenarios
from app.scenario import DEFAULT_GAIT

#: A physics walk of the training course, shortened (CPU), with the balance stabiliser (the
#: default) and open loop, and the cheap kinematic turn.
ITEMS = (
    replace(COURSES["train"][0], requests=(COURSES["unseen"][0].requests[0],)),
    COURSES["cheap"][1],
)
GAIT = gait_values(replace(DEFAULT_GAIT, step_time=0.22, max_step_x=0.08))
TASKS = [
    (ITEMS[0], GAIT, "physics", 3),
    (ITEMS[0], GAIT, "physics", 3, False),
    (ITEMS[1], GAIT, "kinematic", 3),
]
#: Per-run values that are not results (wall clock).
WALL = WALL_CLOCK_METRICS


def _same(a, b) -> bool:
    """Equal field by field, NaN equal to NaN (a NaN speed means "not measured")."""
    return all(
        x == y or (isinstance(x, float) and math.isnan(x) and math.isnan(y))
        for x, y in zip(astuple(a), astuple(b), strict=True)
    )


def test_unreachable_ray_address_is_one_line_and_quick(capsys, tmp_path):
    # port 9 on loopback: nothing listens, so the connection is refused at once; the check has
    # a timeout (CONNECT_TIMEOUT) for addresses that do not answer at all
    argv = ["run", "spl_sidestep", "--backend", "ray", "--address", "127.0.0.1:9"]
    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "cannot reach a Ray cluster at 127.0.0.1:9" in err
    assert not (tmp_path / "o").exists()
    assert main(["run", "spl_sidestep", "--address", "127.0.0.1:9"]) == 2
    assert "use it with --backend ray" in capsys.readouterr().err


def test_a_port_that_is_no_ray_head_is_refused(capfd):
    import socket

    # accepts TCP connections, never speaks gRPC: refused after the probe's bounded wait
    with socket.create_server(("127.0.0.1", 0)) as srv:
        port = srv.getsockname()[1]
        with pytest.raises(InvalidArgument, match=f"127.0.0.1:{port}: no Ray head answers"):
            check_address(f"127.0.0.1:{port}")
    assert capfd.readouterr().err == ""  # Ray's C++ client logged nothing on fd 2


@pytest.fixture(scope="module")
def ray_backend():
    b = RayBackend(cpus=2)  # ray.init(num_cpus=2, include_dashboard=False, ...)
    yield b
    b.close()
    import ray

    assert not ray.is_initialized()


@pytest.mark.physics
def test_harness_cost_is_identical_in_process_local_pool_and_ray(ray_backend):
    here = [evaluate_item(*t) for t in TASKS]
    pool = LocalPool(2)
    try:
        local = pool.map(evaluate_item, TASKS)
    finally:
        pool.close()
    on_ray = ray_backend.map(evaluate_item, TASKS)
    assert ray_backend.workers == 2
    import ray

    check_address(ray.get_runtime_context().gcs_address)  # a real head passes the probe
    for a, b, c in zip(here, local, on_ray, strict=True):
        assert a.error == "" and not a.fell, a
        assert _same(a, b) and _same(a, c), (a, b, c)
    assert Evaluation(tuple(here)).cost == Evaluation(tuple(local)).cost
    assert Evaluation(tuple(local)).cost == Evaluation(tuple(on_ray)).cost
    # the physics walks really moved: 1.5 m forward within their 10 cm
    for r in here[:2]:
        assert r.position_error < 0.10 and r.speed > 0.1, r
    # and the switch switches: the stabiliser's corrections change where the robot ends
    assert here[0].position_error != here[1].position_error, here[:2]


def test_run_on_ray_plays_scenarios_like_the_local_pool(ray_backend, tmp_path, capsys):
    names = ["spl_sidestep"]
    args = {"mode": "kinematic", "workers": 2}
    assert run_scenarios(names, tmp_path / "local", **args) == 0
    assert run_scenarios(names, tmp_path / "ray", backend="ray", **args) == 0
    for n in names:
        a = json.loads((tmp_path / "local" / n / "metrics.json").read_text())
        b = json.loads((tmp_path / "ray" / n / "metrics.json").read_text())
        assert {k: v for k, v in a.items() if k not in WALL} == {
            k: v for k, v in b.items() if k not in WALL
        }
        assert a["success"]
        traj = (tmp_path / "ray" / n / "trajectory.csv").read_text()
        assert traj == (tmp_path / "local" / n / "trajectory.csv").read_text()
    assert "spl_sidestep" in capsys.readouterr().out


def test_every_named_error_survives_the_trip_back_from_a_worker() -> None:
    """A process pool or Ray worker sends an exception back pickled; one whose ``__init__``
    takes fields instead of a message must rebuild from them (UnreachablePose and
    InvalidScenario broke the pool with a TypeError before)."""
    import pickle

    import app.errors
    import planner.errors
    import sim.balance.errors
    import sim.gait.errors
    import sim.physics.errors
    import sim.robot.errors

    made = {
        "UnreachablePose": ("left", "knee 2.3 rad beyond 2.1"),
        "InvalidScenario": ("a.toml", "gait", "unknown key", 7),
        "Interrupted": (2,),  # SIGINT
    }
    seen = 0
    for mod in (
        app.errors, planner.errors, sim.balance.errors, sim.gait.errors, sim.physics.errors,
        sim.robot.errors,
    ):  # fmt: skip
        for name, cls in vars(mod).items():
            named = isinstance(cls, type) and issubclass(cls, Exception)
            if not named or cls.__module__ != mod.__name__:
                continue
            e = cls(*made.get(name, ("why",)))
            back = pickle.loads(pickle.dumps(e))
            assert type(back) is cls and str(back) == str(e) and vars(back) == vars(e), name
            seen += 1
    assert seen >= 15
