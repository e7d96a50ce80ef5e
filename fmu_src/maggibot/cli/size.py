"""``maggibot size``: motor sizing from the converse problem (table, JSON, torque-speed plot)."""

from __future__ import annotations

import argparse
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

from ..core.errors import UserError
from ..core.params import Params
from .options import add_manoeuvre_options, add_model_options, manoeuvre_from_args, params_from_args

if TYPE_CHECKING:
    from ..numerics.manoeuvre import Manoeuvre


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "size", help="motor sizing: per-wheel peak/RMS torque, speed, power, energy, rolling loss"
    )
    p.add_argument("--json", type=Path, default=None, metavar="FILE", help="write the figures as JSON")
    p.add_argument(
        "--plot",
        type=Path,
        default=Path("build/size/torque_speed.png"),
        metavar="FILE",
        help="torque-speed PNG",
    )
    p.add_argument(
        "--scenario",
        type=Path,
        default=None,
        metavar="FILE",
        help="take the robot and the manoeuvre from a scenario (feedforward or controller source)",
    )
    add_model_options(p)
    add_manoeuvre_options(p)
    p.set_defaults(func=run)


def from_scenario(path: Path) -> tuple[Params, Manoeuvre]:
    """The robot and the manoeuvre of a scenario whose torque source follows a manoeuvre."""
    from ..cosim.scenario import load_scenario
    from ..cosim.torque_sources import ScenarioError

    try:
        sc = load_scenario(path)
    except ScenarioError as exc:
        raise UserError(f"--scenario {path}: {exc}") from None
    man = sc.source.followed_manoeuvre()
    if man is None:
        raise UserError(
            f"--scenario {path}: its torque source ({sc.source.type_name}) follows no manoeuvre; "
            "size needs a 'feedforward' or 'controller' source"
        )
    return sc.params, man


def run(args: argparse.Namespace) -> int:
    from ..numerics import sizing

    if args.scenario is not None:
        p, man = from_scenario(args.scenario)
    else:
        p = params_from_args(args)
        man = manoeuvre_from_args(args)
    res = sizing.size(p, man, dt=args.dt)
    print(sizing.format_table(res))
    if args.json is not None:
        sizing.write_json(args.json, res, {"params": p.as_dict(), "manoeuvre": asdict(man)})
        print(f"wrote {args.json}")
    sizing.write_plot(args.plot, res)
    print(f"wrote {args.plot}")
    return 0
