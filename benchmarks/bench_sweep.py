"""Sweep benchmark: the batched numpy solver vs the FMU loop, and dask with 1 vs 2 workers.

10 000 parameter sets (m4, Iz4, l2 drawn from a seed) on the paper's manoeuvre, the tracking
controller with a 20 % wrong model and a 5 cm initial offset.  The FMU loop (MaggiRobot.fmu
through fmpy + the float controller, one run after the other) is measured on a sample of runs
and extrapolated to all of them; the batched solver runs all of them.  Both in this process,
one core; then the same on a dask LocalCluster with 1 and 2 worker processes.

    python benchmarks/bench_sweep.py [--runs 10000] [--fmu-sample 20] [--no-dask]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from maggibot.cosim import sweep
from maggibot.fmus import build_fmu
from maggibot.numerics import batched


def make_spec(runs: int, chunk: int, substep: float | None = None) -> sweep.Spec:
    return sweep.Spec.from_mapping(
        {
            "seed": 2026,
            "runs": runs,
            "chunk": chunk,
            "step": 0.01,
            **({"batched_substep": substep} if substep else {}),
            "x0": {"yA": 0.05},
            "controller": {"mismatch": 1.2},
            "vary": {
                "m4": {"dist": "uniform", "low": 5.0, "high": 6.5},
                "Iz4": {"dist": "uniform", "low": 0.13, "high": 0.18},
                "l2": {"dist": "uniform", "low": 0.05, "high": 0.09},
            },
        }
    )


def timed(fn, *args, **kw):  # type: ignore[no-untyped-def]
    t = time.perf_counter()
    out = fn(*args, **kw)
    return out, time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10_000)
    ap.add_argument("--chunk", type=int, default=2000, help="runs per task / per batch")
    ap.add_argument("--fmu-sample", type=int, default=20, help="FMU-loop runs actually measured")
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        fmu_path = build_fmu(Path(tmp))
        fmu_bytes = fmu_path.read_bytes()
        spec = make_spec(args.runs, args.chunk)
        runs = sweep.draw_runs(spec)
        common = spec.common()
        batched._generated()  # the one-off derivation (sympy, a few s) is not part of a run
        sweep._reference(sweep.Manoeuvre())

        sample = runs[: args.fmu_sample]
        sweep.run_fmu(sample[:1], common, fmu_bytes)  # load the FMU once (per process anyway)
        fmu_rows, t_fmu = timed(sweep.run_fmu, sample, common, fmu_bytes)
        per_fmu = t_fmu / len(sample)

        rows: list[dict] = []
        t0 = time.perf_counter()
        for part in sweep.chunks(runs, args.chunk):
            rows.extend(sweep.run_batched(part, common))
        t_fast = time.perf_counter() - t0
        per_fast = t_fast / len(runs)

        exact = sweep.Common(common.gains, common.model, common.step, batched.MAX_SUBSTEP)
        n_exact = min(len(runs), args.chunk)
        exact_rows, t_exact = timed(sweep.run_batched, runs[:n_exact], exact)
        per_exact = t_exact / n_exact

        def worst(a: list[dict], b: list[dict]) -> float:
            pairs = zip(a, b, strict=True)
            return max(abs(x[k] - y[k]) / max(abs(x[k]), 1e-300) for x, y in pairs for k in sweep.FIGURES)

        print(f"runs: {len(runs)} x paper's manoeuvre ({round(21.472 / 0.01)} steps of 0.01 s), one core")
        print(f"{'path':<52} {'per run':>12} {'all runs':>12} {'vs FMU':>8}")
        print(
            f"{'FMU loop (fmpy + MaggiRobot.fmu), sample of ' + str(len(sample)):<52} "
            f"{per_fmu * 1e3:>9.2f} ms {per_fmu * len(runs):>10.1f} s* {1.0:>7.1f}x"
        )
        print(
            f"{f'batched, RK4 sub-step {batched.MAX_SUBSTEP * 1e3:g} ms (= FMU), {n_exact} runs':<52} "
            f"{per_exact * 1e3:>9.3f} ms {per_exact * len(runs):>10.1f} s* {per_fmu / per_exact:>7.1f}x"
        )
        print(
            f"{'batched, RK4 sub-step 10 ms (sweep --fast default)':<52} "
            f"{per_fast * 1e3:>9.3f} ms {t_fast:>10.1f} s  {per_fmu / per_fast:>7.1f}x"
        )
        print("* extrapolated from the measured runs")
        k = len(sample)
        d_exact, d_fast = worst(fmu_rows, exact_rows[:k]), worst(fmu_rows, rows[:k])
        print(f"max relative difference of the figures vs the FMU loop on the sample of {k}:")
        print(f"  batched {batched.MAX_SUBSTEP * 1e3:g} ms {d_exact:.2e}, batched 10 ms {d_fast:.2e}")
        e = np.array([r["e_max"] for r in rows])
        print(f"e_max over all runs: {e.min() * 1e3:.3f} .. {e.max() * 1e3:.3f} mm")

        if not args.no_dask:
            print("\ndask LocalCluster (processes, 1 thread each); wall time incl. cluster start-up")
            n_dask_fmu = 4 * args.fmu_sample
            fspec = make_spec(n_dask_fmu, max(1, args.fmu_sample // 2))
            for solver, sp_ in (("batched", make_spec(args.runs, args.chunk // 2)), ("fmu", fspec)):
                res = {}
                for w in (1, 2):
                    out, dt = timed(
                        sweep.run_sweep, sp_, solver, workers=w, fmu_path=fmu_path, progress=False
                    )
                    res[w] = out
                    print(f"  {solver:<8} {sp_.runs:>6} runs, {w} worker(s): {dt:8.1f} s")
                assert res[1] == res[2], "results differ between 1 and 2 workers"
                print(f"  {solver:<8} results identical with 1 and 2 workers")


if __name__ == "__main__":
    main()
