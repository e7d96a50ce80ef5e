"""Build ``examples/tracking.ssp`` (controller FMU + robot FMU + parameter set) and run it with fmpy.

The robot is the native C FMU where a C compiler is available, else the pythonfmu one.

    python examples/build_tracking_ssp.py [--out examples/tracking.ssp] [--no-run]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from maggibot.core import control_law as control
from maggibot.core.params import Params
from maggibot.cosim import ssp
from maggibot.fmus.controller import build_controller_fmu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("tracking.ssp"))
    ap.add_argument("--no-run", action="store_true", help="only build the package")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        try:
            from maggibot.fmus.native import build_native_fmu

            robot = build_native_fmu(Path(tmp))
        except Exception as exc:
            from maggibot.fmus import build_fmu

            print(f"native FMU not built ({exc}); using MaggiRobot.fmu (pythonfmu)")
            robot = build_fmu(Path(tmp))
        ctl = build_controller_fmu(Path(tmp))
        plant = Params()
        pkg = ssp.build_ssp(args.out, robot, ctl, plant, control.mismatched(plant))
    print(f"wrote {pkg} (robot: {robot.name})")
    if not args.no_run:
        s = ssp.summary(ssp.simulate(pkg))
        print(
            f"fmpy SSP master: max error {s['e_max'] * 1000:.3f} mm, RMS {s['e_rms'] * 1000:.3f} mm, "
            f"final {s['e_final'] * 1000:.3f} mm, torque peaks {s['M1_peak']:.4f} / {s['M2_peak']:.4f} N.m"
        )


if __name__ == "__main__":
    main()
