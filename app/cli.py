"""The ``playground`` command: serve the browser UI, run scenarios headless, bench, figures."""

from __future__ import annotations

import argparse
import os
import socket
import sys
from pathlib import Path

from app.bench import PARTS
from app.errors import AppError, Interrupted
from app.outdir import folder_arg, nonempty_arg
from app.presets import FAST_PRESET


def _bindable(host: str) -> str | None:
    """Why ``host`` cannot be listened on, or None. (viser retries the next port for ever when
    the address itself cannot be bound.)"""
    try:
        family, kind, _, _, address = socket.getaddrinfo(host, 0, type=socket.SOCK_STREAM)[0]
        with socket.socket(family, kind) as s:
            s.bind(address)
    except OSError as e:
        return str(e)
    return None


def _serve(args: argparse.Namespace) -> int:
    import threading

    from app.stopping import stop_on_signals

    problem = _bindable(args.host)
    if problem is not None:
        print(f"playground: cannot listen on {args.host}: {problem}", file=sys.stderr)
        return 2
    stop = threading.Event()
    with stop_on_signals(stop):  # before the heavy imports: a Ctrl-C there was swallowed
        from app.ui.server import serve

        if stop.is_set():
            print("playground: stopped while starting", flush=True)
            return 0
        serve(
            host=args.host, port=args.port, scenario=args.scenario, mode=args.mode,
            block=True, stop=stop,
        )  # fmt: skip
    return 0


def _run(args: argparse.Namespace) -> int:
    from app.runner import run_scenarios

    return run_scenarios(
        args.scenarios,
        out=Path(args.out),
        mode=args.mode,
        workers=args.workers,
        backend=args.backend,
        address=args.address,
        preset=args.preset,
    )


def _optimise(args: argparse.Namespace) -> int:
    from app.optimise.cli import run_optimise

    return run_optimise(args)


def _bench(args: argparse.Namespace) -> int:
    from app.bench import run_bench
    from app.optimise.backends import interruptible

    # SIGTERM as SIGINT: the bench's pools and servers stop on the way out (SIGTERM's default
    # left their worker processes running, orphaned)
    with interruptible():
        return run_bench(args.parts, out=Path(args.out), sweep=args.sweep, preset=args.preset)


def _figures(args: argparse.Namespace) -> int:
    from app.outdir import make_dir
    from sim.gait.bench import write_paper_figures

    for p in write_paper_figures(make_dir(args.out, "--out")):
        print(p)
    return 0


def _scenarios(_args: argparse.Namespace) -> int:
    from app.scenario import list_scenarios, load_scenario

    for name in list_scenarios():
        sc = load_scenario(name)
        print(f"{name:28s} {sc.description}")
    return 0


def _int_in(lo: int, hi: int):  # noqa: ANN202 - an argparse type
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text[:20]!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"must be within {lo}..{hi}, got {v}")
        return v

    return parse


def _backend_args(p: argparse.ArgumentParser) -> None:
    from app.optimise.backends import BackendKind

    p.add_argument(
        "--backend",
        choices=tuple(BackendKind),
        default=BackendKind.LOCAL,
        help="local process pool (default) or Ray (pip install -e '.[cluster]')",
    )
    p.add_argument(
        "--address",
        default=None,
        help="with --backend ray: host:port of a running Ray cluster (default: start a local one)",
    )


def build_parser() -> argparse.ArgumentParser:
    from sim.physics.world import MODES

    ap = argparse.ArgumentParser(
        prog="playground",
        description="Humanoid path-planning playground: OMPL + 3D-LIP walking + NAO in PyBullet.",
    )
    sub = ap.add_subparsers(dest="command")

    s = sub.add_parser("serve", help="start the browser playground (the default command)")
    s.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    s.add_argument("--port", type=_int_in(0, 65535), default=8080)
    s.add_argument(
        "--scenario",
        type=nonempty_arg("a scenario name or file"),
        default=None,
        help="shipped scenario name or a .toml path",
    )  # an empty value is refused: it served the default scenario
    s.add_argument(
        "--mode", choices=MODES, default=None, help="start in this mode (default: the scenario's)"
    )
    s.set_defaults(func=_serve)

    r = sub.add_parser("run", help="play TOML scenarios headless and write metrics and figures")
    r.add_argument("scenarios", nargs="+", help="scenario names or .toml paths ('all' for all)")
    r.add_argument("--out", type=folder_arg, default="out", help="output directory (default ./out)")
    r.add_argument(
        "--mode",
        choices=MODES,
        default=None,
        help="play every scenario in this mode (default: each file's)",
    )
    r.add_argument(
        "--workers", type=_int_in(1, 64), default=None, help="parallel processes (1..64)"
    )
    r.add_argument("--preset", default=None, help="walk every scenario with this gait preset")
    _backend_args(r)
    r.set_defaults(func=_run)

    o = sub.add_parser("optimise", help="tune a gait with CMA-ES and write it as a preset")
    from app.optimise.cli import add_arguments

    add_arguments(o, _int_in)
    _backend_args(o)
    o.set_defaults(func=_optimise)

    b = sub.add_parser("bench", help="benchmarks: " + ", ".join(PARTS))
    b.add_argument("parts", nargs="*", default=["all"], help="any of " + " ".join(PARTS) + " all")
    b.add_argument("--out", type=folder_arg, default="out/bench", help="directory for figures")
    b.add_argument("--sweep", action="store_true", help="physics: rerun the gait-speed sweep")
    b.add_argument(
        "--preset", default=None, help=f"optimise: the gait preset to check (default {FAST_PRESET})"
    )
    b.set_defaults(func=_bench)

    f = sub.add_parser("figures", help="regenerate the paper's figures 3, 4, 5 (pure gait)")
    f.add_argument("--out", type=folder_arg, default="out/figures")
    f.set_defaults(func=_figures)

    sc = sub.add_parser("scenarios", help="list the shipped scenarios")
    sc.set_defaults(func=_scenarios)
    return ap


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ap = build_parser()
    if not argv or argv[0].startswith("--") and argv[0] not in ("--help", "-h"):
        argv = ["serve", *argv]
    args = ap.parse_args(argv)
    if args.command is None:
        args = ap.parse_args(["serve"])
    try:
        return int(args.func(args) or 0)
    except AppError as e:  # a bad scenario file or command: one line, no traceback
        print(f"playground: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except Interrupted as e:  # SIGINT or SIGTERM inside an ``interruptible()`` block
        print(f"playground: interrupted by {e}", file=sys.stderr)
        return 128 + e.signum
    except BrokenPipeError:  # the reader left (``playground scenarios | head``): say nothing more
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no flush error at exit
        return 141


if __name__ == "__main__":
    sys.exit(main())
