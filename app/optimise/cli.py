"""``playground optimise``: its arguments and the run (app/optimise/cmaes.py does the work).

Bad input (a search-space file, a course, a size, an unreachable Ray address) is one line on
stderr and exit status 2, before anything is written. SIGINT or SIGTERM stops the workers (or
cancels the Ray tasks and shuts a local Ray down), prints one line and exits 128 + the signal
number; the last checkpoint stays, so ``--resume`` continues from it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from app.optimise.cmaes import GENERATIONS_RANGE, POPSIZE_RANGE, SEED_RANGE, SPREAD_RANGE
from app.optimise.harness import COURSES
from app.optimise.space import DEFAULT_SPACE
from app.outdir import folder_arg
from app.presets import PRESET_DIR
from sim.physics.world import MODES, Mode


def add_arguments(p: argparse.ArgumentParser, int_in) -> None:  # noqa: ANN001 - cli._int_in
    p.add_argument("--space", default=str(DEFAULT_SPACE), help="search-space TOML file")
    p.add_argument("--course", choices=tuple(COURSES), default="train")
    p.add_argument("--mode", choices=MODES, default=Mode.PHYSICS)
    p.add_argument("--generations", type=int_in(*GENERATIONS_RANGE), default=20)
    p.add_argument("--popsize", type=int_in(*POPSIZE_RANGE), default=10)
    p.add_argument("--seed", type=int_in(*SEED_RANGE), default=1)
    p.add_argument("--name", default="optimised", help="preset to write: <preset-dir>/<name>.toml")
    p.add_argument(
        "--preset-dir",
        type=folder_arg,
        default=str(PRESET_DIR),
        help="folder of the preset written",
    )
    p.add_argument(
        "--out",
        type=folder_arg,
        default="out/optimise",
        help="checkpoint, report.json, convergence.png",
    )
    p.add_argument("--resume", action="store_true", help="continue from --out's checkpoint")
    p.add_argument("--workers", type=int_in(1, 64), default=None, help="processes or Ray CPUs")
    p.add_argument(
        "--validate",
        choices=tuple(COURSES),
        default=None,
        help="a second course that chooses the preset among the start and each new best",
    )
    p.add_argument(
        "--spread",
        type=int_in(*SPREAD_RANGE),
        default=1,
        help="play every item from this many starts (the nominal one and ones jittered by "
        "<= 1 mm): the cost is their mean, so a lucky start scores no better than its gait",
    )
    p.add_argument(
        "--open-loop",
        action="store_true",
        help="physics walks without the balance stabiliser (default: on, as the session walks)",
    )


def run_optimise(args: argparse.Namespace) -> int:
    from app.errors import Interrupted, NoWalkableGait, WorkerLost
    from app.optimise.backends import interruptible, make_backend
    from app.optimise.cmaes import optimise
    from app.optimise.space import load_space

    space = load_space(args.space)  # InvalidScenario: cli.main prints it, exit 2
    try:
        with interruptible():
            backend = make_backend(args.backend, workers=args.workers, address=args.address)
            try:
                report = optimise(
                    space, backend, Path(args.out), name=args.name, course=args.course,
                    mode=args.mode, generations=args.generations, popsize=args.popsize,
                    seed=args.seed, resume=args.resume, preset_dir=Path(args.preset_dir),
                    stabilise=not args.open_loop, validate=args.validate, spread=args.spread,
                )  # fmt: skip
            finally:
                backend.close()
    except Interrupted as e:
        from app.optimise.cmaes import CHECKPOINT

        kept = (Path(args.out) / CHECKPOINT).exists()
        tail = "checkpoint kept" if kept else "no generation finished, nothing to resume"
        print(f"\ninterrupted by {e}: workers stopped, {tail}", file=sys.stderr)
        return 128 + e.signum
    except NoWalkableGait as e:
        print(f"playground optimise: {e}", file=sys.stderr)
        return 1
    except WorkerLost as e:
        from app.optimise.cmaes import CHECKPOINT

        kept = (Path(args.out) / CHECKPOINT).exists()
        tail = "the last finished generation is checkpointed (--resume goes on from it)"
        print(f"playground optimise: {e}; {tail if kept else 'no generation finished'}",
              file=sys.stderr)  # fmt: skip
        return 1
    best = report["best"]
    print(
        f"best cost {best['cost']:.3f} s (start {report['start']['cost']:.3f} s), forward "
        f"{best['forward_speed']:.3f} m/s, turn {best['turn_speed']:.3f} rad/s"
    )
    if "validation" in report:
        v = report["validation"]
        print(f"chosen: {v['chosen']} (lowest train + validation cost on {v['course']!r})")
    print(f"preset: {Path(args.preset_dir) / (args.name + '.toml')}")
    print(f"report: {Path(args.out) / 'report.json'}, plot: {Path(args.out) / 'convergence.png'}")
    return 0
