"""``maggibot sweep SPEC``: many closed-loop tracking runs on dask, figures into a table."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..cosim import sweep


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("sweep", help="parameter sweep of the tracking controller (dask), Parquet/CSV table")
    p.add_argument("spec", type=Path, help="sweep spec (TOML; see README 'Control, motor sizing and sweeps')")
    p.add_argument("--out", type=Path, default=Path("build/sweep.parquet"), help="table: .parquet or .csv")
    p.add_argument("--fast", action="store_true", help="the batched numpy solver instead of the FMU loop")
    p.add_argument("--workers", type=int, default=2, help="local dask worker processes; 0 = serial, no dask")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None, help="use an existing dask cluster")
    p.add_argument("--fmu", type=Path, default=None, help="robot FMU (default: build/MaggiRobot.fmu, built)")
    p.add_argument(
        "--check",
        type=int,
        default=0,
        metavar="K",
        help="with --fast: also run the first K runs through the FMU and report the difference",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..core.errors import UserError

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
        if args.check:
            if not args.fast:
                raise UserError("--check compares the batched solver with the FMU: use it with --fast")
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


def stage_control(out: Path) -> None:
    """Demo stage: motor sizing, controller + robot FMU co-simulation (MCAP), a small sweep."""
    from ..core import control_law as control
    from ..core.params import Params
    from ..cosim import closed_loop as cosim
    from ..fmus import build_fmu
    from ..fmus.controller import build_controller_fmu
    from ..numerics import sizing
    from ..numerics.manoeuvre import Manoeuvre

    p = Params()
    res = sizing.size(p, Manoeuvre())
    print(sizing.format_table(res))
    sizing.write_json(out / "size" / "size.json", res)
    sizing.write_plot(out / "size" / "torque_speed.png", res)
    print(f"   wrote {out / 'size' / 'size.json'}, {out / 'size' / 'torque_speed.png'}")
    folder = out / "control"
    robot, ctl = build_fmu(folder), build_controller_fmu(folder)
    log = folder / "tracking.mcap"
    r = cosim.cosimulate(robot, ctl, p, control.mismatched(p), x0=[0, 0.05, 0, 0, 0, 0, 0], mcap=log)
    s = r.summary()
    print(
        f"   controller model m4, Iz4 x 1.2, 5 cm offset: max error {s['e_max'] * 1e3:.2f} mm, "
        f"RMS {s['e_rms'] * 1e3:.2f} mm, final {s['e_final'] * 1e3:.3f} mm, "
        f"torque peaks {s['M1_peak']:.3f} / {s['M2_peak']:.3f} N.m"
    )
    print(f"   wrote {log}")
    spec = sweep.Spec.from_mapping(
        {
            "seed": 1,
            "runs": 200,
            "chunk": 200,
            "x0": {"yA": 0.05},
            "controller": {"mismatch": 1.2},
            "vary": {
                "m4": {"dist": "uniform", "low": 5.0, "high": 6.5},
                "l2": {"dist": "uniform", "low": 0.0, "high": 0.1},
            },
        }
    )
    rows = sweep.run_sweep(spec, "batched", workers=0, progress=False)
    sweep.write_table(folder / "sweep.csv", rows)
    worst = max(rows, key=lambda row: row["e_final"])
    print(f"   sweep of {len(rows)} robots (batched): worst final error {worst['e_final'] * 1e3:.3f} mm")
    print(f"   wrote {folder / 'sweep.csv'}")
