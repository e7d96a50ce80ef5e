"""Benchmark of the native FMU MaggiRobotNative.fmu (a script, not a test).

1. Per-step cost of its Co-Simulation under fmpy at 1 ms steps (set M1, M2; doStep; get xA, yA),
   next to a trivial native 2-state FMU (benchmarks/native_baseline/oscillator.c, same RK4
   sub-stepping, same calls) built in the same run: the ratio (goal <= 1.1x) and µs/step.
2. Per fmi2DoStep in our C driver (tests/native/driver.c, linked with the sources, -O2): ns per
   1 ms step = one RK4 sub-step (goal <= 100 ns), median and minimum of --repeat runs.
3. The paper's manoeuvre: Model Exchange with fmpy's CVode (rtol 1e-10 and 1e-12) vs
   Co-Simulation at 10 ms, wall time and max position error against the reference solver.

    python benchmarks/bench_native.py [--steps N] [--repeat R]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import tempfile
import time
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from maggibot.core.variables import BY_NAME
from maggibot.fmus import native, validation

HERE = Path(__file__).resolve().parent
OSC_SRC = HERE / "native_baseline" / "oscillator.c"
DRIVER = HERE.parent / "tests" / "fmus" / "native" / "driver.c"
OSC_GUID = "{8c4e810f-3df3-4a00-8276-176fa3c9f000}"


def build_oscillator(out: Path) -> Path:
    """The baseline FMU: oscillator.c compiled with the native FMU's flags, a minimal description."""
    stage = out / "osc"
    (stage / "binaries" / "linux64").mkdir(parents=True)
    cc = native.c_compiler()
    assert cc is not None
    cmd = [cc, *native.CFLAGS, "-shared", "-I", str(native.fmi_include_dir()), str(OSC_SRC)]
    cmd += ["-o", str(stage / "binaries" / "linux64" / "Oscillator.so"), "-lm"]
    subprocess.run(cmd, check=True)
    root = ET.Element("fmiModelDescription", fmiVersion="2.0", modelName="Oscillator", guid=OSC_GUID)
    ET.SubElement(
        root, "CoSimulation", modelIdentifier="Oscillator", canHandleVariableCommunicationStepSize="true"
    )
    mvs = ET.SubElement(root, "ModelVariables")
    for k, (name, caus) in enumerate((("u1", "input"), ("u2", "input"), ("x", "output"), ("v", "output"))):
        sv = ET.SubElement(mvs, "ScalarVariable", name=name, valueReference=str(k), causality=caus)
        ET.SubElement(sv, "Real", {"start": "0.0"} if caus == "input" else {})
    ms = ET.SubElement(root, "ModelStructure")
    outs = ET.SubElement(ms, "Outputs")
    ET.SubElement(outs, "Unknown", index="3")
    ET.SubElement(outs, "Unknown", index="4")
    (stage / "modelDescription.xml").write_bytes(ET.tostring(root, xml_declaration=True, encoding="UTF-8"))
    fmu = out / "Oscillator.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        for p in stage.rglob("*"):
            if p.is_file():
                z.write(p, p.relative_to(stage).as_posix())
    return fmu


def per_step_us(fmu_path: Path, in_vrs: list[int], out_vrs: list[int], steps: int, tmp: Path) -> float:
    """µs per (setReal inputs, doStep 1 ms, getReal outputs) through fmpy."""
    d = extract(str(fmu_path), str(tmp / fmu_path.stem))
    md = read_model_description(d)
    fmu = FMU2Slave(
        guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="b"
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    h = 1e-3
    t = 0.0
    u = [0.35, 0.30]
    t0 = time.perf_counter()
    for _ in range(steps):
        fmu.setReal(in_vrs, u)
        fmu.doStep(t, h)
        fmu.getReal(out_vrs)
        t += h
    elapsed = time.perf_counter() - t0
    fmu.terminate()
    fmu.freeInstance()
    return 1e6 * elapsed / steps


def driver_ns(tmp: Path, n: int, repeat: int) -> list[float]:
    """ns per 1 ms fmi2DoStep in the C driver, one number per run of ``n`` steps."""
    cc = native.c_compiler()
    assert cc is not None
    exe = tmp / "driver"
    cmd = [
        cc,
        "-std=c99",
        "-O2",
        "-I",
        str(native.fmi_include_dir()),
        "-I",
        str(native.NATIVE_DIR),
        str(DRIVER),
    ]
    cmd += [str(native.NATIVE_DIR / f) for f in native.SOURCE_FILES] + ["-o", str(exe), "-lm"]
    subprocess.run(cmd, check=True)
    runs = []
    for _ in range(repeat):
        out = subprocess.run([str(exe), "bench", str(n)], check=True, capture_output=True, text=True).stdout
        runs.append(float(out.split(",")[1].split("ns")[0]))
    return runs


def cs_manoeuvre(fmu_path: Path, te: np.ndarray, M: np.ndarray, tmp: Path) -> tuple[float, np.ndarray]:
    d = extract(str(fmu_path), str(tmp / "cs_manoeuvre"))
    md = read_model_description(d)
    t0 = time.perf_counter()
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=native.MODEL_IDENTIFIER, instanceName="m")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    vrs = [BY_NAME["xA"].vr, BY_NAME["yA"].vr]
    rows = [fmu.getReal(vrs)]
    for k in range(len(te) - 1):
        fmu.setReal([0, 1], [float(M[k, 0]), float(M[k, 1])])
        fmu.doStep(float(te[k]), float(te[k + 1] - te[k]))
        rows.append(fmu.getReal(vrs))
    fmu.freeInstance()
    return time.perf_counter() - t0, np.array(rows)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=20000, help="fmpy steps per repeat (default 20000)")
    ap.add_argument("--repeat", type=int, default=5, help="repeats, median reported (default 5)")
    ap.add_argument("--driver-steps", type=int, default=2_000_000, help="C driver steps (default 2e6)")
    args = ap.parse_args()
    if native.c_compiler() is None:
        print("no C compiler: nothing to benchmark")
        return 1
    with tempfile.TemporaryDirectory(prefix="bench_native_") as tmpd:
        tmp = Path(tmpd)
        robot = native.build_native_fmu(tmp)
        osc = build_oscillator(tmp)
        rob_io = ([BY_NAME["M1"].vr, BY_NAME["M2"].vr], [BY_NAME["xA"].vr, BY_NAME["yA"].vr])
        r_us, o_us = [], []
        for k in range(args.repeat):  # interleaved, so drift hits both
            o_us.append(per_step_us(osc, [0, 1], [2, 3], args.steps, tmp / f"o{k}"))
            r_us.append(per_step_us(robot, *rob_io, args.steps, tmp / f"r{k}"))
        r, o = statistics.median(r_us), statistics.median(o_us)
        print("1. CS under fmpy, 1 ms steps (setReal 2, doStep, getReal 2), median of", args.repeat)
        print(f"   MaggiRobotNative.fmu   {r:8.2f} µs/step")
        print(f"   trivial 2-state FMU    {o:8.2f} µs/step")
        print(f"   ratio                  {r / o:8.3f}  (goal <= 1.1)")
        ns = driver_ns(tmp, args.driver_steps, max(args.repeat, 1))
        print("2. C driver, fmi2DoStep of 1 ms = one RK4 sub-step (4 right-hand sides), of", len(ns), "runs")
        print(f"   median {statistics.median(ns):6.1f}  min {min(ns):6.1f} ns per step  (goal <= 100 ns)")
        te, M, ref = validation.manoeuvre_zoh(0.01)
        t_cs, rows = cs_manoeuvre(robot, te, M, tmp)
        err_cs = max(
            float(np.max(np.abs(rows[:, 0] - ref["xA"]))), float(np.max(np.abs(rows[:, 1] - ref["yA"])))
        )
        print(f"3. the paper's manoeuvre ({len(te) - 1} torque changes, 10 ms zero-order hold)")
        print(f"   CS, 10 ms steps           {t_cs:7.3f} s   max position error {err_cs:.2e} m")
        for rtol in (1e-10, 1e-12):
            t0 = time.perf_counter()
            err = validation.me_manoeuvre_error(robot, rtol, zoh=(te, M, ref))
            dt = time.perf_counter() - t0
            print(f"   ME, CVode rtol={rtol:g}    {dt:7.3f} s   max position error {err:.2e} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
