"""``maggibot sweep SPEC``: many closed-loop tracking runs on dask, figures into a table."""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

from ..core.errors import UserError
from ..core.files import output_lock
from .options import nonneg_int

#: Sampling designs of a sweep (maggibot.cosim.sweep.DESIGNS; a test keeps them equal): written
#: here so that ``maggibot --help`` imports no numerics.
DESIGNS = ("random", "grid", "lhs", "sobol")


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("sweep", help="parameter sweep of the tracking controller (dask), Parquet/CSV table")
    p.add_argument(
        "spec", type=Path, help="sweep spec (TOML: seed, runs, chunk, design, [robot], [vary] ...)"
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("build/sweep.parquet"),
        metavar="FILE",
        help="table: .parquet or .csv",
    )
    p.add_argument(
        "--fast",
        action="store_true",
        help="the batched solver (the compiled C core, or numpy where no C compiler) instead of the FMU loop",
    )
    p.add_argument(
        "--core",
        choices=("auto", "compiled", "numpy"),
        default="auto",
        help="with --fast: which batched solver (auto: compiled where it builds, else numpy)",
    )
    p.add_argument("--design", choices=DESIGNS, default=None, help="override the spec's design")
    p.add_argument(
        "--workers",
        type=nonneg_int,
        default=None,
        metavar="N",
        help="local dask worker processes; 0 = serial, no dask (default: 2 for the FMU loop, 0 with --fast)",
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
    p.add_argument(
        "--sensitivity",
        action="store_true",
        help="Sobol indices (SALib): Saltelli design of runs = N base samples; writes <out>.sobol.csv/.png",
    )
    p.add_argument("--quiet", "--no-progress", dest="quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..cosim import sweep

    sink = None
    lock = contextlib.ExitStack()
    try:
        # everything is checked before the first run: spec, options, FMU, output path
        spec = sweep.Spec.from_toml(args.spec)
        if args.design is not None:
            spec.design = args.design
            spec.check()
        workers = args.workers if args.workers is not None else (0 if args.fast else 2)
        if args.scheduler is not None:
            sweep.check_scheduler(args.scheduler)
        if args.check and not args.fast:
            raise UserError("--check compares the batched solver with the FMU: use it with --fast")
        if args.core != "auto" and not args.fast:
            raise UserError("--core chooses the batched solver: use it with --fast")
        if args.check and args.fmu is not None:
            sweep.check_fmu(args.fmu)
        solver = "fmu" if not args.fast else {"auto": "batched"}.get(args.core, args.core)
        design = None
        if args.sensitivity:
            from ..cosim import sensitivity

            design = sensitivity.design(spec)
        sw = sweep.prepare(spec, solver, args.fmu, design)
        lock.enter_context(output_lock(args.out, "table"))  # a second sweep on this table is refused
        sink = sweep.TableSink(args.out)
        summary = sweep.Summary(keep=args.check)
        figures: dict[str, list[float]] = {k: [] for k in sweep.FIGURES}
        with contextlib.closing(sw.blocks(workers, args.scheduler, progress=not args.quiet)) as blocks:
            for block in blocks:  # closing: an interrupt stops the cluster at once
                sink.write(block)
                summary.add(block)
                if args.sensitivity:
                    for k in figures:
                        figures[k].extend(block[k])
        sink.commit()
        sink = None
        if args.check:
            diff = sweep.check_against_fmu(spec, summary.first_rows, args.check, args.fmu, design)
            print(f"checked {args.check} run(s) against the FMU loop: max relative difference {diff:.2e}")
    except sweep.SweepError as exc:
        raise UserError(str(exc)) from None
    finally:
        try:
            if sink is not None:  # interrupted or failed mid-way: keep what was written, say where
                kept = sink.abort()
                if kept is not None:
                    print(
                        f"maggibot sweep: kept the {sink.rows} row(s) written so far in {kept}",
                        file=sys.stderr,
                    )
        finally:
            lock.close()  # the table is final (or kept aside): the next run may write it
    print(f"{summary.runs} runs ({sw.solver}): ", end="")
    if summary.worst_e_max[1] >= 0:
        print(
            f"worst e_max {summary.worst_e_max[0]:.4g} m (run {summary.worst_e_max[1]}), "
            f"largest torque peak {summary.torque_peak:.4g} N.m"
        )
    else:
        print("none succeeded")
    print(f"wrote {args.out}")
    if args.sensitivity and summary.failed == 0:
        import numpy as np

        from ..cosim import sensitivity

        rows = sensitivity.indices(spec, {k: np.asarray(v) for k, v in figures.items()})
        print(sensitivity.format_table(rows))
        csv_path = args.out.with_name(f"{args.out.stem}.sobol.csv")
        png_path = args.out.with_name(f"{args.out.stem}.sobol.png")
        sensitivity.write_csv(csv_path, rows)
        sensitivity.write_plot(png_path, rows)
        print(f"wrote {csv_path}, {png_path}")
    if summary.failed:
        if args.sensitivity:
            print("maggibot sweep: no Sobol indices: they need every run to succeed", file=sys.stderr)
        print(
            f"maggibot sweep: {summary.failed} of {summary.runs} run(s) failed (status 'failed' in "
            f"the table, with a reason); first: {summary.first_failure}",
            file=sys.stderr,
        )
        return 1
    return 0
