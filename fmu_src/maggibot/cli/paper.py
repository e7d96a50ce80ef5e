"""``maggibot paper``: the paper's manoeuvre, its figures, CSV and key numbers."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from ..core.files import output_lock
from .options import add_manoeuvre_options, add_model_options, manoeuvre_from_args, params_from_args

if TYPE_CHECKING:
    from ..paper import key_numbers


#: The rolling model of `maggibot paper` (and the demo's paper stage): the paper's constant N*f,
#: to reproduce its figures and numbers (the library's default is the smooth model).
ROLLING = "paper"


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("paper", help="the paper's manoeuvre: Fig. 3/4 analogues (PNG), CSV, key numbers")
    p.add_argument("--out", type=Path, default=Path("build/paper"), metavar="DIR", help="output folder")
    add_model_options(p, default_rolling=ROLLING)
    add_manoeuvre_options(p)
    p.set_defaults(func=run)


def format_key_numbers(k: key_numbers.KeyNumbers) -> str:
    lines = [f"{'quantity':<40} {'value':>12}  unit", "-" * 60]
    lines += [f"{name:<40} {value:>12.6f}  {unit}" for name, value, unit in k.rows()]
    return "\n".join(lines)


def run_paper(out: Path, args: argparse.Namespace) -> list[Path]:
    """Compute and write everything; return the written files."""
    from ..numerics import inverse
    from ..paper import figures, key_numbers

    p = params_from_args(args)
    man = manoeuvre_from_args(args)
    data = inverse.solve(p, man, dt=args.dt)
    paths = figures.write_figures(out, data, man)
    csv_path = out / "manoeuvre.csv"
    inverse.write_csv(csv_path, data)
    paths.append(csv_path)
    print(f"The paper's manoeuvre ({man.duration:.3f} s, rolling model '{p.rolling_model}'):")
    print(format_key_numbers(key_numbers.key_numbers(p, man)))
    c = key_numbers.checks(p, man)
    print(f"round trip (torques -> reference solver -> path): max position error {c.round_trip_error:.3e} m")
    print(f"work-energy balance (motor work - rolling loss - dE): max residual {c.energy_residual:.3e} J")
    return paths


def run(args: argparse.Namespace) -> int:
    with output_lock(args.out, "output folder"):
        paths = run_paper(args.out, args)
    for path in paths:
        print(f"wrote {path}")
    return 0
