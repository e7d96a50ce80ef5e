"""Options shared by several commands: value types, the robot's parameters and the manoeuvre.

Nothing here imports numpy or scipy: ``maggibot --help`` builds every command's parser.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from ..core.params import ROLLING_MODELS, Params, params_from_mapping, parse_assignment

if TYPE_CHECKING:
    from ..numerics.manoeuvre import Manoeuvre

#: The paper's manoeuvre settings (the defaults of :class:`maggibot.numerics.manoeuvre.Manoeuvre`;
#: a test checks they agree, so ``--help`` need not import scipy to show them).
MANOEUVRE_DEFAULTS = {"vA": 0.3, "R": 2.0, "turn_deg": 90.0, "direction": "left"}
DIRECTIONS = ("left", "right")
#: Sampling step of the converse problem's output [s].
DEFAULT_DT = 0.01


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    v = _number(text)
    if not (math.isfinite(v) and v > 0.0):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a finite number > 0")
    return v


def nonneg_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    v = _number(text)
    if not (math.isfinite(v) and v >= 0.0):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a finite number >= 0")
    return v


def _integer(minimum: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if v < minimum:
            raise argparse.ArgumentTypeError(f"{text!r}: must be >= {minimum}")
        return v

    parse.__name__ = f"integer >= {minimum}"
    return parse


nonneg_int = _integer(0)
positive_int = _integer(1)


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
        choices=ROLLING_MODELS,
        default=None,
        help=f"rolling-resistance model (default {default})",
    )
    p.set_defaults(rolling_default=default_rolling)  # applied unless --rolling or --param rolling_model


def add_manoeuvre_options(p: argparse.ArgumentParser) -> None:
    """The manoeuvre's main settings and the sampling step ``--dt``."""
    g = p.add_argument_group("manoeuvre")
    d = MANOEUVRE_DEFAULTS
    g.add_argument(
        "--speed", "--v", dest="speed", type=positive_float, default=d["vA"], metavar="M/S",
        help="cruise speed vA [m/s] (alias --v)",
    )  # fmt: skip
    g.add_argument(
        "--radius", "--R", dest="radius", type=positive_float, default=d["R"], metavar="M",
        help="arc radius R [m] (alias --R)",
    )  # fmt: skip
    g.add_argument(
        "--turn-deg", type=nonneg_float, default=d["turn_deg"], metavar="DEG", help="turn angle [deg]"
    )
    g.add_argument("--direction", choices=DIRECTIONS, default=d["direction"], help="turn direction")
    g.add_argument(
        "--dt", type=positive_float, default=DEFAULT_DT, metavar="S", help="sample interval of the output [s]"
    )


def params_from_args(args: argparse.Namespace) -> Params:
    values = dict(parse_assignment(a) for a in args.param)
    if args.rolling is not None:
        values["rolling_model"] = args.rolling
    elif "rolling_model" not in values and getattr(args, "rolling_default", None) is not None:
        values["rolling_model"] = args.rolling_default
    return params_from_mapping(values)


def manoeuvre_from_args(args: argparse.Namespace) -> Manoeuvre:
    from ..numerics.manoeuvre import Manoeuvre

    return Manoeuvre(vA=args.speed, R=args.radius, turn_deg=args.turn_deg, direction=args.direction)
