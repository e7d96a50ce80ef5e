"""``maggibot sweep SPEC``: many closed-loop tracking runs on dask, figures into a table."""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import sweep


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("sweep", help="parameter sweep of the tracking controller (dask), Parquet/CSV table")
    p.add_argument("spec", type=Path, help="sweep spec (TOML; see README 'Control, motor sizing and sweeps')")
    p.add_argument("--out", type=Path, default=Path("build/sweep.parquet"), help="table: .parquet or .csv")
    p.add_argument("--fast", action="store_true", help="the batched numpy solver instead of the FMU loop")
    p.add_argument("--workers", type=int, default=2, help="local dask worker processes; 0 = serial, no dask")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None, help="use an existing dask cluster")
    p.add_argument("--fmu", type=Path, default=None, help="robot FMU (default: build/MaggiRobot.fmu, built)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..cli import UserError

    try:
        spec = sweep.Spec.from_toml(args.spec)
        if args.workers < 0:
            raise UserError(f"--workers {args.workers}: must be >= 0")
        if args.out.suffix not in (".parquet", ".csv"):
            raise UserError(f"--out {args.out}: must end in .parquet or .csv")
        rows = sweep.run_sweep(
            spec,
            solver="batched" if args.fast else "fmu",
            workers=args.workers,
            scheduler=args.scheduler,
            fmu_path=args.fmu,
            progress=not args.no_progress,
        )
        sweep.write_table(args.out, rows)
    except sweep.SweepError as exc:
        raise UserError(str(exc)) from None
    worst = max(rows, key=lambda r: r["e_max"])
    print(
        f"{len(rows)} runs: worst e_max {worst['e_max']:.4g} m (run {worst['run']}), "
        f"largest torque peak {max(max(r['M1_peak'], r['M2_peak']) for r in rows):.4g} N.m"
    )
    print(f"wrote {args.out}")
    return 0
