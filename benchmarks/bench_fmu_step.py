"""Per-step cost of MaggiRobot.fmu under fmpy at 1 ms steps, next to a trivial pythonfmu FMU.

The baseline is a 2-state oscillator (one input, two outputs) built with pythonfmu in the same
run, driven by the same loop, so the ratio isolates what the robot adds on top of pythonfmu's
and fmpy's own per-call overhead.  Loop per step: set the inputs, doStep, get the outputs.
A do-nothing FMU with the robot's 2 inputs and outputs (as many) shows the floor: the cost of moving
that many values through pythonfmu's C wrapper and fmpy, which no slave code can remove.

    python benchmarks/bench_fmu_step.py [--repeat 5]

Each FMU runs ``--repeat`` times, interleaved; the median and the best run are printed, the
ratios against the oscillator's median and best.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import textwrap
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from maggibot.core.params import Params
from maggibot.core.variables import OUTPUTS
from maggibot.fmus import build_fmu
from maggibot.numerics.manoeuvre import Manoeuvre

STEP = 1e-3

OSCILLATOR = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Oscillator(Fmi2Slave):
    """x'' = F - x (unit mass and stiffness), symplectic Euler."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.F = 0.0
        self.x = 1.0
        self.v = 0.0
        self.register_variable(Real("F", causality=Fmi2Causality.input))
        self.register_variable(Real("x", causality=Fmi2Causality.output))
        self.register_variable(Real("v", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.v += step_size * (self.F - self.x)
        self.x += step_size * self.v
        return True
'''


NULL17 = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Null17(Fmi2Slave):
    """2 inputs, 17 outputs, nothing computed: get_real serves a stored list."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.M1 = 0.0
        self.M2 = 0.0
        self._y = [0.0] * 17
        self.register_variable(Real("M1", causality=Fmi2Causality.input))
        self.register_variable(Real("M2", causality=Fmi2Causality.input))
        for i in range(17):
            out = Real(f"y{i}", causality=Fmi2Causality.output, getter=lambda i=i: self._y[i])
            self.register_variable(out)

    def set_real(self, vrs, values):
        self.M1, self.M2 = values

    def get_real(self, vrs):
        y = self._y
        return [y[vr - 2] for vr in vrs]

    def do_step(self, current_time, step_size):
        return True
'''


def build_script_fmu(out: Path, name: str, source: str) -> Path:
    """Build a pythonfmu FMU from the slave class ``name`` in ``source``."""
    from pythonfmu.builder import FmuBuilder

    out.mkdir(parents=True, exist_ok=True)
    script = out / f"{name}.py"
    script.write_text(textwrap.dedent(source))
    return Path(FmuBuilder.build_FMU(script, dest=out))


def build_oscillator(out: Path) -> Path:
    """The baseline: the 2-state oscillator FMU."""
    return build_script_fmu(out, "Oscillator", OSCILLATOR)


def time_loop(
    fmu_path: Path, workdir: Path, inputs: list[str], outputs: list[str], values: list[list[float]]
) -> float:
    """Seconds per step of: setReal(inputs), doStep, getReal(outputs).

    The FMU is extracted into ``workdir`` once and its library reused by later calls.
    """
    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    target = workdir / fmu_path.stem
    unzipdir = str(target) if target.is_dir() else extract(str(fmu_path), unzipdir=str(target))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="b",
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    in_vrs = [vr[n] for n in inputs]
    out_vrs = [vr[n] for n in outputs]
    set_real, do_step, get_real = fmu.setReal, fmu.doStep, fmu.getReal
    t = 0.0
    start = time.perf_counter()
    for row in values:
        set_real(in_vrs, row)
        do_step(t, STEP)
        if out_vrs:
            get_real(out_vrs)
        t += STEP
    elapsed = time.perf_counter() - start
    fmu.terminate()
    # free the instance but keep the library loaded (fmpy's freeInstance also unloads it):
    # pythonfmu's wrapper leaves Python objects pointing into it (see slave._pin_binary), and
    # with a fresh library copy per run a run crashed at exit ("corrupted double-linked list")
    fmu.fmi2FreeInstance(fmu.component)
    return elapsed / len(values)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per FMU; median and best are reported")
    args = ap.parse_args()
    man = Manoeuvre()
    torques = man.torque_function(Params())
    n = int(man.duration / STEP)
    M = [list(torques(k * STEP)) for k in range(n)]
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        robot = build_fmu(work / "robot")
        osc = build_oscillator(work / "osc")
        n_out = len(OUTPUTS)
        null17 = build_script_fmu(
            work / "null17",
            "Null17",
            NULL17.replace("* 17", f"* {n_out}").replace("range(17)", f"range({n_out})"),
        )
        robot_out = [v.name for v in OUTPUTS]
        runs = [
            ("oscillator (baseline)", osc, ["F"], ["x", "v"], [[0.1]] * n),
            (f"MaggiRobot, all {n_out} outputs", robot, ["M1", "M2"], robot_out, M),
            ("MaggiRobot, 7 state outputs", robot, ["M1", "M2"], robot_out[:7], M),
            ("MaggiRobot, no output read", robot, ["M1", "M2"], [], M),
            (f"floor: do-nothing, {n_out} outputs", null17, ["M1", "M2"], [f"y{i}" for i in range(n_out)], M),
        ]
        times: list[list[float]] = [[] for _ in runs]
        for _ in range(args.repeat):  # interleaved, so a load change hits every FMU alike
            for i, (_, path, ins, outs, vals) in enumerate(runs):
                times[i].append(time_loop(path, work / "unzipped", ins, outs, vals))
    med = [statistics.median(t) for t in times]
    best = [min(t) for t in times]
    print(f"{n} steps of {STEP * 1e3:g} ms (the paper's manoeuvre), {args.repeat} interleaved runs per FMU")
    print("loop per step: setReal(inputs), doStep, getReal(outputs), through fmpy")
    print(f"{'FMU':<30} {'median us/step':>14} {'ratio':>6} {'best us/step':>13} {'ratio':>6}")
    for (label, *_), m, b in zip(runs, med, best, strict=True):
        print(f"{label:<30} {m * 1e6:>14.1f} {m / med[0]:>6.2f} {b * 1e6:>13.1f} {b / best[0]:>6.2f}")


if __name__ == "__main__":
    main()
