"""Logging overhead of ``maggibot simulate``: the paper's manoeuvre through MaggiRobot.fmu at
1 ms communication steps, with the MCAP log at 100 Hz vs without a log, in the same process.

    python benchmarks/bench_logging.py [--repeat 5] [--fmu FILE]

Three variants, run in turn (none, writer process, in-process, none, ...) so drifts of the
machine hit all alike: no log (the baseline), the log written by the forked writer process
(the default of ``maggibot simulate``), and the log written inline.  The ratios of the medians
and of the minima to the baseline are printed (the minimum is the better estimate on a busy
machine; the writer process only helps when the second core is free), and the ratio of the
simulating process's own CPU time (what the loop pays when the writer has a core), and the
writer process's CPU time against the same baseline (from ``RUSAGE_CHILDREN``: the writer is
joined at the end of each run).  With a free core for the writer, the wall time of a logged run
is about the larger of the two; on a loaded machine the writer waits for a core and the
simulating process waits for the writer (the pipe is full), so the wall ratios are then higher.
Goal: ratio <= 1.25.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import resource
import statistics
import tempfile
import time
from pathlib import Path

from maggibot.cosim.run import run_scenario
from maggibot.cosim.scenario import load_scenario
from maggibot.fmus import build_fmu
from maggibot.logs.writer import summarize


def _children_cpu() -> float:
    """User + system CPU time [s] of this process's terminated, joined children."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def main() -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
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
        variants: dict[str, tuple[Path | None, bool, int | None]] = {
            "without log": (None, True, None),
            "log, writer process": (out, True, None),
            "log, in-process": (out, False, None),
        }
        if importlib.util.find_spec("foxglove") is not None:  # maggibot[live]: the server, no client
            variants["log + --live, no client"] = (out, True, 0)
        times: dict[str, list[float]] = {name: [] for name in variants}
        cpu: dict[str, list[float]] = {name: [] for name in variants}
        writer_cpu: dict[str, list[float]] = {name: [] for name in variants}
        for _ in range(args.repeat):
            for name, (path, process, live) in variants.items():
                c0 = time.process_time()
                w0 = _children_cpu()
                r = run_scenario(sc, path, handle_signals=False, log_process=process, live=live)
                cpu[name].append(time.process_time() - c0)  # this process only, not the writer
                times[name].append(r.wall_time)
                writer_cpu[name].append(_children_cpu() - w0)
        s = summarize(out)
        size = out.stat().st_size
        base_med = statistics.median(times["without log"])
        base_min = min(times["without log"])
        print(
            f"paper's manoeuvre: {sc.n_steps} steps of {sc.step} s, {sc.stop_time:.3f} s simulated, ", end=""
        )
        print(f"log at {sc.log_rate:g} Hz; {args.repeat} runs each; load average {os.getloadavg()[0]:.2f}")
        base_cpu = min(cpu["without log"])
        head = ("run", "median [s]", "min [s]", "us/step", "ratio med", "ratio min", "cpu ratio")
        print(
            f"{head[0]:<22} {head[1]:>11} {head[2]:>9} {head[3]:>8} {head[4]:>10} {head[5]:>10} {head[6]:>10}"
        )
        for name, ts in times.items():
            med, mn = statistics.median(ts), min(ts)
            print(
                f"{name:<22} {med:>11.4f} {mn:>9.4f} {med / sc.n_steps * 1e6:>8.1f}"
                f" {med / base_med:>10.3f} {mn / base_min:>10.3f} {min(cpu[name]) / base_cpu:>10.3f}"
            )
        print("(wall-clock ratios; 'cpu ratio': CPU time of the simulating process, minima)")
        for name, wc in writer_cpu.items():
            path, process, _ = variants[name]
            if path is not None and process:
                print(
                    f"writer process, {name}: CPU {min(wc):.4f} s (min), {min(wc) / base_cpu:.3f} x baseline"
                )
        print("goal: ratio <= 1.25")
        per = size / s.message_count
        print(f"log: {s.message_count} messages, {size} bytes ({size / 1024:.0f} KiB, {per:.1f} B/message)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
