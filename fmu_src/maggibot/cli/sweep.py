"""``maggibot sweep SPEC``: many closed-loop tracking runs on dask, figures into a table."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..core.errors import UserError
from .options import nonneg_int


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("sweep", help="parameter sweep of the tracking controller (dask), Parquet/CSV table")
    p.add_argument("spec", type=Path, help="sweep spec (TOML: seed, runs, chunk, [robot], [vary] ...)")
    p.add_argument(
        "--out",
        type=Path,
        default=Path("build/sweep.parquet"),
        metavar="FILE",
        help="table: .parquet or .csv",
    )
    p.add_argument("--fast", action="store_true", help="the batched numpy solver instead of the FMU loop")
    p.add_argument(
        "--workers", type=nonneg_int, default=2, metavar="N", help="local dask worker processes; 0 = serial"
    )
    p.add_argument("--scheduler", metavar="ADDRESS", default=None, help="use an existing dask cluster")
    p.add_argument(
        "--fmu", type=Path, default=None, metavar="FILE", help="robot FMU (default: build/MaggiRobot.fmu)"
    )
    p.add_argument(
        "--check",
        type=nonneg_int,
        default=0,
        metavar="K",
        help="with --fast: also run the first K runs through the FMU and report the difference",
    )
    p.add_argument("--quiet", "--no-progress", dest="quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..cosim import sweep

    try:
        if args.check and not args.fast:
            raise UserError("--check compares the batched solver with the FMU: use it with --fast")
        spec = sweep.Spec.from_toml(args.spec)
        if args.out.suffix not in (".parquet", ".csv"):
            raise UserError(f"--out {args.out}: must end in .parquet or .csv")
        rows = sweep.run_sweep(
            spec,
            solver="batched" if args.fast else "fmu",
            workers=args.workers,
            scheduler=args.scheduler,
            fmu_path=args.fmu,
            progress=not args.quiet,
        )
        sweep.write_table(args.out, rows)
        if args.check:
            diff = sweep.check_against_fmu(spec, rows, args.check, args.fmu)
            print(f"checked {args.check} run(s) against the FMU loop: max relative difference {diff:.2e}")
    except sweep.SweepError as exc:
        raise UserError(str(exc)) from None
    worst = max(rows, key=lambda r: r["e_max"])
    print(
        f"{len(rows)} runs: worst e_max {worst['e_max']:.4g} m (run {worst['run']}), "
        f"largest torque peak {max(max(r['M1_peak'], r['M2_peak']) for r in rows):.4g} N.m"
    )
    print(f"wrote {args.out}")
    return 0
