"""Sweep benchmark: marginal cost per run of every path of `maggibot sweep` against the FMU loop,
measured in the same run, and the start-up of `maggibot sweep --fast`.

Each path is the real command (`python -m maggibot sweep SPEC ...` in a fresh process, serial:
``--workers 0``, one core) timed for N and 2N runs of the same spec family (m4, Iz4, l2 uniform on
the paper's manoeuvre, the tracking controller with a 20 % wrong model, a 5 cm initial offset);
the marginal cost per run is (t(2N) - t(N)) / N, so start-up cancels, and start-up is t(N) minus N
marginal runs (imports, spec, reference, FMU or core loading, before the first run).  Each timing
is the best of ``--repeat``, the paths taking turns.  Then ``--big`` runs on a local dask
cluster of 2 workers streaming to Parquet, with the peak RSS of the driver and of the worker
processes against the run count.

    python benchmarks/bench_sweep.py [--fmu-runs 20] [--fast-runs 20000] [--repeat 4] [--big 100000 ...]
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SPEC = """
seed = 2026
runs = {runs}
chunk = {chunk}
step = 0.01
[x0]
yA = 0.05
[controller]
mismatch = 1.2
[vary]
m4 = {{ dist = "uniform", low = 5.0, high = 6.5 }}
Iz4 = {{ dist = "uniform", low = 0.13, high = 0.18 }}
l2 = {{ dist = "uniform", low = 0.05, high = 0.09 }}
"""


def command(tmp: Path, runs: int, chunk: int, extra: list[str], out: str = "t.parquet") -> float:
    spec = tmp / f"spec-{runs}-{chunk}.toml"
    spec.write_text(SPEC.format(runs=runs, chunk=chunk))
    argv = [sys.executable, "-m", "maggibot", "sweep", str(spec), "--no-progress", "--out", str(tmp / out)]
    t = time.perf_counter()
    subprocess.run([*argv, *extra], check=True, capture_output=True, text=True)
    return time.perf_counter() - t


def marginal(
    tmp: Path, paths: dict[str, tuple[int, int, list[str]]], repeat: int
) -> dict[str, tuple[float, float]]:
    """Per path: (marginal seconds per run, start-up seconds) from the best of ``repeat`` t(N),
    t(2N); the paths take turns in every repeat, so a change of the machine's load hits them alike."""
    best: dict[tuple[str, int], float] = {}
    for _ in range(repeat):
        for name, (n, chunk, extra) in paths.items():
            for runs in (n, 2 * n):
                t = command(tmp, runs, chunk, extra)
                best[name, runs] = min(t, best.get((name, runs), t))
    out = {}
    for name, (n, _, _) in paths.items():
        per = (best[name, 2 * n] - best[name, n]) / n
        out[name] = (per, best[name, n] - n * per)
    return out


def first_run(tmp: Path) -> float:
    """Seconds from launching ``maggibot sweep --fast`` (a new process) to the start of its first
    run (the first chunk), for one run: imports, spec, design, core and reference loading."""
    spec = tmp / "first.toml"
    spec.write_text(SPEC.format(runs=1, chunk=1))
    code = (
        "import time\n"
        "from maggibot.cosim import sweep\n"
        "chunk = sweep.run_chunk\n"
        "def first(*a, **k):\n"
        "    print('FIRST', time.time(), flush=True)\n"
        "    sweep.run_chunk = chunk\n"
        "    return chunk(*a, **k)\n"
        "sweep.run_chunk = first\n"
        "from maggibot.cli import main\n"
        f"main(['sweep', {str(spec)!r}, '--fast', '--no-progress', '--out', {str(tmp / 'f.parquet')!r}])\n"
    )
    t = time.time()
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    return float(next(ln for ln in out.splitlines() if ln.startswith("FIRST")).split()[1]) - t


def big(tmp: Path, runs: int) -> dict[str, float]:
    """``runs`` on a local 2-worker dask cluster into Parquet: wall time and peak RSS [MiB]."""
    code = (
        "import resource, sys, time\n"
        "from maggibot.cli import main\n"
        "t = time.perf_counter()\n"
        f"rc = main(['sweep', {str(tmp / f'big-{runs}.toml')!r}, '--fast', '--workers', '2', '--no-progress',"
        f" '--out', {str(tmp / f'big-{runs}.parquet')!r}])\n"
        "dt = time.perf_counter() - t\n"
        "own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024\n"
        "kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024\n"
        "print({'rc': rc, 'seconds': dt, 'driver_MiB': own, 'worker_MiB': kids})\n"
    )
    (tmp / f"big-{runs}.toml").write_text(SPEC.format(runs=runs, chunk=2000))
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    res = ast.literal_eval(out.strip().splitlines()[-1])
    import pyarrow.parquet as pq

    meta = pq.ParquetFile(tmp / f"big-{runs}.parquet").metadata
    res["rows"] = meta.num_rows
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmu-runs", type=int, default=20, help="N of the FMU loop (N and 2N are run)")
    ap.add_argument("--fast-runs", type=int, default=20000, help="N of the --fast paths")
    ap.add_argument("--repeat", type=int, default=4)
    ap.add_argument("--big", type=int, nargs="*", default=[], help="run counts for the dask + Parquet run")
    ap.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = ap.parse_args()
    from maggibot.cosim.run import default_fmu
    from maggibot.numerics import compiled

    fmu = default_fmu()  # built once, outside the timings
    compiled.build()  # the per-machine build of the core is not part of a run
    results: dict[str, object] = {"load_avg": os.getloadavg()}
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        paths = {
            "FMU loop (MaggiRobot.fmu + fmpy)": (args.fmu_runs, 1, ["--workers", "0", "--fmu", str(fmu)]),
            "--fast, compiled core": (args.fast_runs, 2000, ["--fast", "--core", "compiled"]),
            "--fast, numpy fallback": (args.fast_runs // 10, 500, ["--fast", "--core", "numpy"]),
        }
        measured = marginal(tmp, paths, args.repeat)
        fmu_per = measured["FMU loop (MaggiRobot.fmu + fmpy)"][0]
        print(
            f"load average {os.getloadavg()[0]:.2f} (2 cores); serial, one core per path; "
            f"best of {args.repeat}"
        )
        print(f"{'path':<36} {'N':>6} {'per run':>11} {'vs FMU':>9} {'start-up':>9}")
        for name, (n, _, _) in paths.items():
            per, start = measured[name]
            print(f"{name:<36} {n:>6} {per * 1e3:>8.3f} ms {fmu_per / per:>8.0f}x {start:>7.2f} s")
            results[name] = {"N": n, "per_run_s": per, "ratio_vs_fmu": fmu_per / per, "startup_s": start}
        one = min(command(tmp, 1, 1, ["--fast"]) for _ in range(args.repeat))
        first = min(first_run(tmp) for _ in range(args.repeat))
        print(f"`maggibot sweep --fast`: launch to first run {first:.2f} s; a whole 1-run sweep {one:.2f} s")
        results["fast_first_run_s"] = first
        results["fast_one_run_s"] = one
        for runs in args.big:
            res = big(tmp, runs)
            print(
                f"dask, 2 workers, --fast, {runs} runs -> Parquet: {res['seconds']:.1f} s, "
                f"{res['rows']} rows, peak RSS driver {res['driver_MiB']:.0f} MiB, "
                f"largest worker process {res['worker_MiB']:.0f} MiB"
            )
            results[f"big_{runs}"] = res
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
