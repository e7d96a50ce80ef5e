"""``maggibot validate FMU``: an FMU against the reference solver, through fmpy; exit 1 on failure."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..core.errors import UserError
from .options import nonneg_int, positive_float

#: The interfaces of :data:`maggibot.fmus.validation.RUNNERS` (a test keeps the two equal; written
#: here so that ``--help`` does not import numpy and scipy).
INTERFACES = ("cs", "me")


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "validate",
        help="run an FMU through fmpy against the reference solver and print the error table",
    )
    p.add_argument("fmu", type=Path, help="the FMU to check, e.g. build/MaggiRobot.fmu")
    p.add_argument(
        "--dt", "--step", dest="dt", type=positive_float, default=0.01, metavar="S",
        help="communication step [s] (alias --step)",
    )  # fmt: skip
    p.add_argument(
        "--random", type=nonneg_int, default=3, metavar="N", help="number of random torque profiles"
    )
    p.add_argument("--seed", type=int, default=1, help="seed of the first random profile")
    p.add_argument(
        "--interface",
        choices=INTERFACES,
        default="cs",
        help="how to run the FMU: cs = Co-Simulation (its own fmi2DoStep), "
        "me = Model Exchange integrated by scipy's DOP853",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..fmus.validation import ValidationError, validate

    try:
        report = validate(args.fmu, args.interface, step=args.dt, n_random=args.random, seed=args.seed)
    except ValidationError as exc:
        raise UserError(str(exc)) from None
    print(f"{report.fmu} ({report.interface}) against the reference solver: max abs error per output")
    print(report.table())
    return 0 if report.ok else 1
