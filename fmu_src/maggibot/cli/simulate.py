"""``maggibot simulate [SCENARIO]``: a scenario through the FMU into an MCAP log for Foxglove."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..core.errors import UserError
from ..logs.live import DEFAULT_PORT
from .options import positive_float


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "simulate",
        help="run a scenario (TOML; default: the paper's manoeuvre) through the FMU into build/<name>.mcap",
    )
    p.add_argument("scenario", nargs="?", type=Path, default=None, help="scenario TOML file (see examples/)")
    p.add_argument(
        "--out", type=Path, default=None, metavar="FILE", help="log file (default: <build-dir>/<name>.mcap)"
    )
    p.add_argument(
        "--fmu", type=Path, default=None, metavar="FILE", help="use this FMU instead of the scenario's"
    )
    p.add_argument(
        "--build-dir", type=Path, default=Path("build"), metavar="DIR", help="where the default FMU is built"
    )
    p.add_argument(
        "--flush-every",
        type=positive_float,
        default=1.0,
        metavar="S",
        help="flush the log every S seconds of wall time",
    )
    p.add_argument(
        "--live",
        action="store_true",
        help="also serve the run live to Foxglove (ws://127.0.0.1:PORT; needs 'maggibot[live]')",
    )
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help="port of --live")
    p.add_argument(
        "--realtime",
        type=float,
        default=None,
        metavar="F",
        help="pace the run at F x real time (default 1 with --live, else 0 = as fast as possible)",
    )
    p.add_argument(
        "--time-origin",
        choices=("sim", "wall"),
        default="sim",
        help="log time = simulation time (sim, default) or plus the wall-clock start (wall)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary line")
    p.set_defaults(func=run)


def simulate(args: argparse.Namespace) -> tuple[int, Path | None]:
    """Run the command; returns (exit code, log path)."""
    from ..cosim.run import RunError, run_scenario
    from ..cosim.scenario import load_scenario
    from ..cosim.torque_sources import ScenarioError

    if not 0 <= args.port <= 65535:
        raise UserError(f"--port {args.port}: must be 0..65535")
    realtime = args.realtime if args.realtime is not None else (1.0 if args.live else 0.0)

    def on_live(port: int) -> None:
        pace = f"{realtime:g} x real time" if realtime else "as fast as possible"
        print(
            f"live: ws://127.0.0.1:{port} (Foxglove: Open connection -> Foxglove WebSocket), {pace}",
            file=sys.stderr,
            flush=True,
        )

    try:
        sc = load_scenario(args.scenario, fmu=args.fmu)
        out = args.out if args.out is not None else args.build_dir / f"{sc.name}.mcap"
        res = run_scenario(
            sc,
            out,
            progress=not args.quiet and sys.stderr.isatty(),
            flush_interval=args.flush_every,
            build_dir=args.build_dir,
            live=args.port if args.live else None,
            on_live=on_live,
            realtime=realtime,
            time_origin=args.time_origin,
        )
    except (ScenarioError, RunError) as exc:
        raise UserError(str(exc)) from None
    if not args.quiet:
        for text in res.slips:
            print(f"warning: {text}", file=sys.stderr)
        counts = sum(res.counts.values())
        print(
            f"wrote {res.path}: {res.status} at t={res.t_end:.6g} s, {res.steps} steps, "
            f"{res.samples} samples, {counts} messages, {res.wall_time:.2f} s"
        )
    if res.status == "interrupted":
        print(f"interrupted by {res.signal}; the log is complete up to t={res.t_end:.6g} s", file=sys.stderr)
        return (130 if res.signal == "SIGINT" else 143), res.path
    return 0, res.path


def run(args: argparse.Namespace) -> int:
    return simulate(args)[0]
