"""``maggibot simulate [SCENARIO]``: a scenario through the FMU into an MCAP log for Foxglove."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from ..core.errors import UserError
from ..cosim.run import RunError, run_scenario
from ..cosim.scenario import load_scenario
from ..cosim.torque_sources import ScenarioError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "simulate",
        help="run a scenario (TOML; default: the paper's manoeuvre) through the FMU into build/<name>.mcap",
    )
    p.add_argument("scenario", nargs="?", type=Path, default=None, help="scenario TOML file (see examples/)")
    p.add_argument("--out", type=Path, default=None, help="log file (default build/<name>.mcap)")
    p.add_argument("--fmu", type=Path, default=None, help="use this FMU instead of the scenario's")
    p.add_argument("--build-dir", type=Path, default=Path("build"), help="where the default FMU is built")
    p.add_argument(
        "--flush-every",
        type=float,
        default=1.0,
        metavar="S",
        help="flush the log every S seconds of wall time (default 1)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary line")
    p.set_defaults(func=run)


def simulate(args: argparse.Namespace) -> tuple[int, Path | None]:
    """Run the command; returns (exit code, log path)."""
    if not args.flush_every > 0:
        raise UserError(f"--flush-every {args.flush_every}: must be > 0")
    try:
        sc = load_scenario(args.scenario, fmu=args.fmu)
        out = args.out if args.out is not None else args.build_dir / f"{sc.name}.mcap"
        res = run_scenario(
            sc,
            out,
            progress=not args.quiet and sys.stderr.isatty(),
            flush_interval=args.flush_every,
            build_dir=args.build_dir,
        )
    except (ScenarioError, RunError) as exc:
        raise UserError(str(exc)) from None
    for note in res.notes:
        print(f"maggibot simulate: note: {note}", file=sys.stderr)
    if not args.quiet:
        counts = sum(res.counts.values())
        if res.path is None:
            print(
                f"ran without a log (log_rate = 0): {res.status} at t={res.t_end:.6g} s, "
                f"{res.steps} steps, {res.wall_time:.2f} s"
            )
        else:
            print(
                f"wrote {res.path}: {res.status} at t={res.t_end:.6g} s, {res.steps} steps, "
                f"{res.samples} samples, {counts} messages, {res.wall_time:.2f} s"
            )
    if res.status == "interrupted":
        where = "the log is complete" if res.path is not None else "the run stopped"
        print(f"interrupted by {res.signal}; {where} up to t={res.t_end:.6g} s", file=sys.stderr)
        return 128 + int(signal.Signals[res.signal]), res.path
    return 0, res.path


def run(args: argparse.Namespace) -> int:
    return simulate(args)[0]


def stage_mcap(out: Path) -> None:
    """Demo stage: the paper's manoeuvre through the FMU into ``out/paper.mcap``."""
    from ..logs.writer import summarize

    res = run_scenario(load_scenario(None), out / "paper.mcap", build_dir=out)
    s = summarize(out / "paper.mcap")
    print(f"   wrote {res.path}: {s.message_count} messages on {len(s.topics)} topics, {res.wall_time:.2f} s")
    print("   open it in Foxglove and import the layout examples/foxglove_layout.json")
