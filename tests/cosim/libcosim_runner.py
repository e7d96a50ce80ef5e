"""Run an FMU or an SSP in DNV's libcosim (libcosimpy) and print the samples as JSON.

Run as a subprocess by ``test_libcosim.py``: libcosim and pythonfmu both free their objects at
interpreter exit in an order that can abort the process after the results are printed, so the
script leaves with ``os._exit`` once the JSON is flushed.

    python libcosim_runner.py fmu PATH STEPS STEP M1 M2 NAME...   # one FMU, constant inputs
    python libcosim_runner.py ssp PATH STEPS                       # an SSP, no step size passed
"""

from __future__ import annotations

import json
import os
import sys

from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave


def _refs(ex: CosimExecution, index: int) -> dict[str, int]:
    return {v.name.decode(): v.reference for v in ex.slave_variables(index)}


def main(argv: list[str]) -> dict[str, object]:
    log_output_level(CosimLogLevel.ERROR)
    mode, path, steps = argv[0], argv[1], int(argv[2])
    if mode == "fmu":
        step, m1, m2, names = float(argv[3]), float(argv[4]), float(argv[5]), argv[6:]
        ex = CosimExecution.from_step_size(round(step * 1e9))  # [ns]
        index = ex.add_local_slave(CosimLocalSlave(fmu_path=path, instance_name="robot"))
        refs = _refs(ex, index)
        ex.real_initial_value(index, refs["M1"], m1)
        ex.real_initial_value(index, refs["M2"], m2)
        wanted = {"robot": names}
    else:
        ex = CosimExecution.from_ssp_file(path)  # the step size comes from the package
        wanted = {"robot": ["xA", "yA", "beta", "m4", "rolling_model"], "controller": ["e_pos", "M1", "m4"]}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    indices = {name: ex.slave_index_from_instance_name(name) for name in wanted}
    refs = {name: _refs(ex, i) for name, i in indices.items()}
    out: dict[str, list[float]] = {f"{c}.{n}": [] for c, ns in wanted.items() for n in ns}
    for _ in range(steps):
        if not ex.step():
            raise SystemExit("libcosim: step failed")
        for c, ns in wanted.items():
            reals = [n for n in ns if n != "rolling_model"]
            for n, v in zip(
                reals, obs.last_real_values(indices[c], [refs[c][n] for n in reals]), strict=True
            ):
                out[f"{c}.{n}"].append(v)
            if "rolling_model" in ns:
                out[f"{c}.rolling_model"].append(
                    obs.last_integer_values(indices[c], [refs[c]["rolling_model"]])[0]
                )
    return {"status": ex.status().current_time, "samples": out}


if __name__ == "__main__":
    result = main(sys.argv[1:])
    sys.stdout.write(json.dumps(result))
    sys.stdout.flush()
    os._exit(0)
