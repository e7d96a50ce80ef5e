"""Co-simulate MaggiController.fmu and MaggiRobot.fmu with fmpy, step by step, into an MCAP log.

The paper's manoeuvre; the controller's model has m4 and Iz4 20 % too large and the robot
starts 5 cm to the left of the path.  Prints the max and RMS position error and the torque
peaks; the log (open it in Foxglove) holds the driven and the commanded path.

    python examples/cosim_tracking.py [--out build/cosim] [--mismatch 1.2] [--offset 0.05]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from maggibot.core import control_law as control
from maggibot.core.params import Params
from maggibot.cosim import closed_loop as cosim
from maggibot.fmus import build_fmu
from maggibot.fmus.controller import build_controller_fmu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("build/cosim"), help="folder for the FMUs and the log")
    ap.add_argument("--mismatch", type=float, default=1.2, help="controller's m4, Iz4 = factor x true")
    ap.add_argument("--offset", type=float, default=0.05, help="initial lateral offset yA_0 [m]")
    ap.add_argument("--step", type=float, default=0.01, help="communication step [s]")
    args = ap.parse_args()

    robot = build_fmu(args.out)
    ctl = build_controller_fmu(args.out)
    plant = Params()
    log = args.out / "tracking.mcap"
    res = cosim.cosimulate(
        robot, ctl, plant, control.mismatched(plant, args.mismatch),
        x0=[0.0, args.offset, 0.0, 0.0, 0.0, 0.0, 0.0], step=args.step, mcap=log,
    )  # fmt: skip
    s = res.summary()
    print(f"controller model: m4, Iz4 x {args.mismatch}; initial offset {args.offset} m; step {args.step} s")
    print(f"max position error   {s['e_max'] * 1000:8.3f} mm")
    print(f"RMS position error   {s['e_rms'] * 1000:8.3f} mm")
    print(f"final position error {s['e_final'] * 1000:8.3f} mm")
    print(f"torque peaks         M1 {s['M1_peak']:.4f} N.m, M2 {s['M2_peak']:.4f} N.m")
    print(f"wrote {log}")


if __name__ == "__main__":
    main()
