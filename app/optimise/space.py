"""Search spaces: which gait parameters the optimiser varies, and within which bounds.

A search-space file (TOML; the default is ``static/gaits/spaces/default.toml``)::

    description = "..."          # optional
    base = "default"             # preset the unsearched parameters (and the start) come from
    sigma = 0.25                 # CMA-ES initial step, a fraction of each range (0.001 .. 1/3)

    [params.step_time]           # any GaitParams field, by its [gait] key (max_step_turn_deg)
    low = 0.16                   # bounds, in the key's unit
    high = 0.26
    # start = 0.20               # default: the base preset's value, clipped into the bounds

    [balance.k_ankle]            # any numeric StabiliserGains field, by its [balance] key
    low = 0.0                    # (max_steer_deg ...): the stabiliser's gains are searched
    high = 3.0                   # with the gait (physics with the stabiliser on)

Every key is checked: unknown keys and parameters, bounds outside ``GaitParams.PARAM_RANGES``
(imported from sim/gait/params.py) or ``StabiliserGains``' ``GAIN_RANGES``
(sim/balance/stabiliser.py), a switch (``capture_step``, ``com_shift``: not searchable),
low >= high, a start outside the bounds, an unknown base preset each raise ``InvalidScenario``
naming the file, the line and the key; nothing is run. A space needs at least one dimension in
``[params]`` or ``[balance]``.

Candidates
----------
A point of the space decodes to a *candidate*: a flat dict of every ``GaitParams`` field and,
for each balance gain the base preset sets or the space searches, an entry
``"balance.<field>"`` (``BALANCE_PREFIX``; radians, SI). Flat, so checkpoints, reports and the
backends' task tuples carry it as they carry a gait; ``app.optimise.harness.split_candidate``
separates the two parts, and a written preset gets the balance part as its ``[balance]`` table.
Balance entries are overrides: a walk item plays them over ``StabiliserGains()``, a scenario
item over the session's ``SESSION_GAINS`` (harness module docstring, "Balance").

Normalised coordinates
----------------------
CMA-ES works on u ∈ [0, 1]^n (one sigma fits every parameter): for parameter i with bounds
[lo_i, hi_i] (SI units), value_i = lo_i + u_i (hi_i − lo_i). ``decode(u)`` clips u into [0, 1]
first (cma's bound handling may hand back points a rounding error outside) and returns the base
preset's candidate with the searched values replaced: its gait part a dict ``GaitParams(**d)``
accepts, or rejects with a ``GaitError`` for a combination (e.g. turn_foot_spacing <
foot_spacing) that the harness scores as infeasible. Checked: decode(encode(x)) == x to 1e-12
on the default space (tests/test_optimise.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from enum import StrEnum
from pathlib import Path

import numpy as np

from app.errors import InvalidScenario
from app.presets import DEFAULT_PRESET, PRESET_DIR, list_presets
from app.scenario import (
    BALANCE_DEGREE_FIELDS,
    BALANCE_FILE_KEYS,
    DEGREE_FIELDS,
    GAIT_FILE_KEYS,
    _find_line,
    _read_text,
    _Reader,
    _show,
    _toml,
    read_preset,
)
from sim.balance.stabiliser import GAIN_RANGES, GAIN_SWITCHES, StabiliserGains
from sim.gait.params import PARAM_RANGES, GaitParams

DEFAULT_SPACE = PRESET_DIR / "spaces" / "default.toml"
#: Range of the initial step (fraction of each parameter's range).
#: cma caps each coordinate's step at a third of its [0, 1] bounds (``sigma_vec``): a larger
#: sigma searched exactly as 1/3 while the report said otherwise.
SIGMA_RANGE = (1e-3, 1.0 / 3.0)
#: A candidate's key of a balance gain: this prefix and the ``StabiliserGains`` field.
BALANCE_PREFIX = "balance."


@dataclass(frozen=True)
class Dimension:
    """One searched ``GaitParams`` field, or balance gain (``name`` "balance.<field>"): bounds
    and start in SI units; ``key`` as in files."""

    name: str
    key: str
    low: float
    high: float
    start: float

    def encode(self, v: float) -> float:
        return (v - self.low) / (self.high - self.low)

    def decode(self, u: float) -> float:
        return self.low + min(1.0, max(0.0, u)) * (self.high - self.low)


@dataclass(frozen=True)
class SearchSpace:
    """The searched dimensions, the base gait and CMA-ES's initial step."""

    dims: tuple[Dimension, ...]
    base: GaitParams
    base_name: str
    sigma: float
    source: str
    description: str = ""
    #: the base preset's ``[balance]`` overrides (``StabiliserGains`` field → value)
    base_balance: dict = field(default_factory=dict)

    def x0(self) -> list[float]:
        """The start in normalised coordinates."""
        return [d.encode(d.start) for d in self.dims]

    def decode(self, u) -> dict:  # noqa: ANN001 - a sequence of floats
        """The candidate at normalised point ``u`` (module docstring, "Candidates")."""
        values = {f.name: getattr(self.base, f.name) for f in fields(GaitParams)}
        values |= {BALANCE_PREFIX + n: v for n, v in self.base_balance.items()}
        for d, ui in zip(self.dims, np.asarray(u, dtype=float), strict=True):
            values[d.name] = d.decode(float(ui))
        return values

    def encode(self, gait: dict) -> list[float]:
        return [d.encode(gait[d.name]) for d in self.dims]


class SpaceGroup(StrEnum):
    """The search-space file's tables of dimensions: ``[params.<key>]`` are ``GaitParams``
    fields, ``[balance.<key>]`` ``StabiliserGains`` gains."""

    PARAMS = "params"
    BALANCE = "balance"


def parse_space(text: str, path: str = "<string>") -> SearchSpace:
    """Parse and validate a search-space file's ``text`` (``path`` names it in messages)."""
    doc = _toml(text, path)
    top = _Reader(path, text, doc, "", None)
    description = top.get("description", str, "")
    base_name = top.get("base", str, DEFAULT_PRESET)
    if base_name not in list_presets():
        raise top.fail("base", f"unknown preset {_show(base_name)}; one of {list_presets()}")
    preset = read_preset(base_name)
    base = preset.gait
    sigma = top.get("sigma", float, 0.25, within=(*SIGMA_RANGE, "(fraction of each range)"))
    gait_table = top.get(SpaceGroup.PARAMS, dict, {})
    balance_table = top.get(SpaceGroup.BALANCE, dict, {})
    top.finish()
    dims = _dimensions(path, text, SpaceGroup.PARAMS, gait_table,
                       by_key={k: n for n, k in GAIT_FILE_KEYS.items()},
                       base_value=lambda n: getattr(base, n))  # fmt: skip
    gains = preset.gains(StabiliserGains())
    keys = {k: n for n, k in BALANCE_FILE_KEYS.items() if n not in GAIN_SWITCHES}
    dims += _dimensions(
        path,
        text,
        SpaceGroup.BALANCE,
        balance_table,
        by_key=keys,
        base_value=lambda n: getattr(gains, n),
    )
    if len(dims) < 2:  # cma: "not yet initialized (dimension needed)" at the first generation
        raise top.fail("params", "CMA-ES searches two or more parameters ([params.<key>] or "
                       f"[balance.<key>]); this space has {len(dims)}: add one, or sweep a "
                       "single parameter by hand")  # fmt: skip
    return SearchSpace(tuple(dims), base, base_name, sigma, path, description, dict(preset.balance))


def _dimensions(
    path: str, text: str, group: SpaceGroup, table: dict, *, by_key: dict[str, str], base_value
) -> list[Dimension]:  # noqa: ANN001 - base_value: field name -> its base value
    """The dimensions of ``[group.<key>]`` tables (``group`` "params": ``GaitParams`` fields,
    "balance": ``StabiliserGains`` gains); ``by_key`` maps each file key to its field."""
    dims = []
    reader = _Reader(path, text, table, group, group)
    for key, spec in table.items():
        if not isinstance(spec, dict):
            raise reader.fail(key, f"expected a table [{group}.{key}], got {_show(spec)}")
        sub = _Reader(path, text, spec, f"{group}.{key}", f"{group}.{key}")
        if key not in by_key:
            what = "gain" if group is SpaceGroup.BALANCE else "parameter"
            switch = " (a switch cannot be searched)" if key in GAIN_SWITCHES else ""
            problem = f"unknown {what} {_show(key)}{switch}; one of {', '.join(by_key)}"
            raise InvalidScenario(path, f"{group}.{key}", problem, _find_line(sub, ""))
        name = by_key[key]
        dims.append(_dimension(sub, name, key, group, base_value(name)))
    return dims


def _dimension(r: _Reader, name: str, key: str, group: SpaceGroup, base: float) -> Dimension:
    if group is SpaceGroup.BALANCE:
        deg, (lo_si, hi_si) = name in BALANCE_DEGREE_FIELDS, GAIN_RANGES[name]
        ranges, full = "StabiliserGains' GAIN_RANGES", BALANCE_PREFIX + name
    else:
        deg, (lo_si, hi_si) = name in DEGREE_FIELDS, PARAM_RANGES[name]
        ranges, full = "GaitParams.PARAM_RANGES", name
    to_file = math.degrees if deg else float
    to_si = math.radians if deg else float
    unit = f"({ranges}" + (", deg)" if deg else ")")
    within = (to_file(lo_si), to_file(hi_si), unit)
    low = r.get("low", float, within=within)
    high = r.get("high", float, within=within)
    if not low < high:
        raise r.fail("high", f"must be above low ({_show(low)}), got {_show(high)}")
    start = r.get("start", float, None, within=(low, high, "(the bounds)"))
    r.finish()
    lo, hi = to_si(low), to_si(high)
    x0 = to_si(start) if start is not None else min(hi, max(lo, base))
    return Dimension(full, key, lo, hi, x0)


def load_space(path: str | Path = DEFAULT_SPACE) -> SearchSpace:
    """Load and validate a search-space file."""
    p = Path(path)
    return parse_space(_read_text(p, "search-space"), str(p))
