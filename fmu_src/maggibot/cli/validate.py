"""``maggibot validate FMU``: an FMU against the reference solver, through fmpy; exit 1 on failure."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..core.errors import UserError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "validate",
        help="run an FMU through fmpy against the reference solver and print the error table",
    )
    p.add_argument("fmu", type=Path, help="the FMU to check, e.g. build/MaggiRobot.fmu")
    p.add_argument("--step", type=float, default=0.01, help="communication step [s] (default 0.01)")
    p.add_argument("--random", type=int, default=3, help="number of random torque profiles (default 3)")
    p.add_argument("--seed", type=int, default=1, help="seed of the first random profile (default 1)")
    p.add_argument(
        "--interface", default="cs", help="how to run the FMU: cs (default) or another registered one"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..fmus.validation import ValidationError, validate

    if args.random < 0:
        raise UserError(f"--random {args.random}: must be >= 0")
    try:
        report = validate(args.fmu, args.interface, step=args.step, n_random=args.random, seed=args.seed)
    except ValidationError as exc:
        raise UserError(str(exc)) from None
    print(f"{report.fmu} ({report.interface}) against the reference solver: max abs error per output")
    print(report.table())
    return 0 if report.ok else 1


def stage_fmu(out: Path) -> None:
    """Demo stage: build MaggiRobot.fmu into ``out``, validate it, print the error table."""
    from ..fmus import build_fmu
    from ..fmus.validation import validate

    path = build_fmu(out)
    print(f"   wrote {path}")
    report = validate(path, "cs", n_random=2)
    print("\n".join("   " + line for line in report.table().splitlines()))
    if not report.ok:
        raise UserError(f"{path.name} failed its validation (see the table above)")
