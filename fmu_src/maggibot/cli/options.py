"""Options shared by several commands: the robot's parameters and the manoeuvre."""

from __future__ import annotations

import argparse

from ..core.params import Params, params_from_mapping, parse_assignment
from ..numerics.manoeuvre import Manoeuvre


def add_model_options(p: argparse.ArgumentParser, default_rolling: str | None = None) -> None:
    """--param NAME=VALUE (repeatable) and --rolling paper|smooth.

    ``default_rolling``: the command's rolling model when --rolling is not given (None: the
    library's default, smooth); ``maggibot paper`` and ``maggibot torques`` reproduce the paper.
    """
    g = p.add_argument_group("robot")
    g.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="set a parameter (SI units), e.g. --param m4=6.0; repeatable",
    )
    default = default_rolling or Params().rolling_model
    g.add_argument(
        "--rolling",
        choices=("paper", "smooth"),
        default=default_rolling,
        help=f"rolling-resistance model (default {default})",
    )


def add_manoeuvre_options(p: argparse.ArgumentParser) -> None:
    """The manoeuvre's main settings."""
    g = p.add_argument_group("manoeuvre")
    d = Manoeuvre()
    g.add_argument("--v", type=float, default=d.vA, help=f"cruise speed vA [m/s] (default {d.vA})")
    g.add_argument("--R", type=float, default=d.R, help=f"arc radius [m] (default {d.R})")
    g.add_argument(
        "--turn-deg", type=float, default=d.turn_deg, help=f"turn angle [deg] (default {d.turn_deg})"
    )
    g.add_argument("--direction", choices=("left", "right"), default=d.direction, help="turn direction")
    g.add_argument("--dt", type=float, default=0.01, help="sample interval of the output [s] (default 0.01)")


def params_from_args(args: argparse.Namespace) -> Params:
    values = dict(parse_assignment(a) for a in args.param)
    if args.rolling is not None:
        values["rolling_model"] = args.rolling
    return params_from_mapping(values)


def manoeuvre_from_args(args: argparse.Namespace) -> Manoeuvre:
    return Manoeuvre(vA=args.v, R=args.R, turn_deg=args.turn_deg, direction=args.direction)
