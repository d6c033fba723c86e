"""``playground optimise``: CMA-ES (the ``cma`` package) over a search space, the population
evaluated in parallel through a backend.

One generation: ``es.ask()`` gives ``popsize`` points u in the normalised space
(app/optimise/space.py), each decoded to a gait; every (gait, course item) pair is one task of
``backend.map`` (harness.evaluate_item); a gait's cost is its course's total
(harness.course_cost) and ``es.tell(points, costs)`` updates the distribution. Before the first
generation the start gait is scored the same way (the "start" of the report), so that a run
says how far it improved.

Checkpoint and resume. After every generation ``checkpoint.pkl`` in the output folder holds the
pickled strategy (its sampler draws from its own ``numpy`` Generator, pickled with it), the
global ``numpy`` random state (which cma also reads) and the history; it is written to a
temporary file and renamed, so an interrupt never leaves half a checkpoint. ``resume=True``
continues from it up to ``generations`` in all; the run's settings (search space, course, mode,
population, seed) must match the checkpoint's. A resumed run gives the same numbers, bit for bit,
as an uninterrupted one (tests/test_optimise.py).

At the end: the best gait found (lowest cost over all generations) is written as the preset
``<preset_dir>/<name>.toml``, and ``report.json`` and ``convergence.png`` (best and median cost
per generation; the best gait's forward speed) go into the output folder.

Validation (``validate``: a second course). The end error of a fast physics walk changes by
decimetres with small changes of the walk, so the lowest training cost can be luck (measured:
CMA-ES's best on a course with one forward walk ended the unseen 4 m 19.1 cm off and 5 of 8
other forward walks more than 10 cm off, where its start ended all 8 within 10 cm). With a
validation course the candidates — the start and every gait that became the best so far, in
the order found — are played on it too, and the preset is the candidate with the lowest sum of
training and validation cost (the earliest on a tie); the report's ``validation`` lists every
candidate's two costs and the one chosen. It runs after the last generation, so a resumed run
validates exactly as an uninterrupted one. The balance switch
(``stabilise``, harness module docstring "Balance") is one of the settings: the report's
``settings.stabilise`` and the preset's header and description say whether the gait was tuned
with the stabiliser closing the loop or open loop.

Spread (``spread`` N > 1). Every item is played from N starts: the nominal one and N − 1
jittered by at most 1 mm / 1 mrad (harness module docstring, "Spread": physically the same
task), and a gait's cost is the mean of its N course costs, so that a gait whose turn ends
within 10° from one start and 90° short from the next scores as what it is (measured: the
shipped ``fast`` preset's unseen 540° from 3 of 8 starts). It costs N times the evaluations;
the validation course is played the same way.
"""

from __future__ import annotations

import json
import math
import os
import pickle
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from app.errors import InvalidArgument, NoWalkableGait
from app.optimise.backends import Backend
from app.optimise.harness import (
    COURSES,
    Evaluation,
    ItemResult,
    Measure,
    candidate_refusal,
    evaluate_item,
    split_candidate,
)
from app.optimise.space import BALANCE_PREFIX, SearchSpace
from app.outdir import make_dir
from app.presets import PRESET_DIR, PRESET_NAME, SHIPPED_PRESETS, preset_path, preset_text
from app.progress import on_terminal, terminal_bar
from sim.physics.world import MODES, Mode

CHECKPOINT = "checkpoint.pkl"
#: Accepted ranges of the run's sizes.
GENERATIONS_RANGE = (1, 10_000)
POPSIZE_RANGE = (2, 1_000)
SPREAD_RANGE = (1, 8)
SEED_RANGE = (1, 2**31 - 1)


class _Randn:
    """cma's ``randn(lam, N)`` from an own, picklable Generator (not numpy's global state)."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


@dataclass(frozen=True)
class Settings:
    """What a run optimises: checked once, compared on resume."""

    course: str
    mode: str
    popsize: int
    seed: int
    space_source: str
    dims: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]
    sigma: float
    #: balance stabiliser on in physics (harness module docstring, "Balance")
    stabilise: bool = True
    #: starts per item (module docstring, "Spread")
    spread: int = 1


@dataclass(frozen=True)
class Generation:
    """One generation's costs (population order) and the best gait so far."""

    index: int
    costs: tuple[float, ...]
    best_cost: float
    median_cost: float
    best_so_far: float
    best_gait: dict
    best_items: tuple[ItemResult, ...]

    spread: int = 1

    @property
    def best_speed(self) -> float:
        return Evaluation(self.best_items, self.spread).speed(Measure.FORWARD)


def _check_int(name: str, v: int, bounds: tuple[int, int]) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not bounds[0] <= v <= bounds[1]:
        raise InvalidArgument(f"{name} must be an integer in {bounds[0]}..{bounds[1]}, got {v!r}")
    return v


def settings_for(
    space: SearchSpace,
    course: str,
    mode: str,
    popsize: int,
    seed: int,
    *,
    stabilise: bool = True,
    spread: int = 1,
) -> Settings:
    if course not in COURSES:
        raise InvalidArgument(f"unknown course {course!r}; one of {', '.join(COURSES)}")
    if mode not in MODES:
        raise InvalidArgument(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    return Settings(
        course, mode, _check_int("popsize", popsize, POPSIZE_RANGE),
        _check_int("seed", seed, SEED_RANGE), space.source, tuple(d.name for d in space.dims),
        tuple((d.low, d.high) for d in space.dims), space.sigma, bool(stabilise),
        _check_int("spread", spread, SPREAD_RANGE),
    )  # fmt: skip


def evaluate_gaits(
    gaits: list[dict], settings: Settings, backend: Backend, on_done=None
) -> list[Evaluation]:
    """Each gait over the settings' course from ``settings.spread`` starts, all (gait, item,
    start) tasks through ``backend`` at once."""
    course = COURSES[settings.course]
    s = settings
    tasks = [
        (item, g, s.mode, s.seed, s.stabilise, k)
        for g in gaits
        for item in course
        for k in range(s.spread)
    ]
    results = backend.map(evaluate_item, tasks, on_done=on_done)
    n = len(course) * s.spread
    return [
        Evaluation(tuple(results[k * n : (k + 1) * n]), spread=s.spread) for k in range(len(gaits))
    ]


class _State:
    """The strategy, the history and the best gait: what a checkpoint holds."""

    def __init__(self, settings: Settings, space: SearchSpace) -> None:
        import cma

        self.settings = settings
        opts = {
            "bounds": [0.0, 1.0],
            "seed": settings.seed,
            "popsize": settings.popsize,
            "randn": _Randn(settings.seed),
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
        }
        self.es = cma.CMAEvolutionStrategy(space.x0(), space.sigma, opts)
        self.history: list[Generation] = []
        self.start: Evaluation | None = None
        self.best: tuple[float, dict, tuple[ItemResult, ...]] | None = None

    def save(self, folder: Path) -> None:
        tmp = folder / (CHECKPOINT + ".tmp")
        with open(tmp, "wb") as f:
            # cma seeds and may read numpy's global generator besides its own sampler
            pickle.dump({"state": self, "numpy": np.random.get_state()}, f)  # noqa: NPY002
        os.replace(tmp, folder / CHECKPOINT)

    @staticmethod
    def load(folder: Path, settings: Settings) -> _State:
        p = folder / CHECKPOINT
        if not p.is_file():
            raise InvalidArgument(f"--resume: no checkpoint {p}")
        try:
            with open(p, "rb") as f:
                saved = pickle.load(f)  # noqa: S301 - the run's own file
            state = saved["state"]
        except (OSError, pickle.UnpicklingError, EOFError, KeyError, AttributeError) as e:
            raise InvalidArgument(f"--resume: cannot read {p}: {e}") from None
        if state.settings != settings:
            raise InvalidArgument(
                f"--resume: {p} was made with other settings ({state.settings}); "
                "use the same search space, course, mode, population, seed, balance switch and "
                "spread"
            )
        np.random.set_state(saved["numpy"])  # noqa: NPY002 - see save()
        return state


def _bar(gen: int, total: int, done: int, tasks: int, *, best: float, speed: float) -> str:
    """A generation's line in a log: ``done`` of ``tasks`` evaluations, the best so far."""
    k = int(20 * done / tasks) if tasks else 20
    return f"gen {gen:3d}/{total} [{'#' * k}{'.' * (20 - k)}] {_best(best, speed)}"


def _best(best: float, speed: float) -> str:
    sp = "  -  " if math.isnan(speed) else f"{speed:.3f}"
    return f"best cost {best:8.3f} s  best speed {sp} m/s"


class _Progress:
    """Progress of the search: a tqdm bar per generation on a terminal, and in any case one
    line per finished generation and per message."""

    def __init__(self) -> None:
        self.tty = on_terminal()
        self._bar = None

    def update(
        self, gen: int, total: int, *, done: int, tasks: int, best: float, speed: float
    ) -> None:
        if not self.tty:
            return
        if self._bar is None:
            self._bar = terminal_bar(total=tasks, desc=f"gen {gen:3d}/{total}", leave=False,
                                     bar_format="{desc} [{bar:20}]{postfix}")  # fmt: skip
        self._bar.set_postfix_str(_best(best, speed), refresh=False)
        self._bar.n = done
        self._bar.refresh()

    def line(self, text: str) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        print(text, flush=True)


def _generation(
    state: _State, space: SearchSpace, backend: Backend, total: int, show: _Progress
) -> None:
    """Ask, evaluate, tell; record the generation and the best gait so far."""
    g = len(state.history) + 1
    s = state.settings
    tasks = s.popsize * len(COURSES[s.course]) * s.spread
    best_cost = state.best[0]
    best_speed = Evaluation(state.best[2], s.spread).speed(Measure.FORWARD)
    done = 0

    def tick(_i: int, _r: ItemResult) -> None:
        nonlocal done
        done += 1
        show.update(g, total, done=done, tasks=tasks, best=best_cost, speed=best_speed)

    points = state.es.ask()
    gaits = [space.decode(u) for u in points]
    evals = evaluate_gaits(gaits, state.settings, backend, on_done=tick)
    costs = [e.cost for e in evals]
    state.es.tell(points, costs)
    k = int(np.argmin(costs))
    if costs[k] < state.best[0]:
        state.best = (costs[k], gaits[k], evals[k].items)
    cost, gait, items = state.best
    h = Generation(g, tuple(costs), costs[k], float(np.median(costs)), cost, gait, items, s.spread)
    state.history.append(h)
    show.line(_bar(g, total, tasks, tasks, best=cost, speed=h.best_speed))


def optimise(
    space: SearchSpace,
    backend: Backend,
    out: Path,
    *,
    name: str,
    course: str = "train",
    mode: str = Mode.PHYSICS,
    generations: int = 20,
    popsize: int = 10,
    seed: int = 1,
    resume: bool = False,
    preset_dir: Path = PRESET_DIR,
    stabilise: bool = True,
    validate: str | None = None,
    spread: int = 1,
) -> dict:
    """Run CMA-ES (module docstring); returns the report it writes. Everything is checked before
    anything is written. ``validate``: the course that chooses the preset among the candidates
    (module docstring, "Validation"); None writes the best gait found. ``spread``: starts per
    item (module docstring, "Spread")."""
    settings = settings_for(space, course, mode, popsize, seed, stabilise=stabilise, spread=spread)
    if validate is not None and validate not in COURSES:
        names = ", ".join(COURSES)
        raise InvalidArgument(f"unknown validation course {validate!r}; one of {names}")
    generations = _check_int("generations", generations, GENERATIONS_RANGE)
    if not PRESET_NAME.fullmatch(name):
        raise InvalidArgument(f"preset name must match {PRESET_NAME.pattern}, got {name[:40]!r}")
    if name in SHIPPED_PRESETS and Path(preset_dir).resolve() == PRESET_DIR:
        raise InvalidArgument(
            f"--name {name} is a shipped preset ({preset_path(name)}): choose another name, "
            "or write it with --preset-dir elsewhere"
        )
    if not resume and (refusal := candidate_refusal(space.decode(space.x0()))) is not None:
        raise InvalidArgument(
            f"the search space's start ({space.source}) is a gait the session refuses: "
            f"{refusal}; move its start values inside what the legs reach"
        )
    make_dir(preset_dir, "--preset-dir", keep=False)  # written last: only probed now
    state = _State.load(out, settings) if resume else _State(settings, space)  # before --out
    make_dir(out, "--out")
    show = _Progress()
    gains = [d.name for d in space.dims if d.name.startswith(BALANCE_PREFIX)]
    if gains and settings.mode != Mode.PHYSICS:  # accepted, but nothing can score them
        show.line(
            f"note: {', '.join(gains)} change nothing in kinematic mode (no stabiliser): "
            "their costs tie; search them in physics"
        )
    if state.start is None:
        x0 = space.decode(space.x0())
        state.start = evaluate_gaits([x0], settings, backend)[0]
        state.best = (state.start.cost, x0, state.start.items)
        speed = state.start.speed(Measure.FORWARD)
        show.line(f"start cost {state.start.cost:.3f} s, forward speed {speed:.3f} m/s")
    while len(state.history) < generations and not state.es.stop():
        _generation(state, space, backend, generations, show)
        state.save(out)
    if state.es.stop() and len(state.history) < generations:  # cma's own termination criteria
        show.line(
            f"CMA-ES stopped after {len(state.history)} of {generations} generations: "
            + ", ".join(f"{k} {v}" for k, v in _stopped(state).items())
        )
    chosen = None
    if validate is not None:
        chosen = _validation(state, space, validate, backend, show)
    return _finish(state, space, out, name, preset_dir=preset_dir, chosen=chosen)


def _validation(
    state: _State, space: SearchSpace, course: str, backend: Backend, show: _Progress
) -> dict:
    """Play the candidates on ``course`` and choose the preset (module docstring)."""
    cands = [("start", space.decode(space.x0()), state.start.cost, state.start.items)]
    for h in state.history:
        if h.best_gait != cands[-1][1]:
            cands.append((f"generation {h.index}", h.best_gait, h.best_so_far, h.best_items))
    vset = replace(state.settings, course=course)
    evals = evaluate_gaits([c[1] for c in cands], vset, backend)
    rows = [
        {"source": src, "train_cost": cost, "validation_cost": e.cost, "total": cost + e.cost}
        for (src, _g, cost, _i), e in zip(cands, evals, strict=True)
    ]
    k = min(range(len(rows)), key=lambda i: (rows[i]["total"], i))
    show.line(
        f"validation on {course!r}: {len(rows)} candidates, chose {rows[k]['source']} "
        f"(train {rows[k]['train_cost']:.3f} s + validation {rows[k]['validation_cost']:.3f} s)"
    )
    src, gait, cost, items = cands[k]
    return {
        "course": course,
        "candidates": rows,
        "chosen": src,
        "gait": gait,
        "train_items": items,
        "validation_items": evals[k].items,
    }


def _stopped(state: _State) -> dict:
    """cma's termination criteria the strategy has met, as JSON values."""
    return {
        str(k): v if isinstance(v, (int, float)) else str(v) for k, v in state.es.stop().items()
    }


def _finish(
    state: _State,
    space: SearchSpace,
    out: Path,
    name: str,
    *,
    preset_dir: Path,
    chosen: dict | None = None,
) -> dict:
    from app.optimise.report import convergence_plot
    from sim.gait.params import GaitParams

    cost, gait, items = state.best
    s = state.settings
    report = {
        "preset": name,
        "settings": asdict(s),
        "start": {"cost": state.start.cost, "items": [asdict(r) for r in state.start.items]},
        "best": {
            "cost": cost,
            "gait": gait,
            "items": [asdict(r) for r in items],
            "forward_speed": Evaluation(items, s.spread).speed(Measure.FORWARD),
            "turn_speed": Evaluation(items, s.spread).speed(Measure.TURN),
        },
        # cma's termination criteria met before the last generation ({} if none): e.g.
        # {"tolfun": 1e-11} when every cost of the last generations tied
        "stopped": _stopped(state),
        "generations": [
            {
                "index": h.index,
                "costs": list(h.costs),
                "best": h.best_cost,
                "median": h.median_cost,
                "best_so_far": h.best_so_far,
                "best_speed": h.best_speed,
            }
            for h in state.history
        ],  # fmt: skip
    }
    loop = balance_label(s)
    head = (
        f"Written by `playground optimise` (CMA-ES, {len(state.history)} generations of "
        f"{s.popsize}, course {s.course!r} in {s.mode}, {loop}, seed {s.seed}, "
        f"space {s.space_source}" + (f", each item from {s.spread} starts" if s.spread > 1 else "")
    )
    if chosen is None:
        comment = (
            f"{head}).\nCost {cost:.3f} s (start {state.start.cost:.3f} s); "
            f"report: {out / 'report.json'}"
        )
    else:
        row = next(r for r in chosen["candidates"] if r["source"] == chosen["chosen"])
        report["validation"] = {
            "course": chosen["course"],
            "candidates": chosen["candidates"],
            "chosen": chosen["chosen"],
            "gait": chosen["gait"],
            "train_items": [asdict(r) for r in chosen["train_items"]],
            "validation_items": [asdict(r) for r in chosen["validation_items"]],
        }
        comment = (
            f"{head}, validated on {chosen['course']!r}).\n"
            f"Chosen among {len(chosen['candidates'])} candidates (the start and each new best):"
            f" {chosen['chosen']}, cost {row['train_cost']:.3f} s + validation "
            f"{row['validation_cost']:.3f} s (start {state.start.cost:.3f} s, best found "
            f"{cost:.3f} s); report: {out / 'report.json'}"
        )
        gait, items = chosen["gait"], chosen["train_items"]
    best = Evaluation(items, s.spread)
    fwd, turn = best.speed(Measure.FORWARD), best.speed(Measure.TURN)
    desc = (
        f"CMA-ES on the {s.course} course ({s.mode}, {loop}"
        + (f", validated on {chosen['course']}" if chosen is not None else "")
        + f"): forward {fwd:.3f} m/s, turn {turn:.2f} rad/s"
    )
    values, balance = split_candidate(gait)
    refusal = candidate_refusal(gait)
    # the preset, the plot, then the report naming the preset: a run interrupted in between
    # left a report.json that named a preset never written
    report["preset_file"] = None if refusal is not None else str(preset_path(name, preset_dir))
    if refusal is None:
        text = preset_text(GaitParams(**values), desc, comment, balance=balance)
        Path(preset_dir).mkdir(parents=True, exist_ok=True)
        preset_path(name, preset_dir).write_text(text)
    convergence_plot(out / "convergence.png", state.history, state.start.cost)
    (out / "report.json").write_text(json.dumps(_json_safe(report), indent=2) + "\n")
    if refusal is not None:  # every candidate was refused: the session could not walk it
        raise NoWalkableGait(
            f"no gait the session accepts was found ({refusal}): {preset_path(name, preset_dir)} "
            f"not written; report: {out / 'report.json'}"
        )
    return report


def balance_label(s: Settings) -> str:
    """How a run's items were balanced, in words (presets and reports say it)."""
    if s.mode != Mode.PHYSICS:
        return "no balance in kinematic mode"
    return "stabiliser on" if s.stabilise else "open loop"


def _json_safe(v):  # noqa: ANN001, ANN202 - JSON values
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    return v
