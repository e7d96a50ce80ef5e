"""``maggibot torques``: the inverse-dynamics torque profile of a manoeuvre."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .options import add_manoeuvre_options, add_model_options, manoeuvre_from_args, params_from_args

PRINT_COLUMNS = ("t", "vA", "beta_dot", "M1", "M2", "T_P", "T_10", "T_20")


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("torques", help="torques (converse problem) for a manoeuvre: print or --csv FILE")
    p.add_argument(
        "--csv", type=Path, default=None, metavar="FILE", help="write every column to this CSV file"
    )
    add_model_options(p, default_rolling="paper")  # the paper's converse problem, its N*f
    add_manoeuvre_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..numerics import inverse

    p = params_from_args(args)
    man = manoeuvre_from_args(args)
    data = inverse.solve(p, man, dt=args.dt)
    if args.csv is not None:
        inverse.write_csv(args.csv, data)
        print(f"wrote {args.csv} ({data['t'].size} rows, columns: {', '.join(inverse.CSV_COLUMNS)})")
        return 0
    out = sys.stdout
    out.write(" ".join(f"{c:>11}" for c in PRINT_COLUMNS) + "\n")
    step = max(1, round(0.5 / args.dt))
    for i in range(0, data["t"].size, step):
        out.write(" ".join(f"{float(data[c][i]):>11.5f}" for c in PRINT_COLUMNS) + "\n")
    return 0
