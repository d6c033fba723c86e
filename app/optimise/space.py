"""Search spaces: which gait parameters the optimiser varies, and within which bounds.

A search-space file (TOML; the default is ``static/gaits/spaces/default.toml``)::

    description = "..."          # optional
    base = "default"             # preset the unsearched parameters (and the start) come from
    sigma = 0.25                 # CMA-ES initial step, as a fraction of each range (0 < s <= 1)

    [params.step_time]           # any GaitParams field, by its [gait] key (max_step_turn_deg)
    low = 0.16                   # bounds, in the key's unit
    high = 0.26
    # start = 0.20               # default: the base preset's value, clipped into the bounds

Every key is checked: unknown keys and parameters, bounds outside ``GaitParams.PARAM_RANGES``
(imported from sim/gait/params.py), low >= high, a start outside the bounds, an unknown base
preset each raise ``InvalidScenario`` naming the file, the line and the key; nothing is run.

Normalised coordinates
----------------------
CMA-ES works on u ∈ [0, 1]^n (one sigma fits every parameter): for parameter i with bounds
[lo_i, hi_i] (SI units), value_i = lo_i + u_i (hi_i − lo_i). ``decode(u)`` clips u into [0, 1]
first (cma's bound handling may hand back points a rounding error outside) and returns the base
preset's field values with the searched ones replaced: a dict ``GaitParams(**d)`` accepts, or
rejects with a ``GaitError`` for a combination (e.g. turn_foot_spacing < foot_spacing) that the
harness scores as infeasible. Checked: decode(encode(x)) == x to 1e-12 on the default space
(tests/test_optimise.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from app.errors import InvalidScenario
from app.presets import PRESET_DIR, list_presets
from app.scenario import (
    DEGREE_FIELDS,
    GAIT_FILE_KEYS,
    _find_line,
    _read_text,
    _Reader,
    _show,
    _toml,
    load_preset,
)
from sim.gait.params import PARAM_RANGES, GaitParams

DEFAULT_SPACE = PRESET_DIR / "spaces" / "default.toml"
#: Range of the initial step (fraction of each parameter's range).
SIGMA_RANGE = (1e-3, 1.0)


@dataclass(frozen=True)
class Dimension:
    """One searched ``GaitParams`` field: bounds and start in SI units; ``key`` as in files."""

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

    def x0(self) -> list[float]:
        """The start in normalised coordinates."""
        return [d.encode(d.start) for d in self.dims]

    def decode(self, u) -> dict:  # noqa: ANN001 - a sequence of floats
        """Field values of the gait at normalised point ``u`` (module docstring)."""
        values = {f.name: getattr(self.base, f.name) for f in fields(GaitParams)}
        for d, ui in zip(self.dims, np.asarray(u, dtype=float), strict=True):
            values[d.name] = d.decode(float(ui))
        return values

    def encode(self, gait: dict) -> list[float]:
        return [d.encode(gait[d.name]) for d in self.dims]


def parse_space(text: str, path: str = "<string>") -> SearchSpace:
    """Parse and validate a search-space file's ``text`` (``path`` names it in messages)."""
    doc = _toml(text, path)
    top = _Reader(path, text, doc, "", None)
    description = top.get("description", str, "")
    base_name = top.get("base", str, "default")
    if base_name not in list_presets():
        raise top.fail("base", f"unknown preset {_show(base_name)}; one of {list_presets()}")
    base = load_preset(base_name)
    sigma = top.get("sigma", float, 0.25, within=(*SIGMA_RANGE, "(fraction of each range)"))
    table = top.get("params", dict)
    top.finish()
    by_key = {k: n for n, k in GAIT_FILE_KEYS.items()}
    dims = []
    params = _Reader(path, text, table, "params", None)
    for key, spec in table.items():
        if not isinstance(spec, dict):
            raise params.fail(key, f"expected a table [params.{key}], got {_show(spec)}")
        sub = _Reader(path, text, spec, f"params.{key}", f"params.{key}")
        if key not in by_key:
            problem = f"unknown parameter {_show(key)}; one of {', '.join(by_key)}"
            raise InvalidScenario(path, f"params.{key}", problem, _find_line(sub, ""))
        dims.append(_dimension(sub, by_key[key], base))
    if not dims:
        raise top.fail("params", "at least one parameter to search is required")
    return SearchSpace(tuple(dims), base, base_name, sigma, path, description)


def _dimension(r: _Reader, name: str, base: GaitParams) -> Dimension:
    deg = name in DEGREE_FIELDS
    to_file = math.degrees if deg else float
    to_si = math.radians if deg else float
    lo_si, hi_si = PARAM_RANGES[name]
    unit = "(GaitParams.PARAM_RANGES" + (", deg)" if deg else ")")
    within = (to_file(lo_si), to_file(hi_si), unit)
    low = r.get("low", float, within=within)
    high = r.get("high", float, within=within)
    if not low < high:
        raise r.fail("high", f"must be above low ({_show(low)}), got {_show(high)}")
    start = r.get("start", float, None, within=(low, high, "(the bounds)"))
    r.finish()
    lo, hi = to_si(low), to_si(high)
    x0 = to_si(start) if start is not None else min(hi, max(lo, getattr(base, name)))
    return Dimension(name, GAIT_FILE_KEYS[name], lo, hi, x0)


def load_space(path: str | Path = DEFAULT_SPACE) -> SearchSpace:
    """Load and validate a search-space file."""
    p = Path(path)
    return parse_space(_read_text(p, "search-space"), str(p))
