"""Fuzzing the scenario loader (issue 11) with mutated shipped scenarios.

Each case takes a shipped file and applies one to three mutations: a value replaced by a hostile
one (1e300, NaN, a 20-digit or 5000-digit integer, a string, an array nested 3000 deep, ...), a
line deleted, duplicated or inserted, a table renamed, the file truncated, stray text or bytes
inserted. The loader must either accept the file or raise ``InvalidScenario`` whose message starts
``file:line: [key]`` with a line inside the file, and must answer within the per-case deadline.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.errors import InvalidScenario
from app.scenario import FIELD_HALF_SIZE, SCENARIO_DIR, Scenario, list_scenarios, load_scenario
from tests.test_hardening_scenarios import deadline

SHIPPED = [(SCENARIO_DIR / f"{n}.toml").read_bytes() for n in list_scenarios()]
KEYS = [
    "x", "y", "yaw_deg", "radius", "size_x", "size_y", "kind", "ball", "t", "action", "index",
    "step_time", "com_height", "max_step_y", "max_step_turn_deg", "sample_time", "foot_spacing",
    "clearance", "robot_radius", "seed", "time_limit", "name", "expect", "position_tol", "zz",
]  # fmt: skip
HEADERS = ["[robot]", "[[goals]]", "[[obstacles]]", "[[events]]", "[gait]", "[planner]",
           "[success]", "[field]", "[robot.extra]", "[[robot]]"]  # fmt: skip
HOSTILE = [
    "1e300", "-1e300", "1e-300", "0", "-0.0", "nan", "inf", "-inf", "-5", "2147483648",
    "4294967296", "12345678901234567890", "9" * 5000, "0x" + "f" * 40, "true", '"x"',
    '"' + "a" * 500 + '"', "[]", "[1, 2]", "{}", "{ x = 1 }", "1979-05-27", '"../../x"',
]  # fmt: skip

values = st.one_of(
    st.sampled_from(HOSTILE),
    st.floats().map(repr),
    st.integers(-(2**70), 2**70).map(str),
    st.integers(1, 3000).map(lambda d: "[" * d + "]" * d),
)


@st.composite
def mutated(draw) -> bytes:
    data = draw(st.sampled_from(SHIPPED))
    for _ in range(draw(st.integers(1, 3))):
        lines = data.split(b"\n")
        i = draw(st.integers(0, len(lines) - 1))
        op = draw(st.sampled_from(["value", "delete", "duplicate", "insert", "header", "cut",
                                   "text", "byte"]))  # fmt: skip
        if op == "value":
            assigned = [k for k, ln in enumerate(lines) if re.match(rb"\s*[\w\"']+\s*=", ln)]
            k = draw(st.sampled_from(assigned)) if assigned else i
            key = lines[k].split(b"=", 1)[0] if b"=" in lines[k] else b"x "
            lines[k] = key + b"= " + draw(values).encode()
        elif op == "delete":
            del lines[i]
        elif op == "duplicate":
            lines.insert(i, lines[i])
        elif op == "insert":
            lines.insert(i, f"{draw(st.sampled_from(KEYS))} = {draw(values)}".encode())
        elif op == "header":
            lines.insert(i, draw(st.sampled_from(HEADERS)).encode())
        elif op == "cut":
            data = data[: draw(st.integers(0, len(data)))]
            continue
        elif op == "text":
            lines[i] += draw(st.text(max_size=12)).encode()
        else:
            lines[i] += bytes([draw(st.integers(0, 255))])
        data = b"\n".join(lines)
    return data


@pytest.fixture(scope="module")
def fuzz_file(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz") / "fuzz.toml"


@settings(
    max_examples=250,
    deadline=2000,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(data=mutated())
def test_a_mutated_scenario_loads_or_is_refused_by_key_and_line(fuzz_file: Path, data: bytes):
    fuzz_file.write_bytes(data)
    try:
        with deadline(5):
            sc = load_scenario(fuzz_file)
    except InvalidScenario as e:
        n_lines = max(1, data.count(b"\n") + 1)
        assert e.line is not None and 1 <= e.line <= n_lines, str(e)
        assert e.key, str(e)
        assert str(e).startswith(f"{fuzz_file}:{e.line}: [{e.key}] "), str(e)
        assert len(str(e)) <= len(str(fuzz_file)) + 250, str(e)
        return
    assert isinstance(sc, Scenario)
    hx, hy = FIELD_HALF_SIZE[sc.field_kind]
    for p in (sc.start, *sc.goals, *sc.obstacles):
        assert math.isfinite(p.x) and math.isfinite(p.y)
        assert abs(p.x) <= hx and abs(p.y) <= hy
