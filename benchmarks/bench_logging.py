"""Logging overhead of ``maggibot simulate``: the paper's manoeuvre through MaggiRobot.fmu at
1 ms communication steps, with the MCAP log at 100 Hz vs without a log, in the same process.

    python benchmarks/bench_logging.py [--repeat 5] [--fmu FILE]

Runs alternate (without, with, without, ...) so drifts of the machine hit both alike; the
ratios of the medians and of the minima are printed (the minimum is the better estimate on a
busy machine).  Goal: ratio <= 1.25.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path

from maggibot.fmu import build_fmu
from maggibot.mcaplog import summarize
from maggibot.scenario import load_scenario
from maggibot.simrun import run_scenario


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--fmu", type=Path, default=None, help="FMU to use (default: build one)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_logging_") as tmp:
        d = Path(tmp)
        fmu = args.fmu or build_fmu(d)
        sc = load_scenario(None, fmu=fmu)  # the paper's manoeuvre, step 1 ms, log 100 Hz
        assert sc.step == 0.001 and sc.log_rate == 100.0
        out = d / "paper.mcap"
        run_scenario(sc, None)  # warm-up: imports, FMU load paths
        bare, logged = [], []
        for _ in range(args.repeat):
            bare.append(run_scenario(sc, None, handle_signals=False).wall_time)
            logged.append(run_scenario(sc, out, handle_signals=False).wall_time)
        s = summarize(out)
        size = out.stat().st_size
        b, w = statistics.median(bare), statistics.median(logged)
        print(f"paper's manoeuvre: {sc.n_steps} steps of {sc.step} s, {sc.stop_time:.3f} s simulated")
        print(f"{'run':<28} {'median [s]':>11} {'min [s]':>9} {'us/step':>8}")
        print(f"{'without log':<28} {b:>11.4f} {min(bare):>9.4f} {b / sc.n_steps * 1e6:>8.1f}")
        print(f"{'with MCAP log at 100 Hz':<28} {w:>11.4f} {min(logged):>9.4f} {w / sc.n_steps * 1e6:>8.1f}")
        r_min = min(logged) / min(bare)
        print(f"ratio with/without: {w / b:.3f} of the medians, {r_min:.3f} of the minima (goal <= 1.25)")
        per = size / s.message_count
        print(f"log: {s.message_count} messages, {size} bytes ({size / 1024:.0f} KiB, {per:.1f} B/message)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
