"""Gait presets: named ``GaitParams`` in ``static/gaits/<name>.toml``.

A preset file has an optional ``description``, a ``[gait]`` table with the keys of a scenario's
``[gait]`` (README, "Scenario files"; ``max_step_turn_deg`` in degrees), overriding the paper's
values (``GaitParams()``), and an optional ``[balance]`` table with the keys of a scenario's
``[balance]``: the stabiliser gains the gait was tuned with, over the gains of whatever plays it
(a session's ``SESSION_GAINS``, a harness walk's ``StabiliserGains()``; the scenario's own
``[balance]`` keys go on top). ``app.scenario.read_preset`` parses and validates one. A
scenario picks one with ``[gait] preset = "<name>"`` (its other ``[gait]`` keys override the
preset), the UI's Gait folder has a picker, and ``playground optimise`` writes one.
"""

from __future__ import annotations

import math
import re
from dataclasses import fields
from pathlib import Path

from app.commands import SetGait
from app.errors import InvalidCommand, InvalidScenario
from sim.gait.params import GaitParams

PRESET_DIR = Path(__file__).resolve().parent.parent / "static" / "gaits"
#: The preset a scenario without ``[gait]`` walks, and a search space's default base.
DEFAULT_PRESET = "default"
#: The tuned preset the optimiser bench checks (``playground bench optimise``).
FAST_PRESET = "fast"
#: The presets that ship in PRESET_DIR; the optimiser does not write over them there.
SHIPPED_PRESETS = (DEFAULT_PRESET, FAST_PRESET, "paper")
#: A preset's name is its file's stem: letters, digits, '-' and '_'.
PRESET_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,63}")


def list_presets(folder: Path = PRESET_DIR) -> list[str]:
    """Names of the presets in ``folder`` (default: the shipped ones), sorted."""
    return sorted(p.stem for p in Path(folder).glob("*.toml") if PRESET_NAME.fullmatch(p.stem))


def preset_path(name: str, folder: Path = PRESET_DIR) -> Path:
    """Where preset ``name`` lives in ``folder``: a file name, never a path elsewhere."""
    stem = name if PRESET_NAME.fullmatch(name) else "<invalid name>"
    return Path(folder) / f"{stem}.toml"


def preset_text(
    params: GaitParams, description: str, comment: str = "", balance: dict | None = None
) -> str:
    """TOML of a preset holding every field of ``params`` that differs from the paper's, and a
    ``[balance]`` table of ``balance`` (``StabiliserGains`` field → value, radians) if given."""
    from app.scenario import BALANCE_DEGREE_FIELDS, BALANCE_FILE_KEYS, DEGREE_FIELDS, GAIT_FILE_KEYS

    paper = GaitParams()
    lines = [f"# {c}" for c in comment.splitlines()]
    lines += [f"description = {_toml_string(description)}", "", "[gait]"]
    for f in fields(GaitParams):
        v = getattr(params, f.name)
        if v == getattr(paper, f.name):
            continue
        lines.append(f"{GAIT_FILE_KEYS[f.name]} = {_value(v, f.name in DEGREE_FIELDS)}")
    if balance:
        lines += ["", "[balance]"]
        for name, v in balance.items():
            lines.append(f"{BALANCE_FILE_KEYS[name]} = {_value(v, name in BALANCE_DEGREE_FIELDS)}")
    return "\n".join(lines) + "\n"


def _value(v: float | bool, degrees: bool) -> str:
    """A TOML value: a bool, or a number to full precision (radians written in degrees: the
    shortest decimal the loader's ``math.radians`` turns back into ``v`` bit for bit, so 3° is
    written ``3.0``, not ``3.0000000000000004``; for about 12 % of radians values in [0, 1.5]
    no decimal maps back exactly (the degree floats are spaced wider than π/180 of an ulp),
    those are written as ``math.degrees(v)``, which loads back within one ulp)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if not degrees:
        return repr(v)
    d = math.degrees(v)
    for digits in range(17):
        if math.radians(round(d, digits)) == v:
            return repr(round(d, digits))
    return repr(d)


def _toml_string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", " ") + '"'


def preset_command(name: str) -> SetGait:
    """The UI's preset picker: a ``SetGait`` with preset ``name``'s gait and gains (the session's
    ``SESSION_GAINS`` with the preset's ``[balance]``: picking a preset sets both, so picking
    ``default`` after a preset with gains gives the defaults back); ``InvalidCommand`` naming the
    choices when there is no such preset, or the file's problem when it is bad."""
    from app.scenario import SESSION_GAINS, read_preset

    known = list_presets()
    if name not in known:
        raise InvalidCommand(f"unknown gait preset {name[:40]!r}; one of {', '.join(known)}")
    try:
        preset = read_preset(name)
    except InvalidScenario as e:
        raise InvalidCommand(str(e)) from None
    return SetGait(params=preset.gait, balance=preset.gains(SESSION_GAINS))
