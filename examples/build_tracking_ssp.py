"""Build ``examples/tracking.ssp`` (controller FMU + robot FMU + parameter set) and run it with fmpy.

The robot is the native C FMU where a C compiler is available, else the pythonfmu one.
The same package as ``maggibot build --ssp --out DIR`` (``DIR/tracking.ssp``).

    python examples/build_tracking_ssp.py [--out examples/tracking.ssp] [--no-run]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from maggibot.cosim import ssp


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("tracking.ssp"))
    ap.add_argument("--no-run", action="store_true", help="only build the package")
    args = ap.parse_args()
    pkg, robot = ssp.build_tracking_ssp(args.out.parent)
    if pkg != args.out:
        pkg = pkg.replace(args.out)
    print(f"wrote {pkg} (robot: {robot})")
    if not args.no_run:
        s = ssp.summary(ssp.simulate(pkg))
        print(
            f"fmpy SSP master: max error {s['e_max'] * 1000:.3f} mm, RMS {s['e_rms'] * 1000:.3f} mm, "
            f"final {s['e_final'] * 1000:.3f} mm, torque peaks {s['M1_peak']:.4f} / {s['M2_peak']:.4f} N.m"
        )


if __name__ == "__main__":
    main()
