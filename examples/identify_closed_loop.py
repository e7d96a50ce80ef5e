"""Close the loop: identify a robot from its noisy log, then track the paper's manoeuvre with it.

1. ``examples/identification.toml`` runs through the robot FMU (``maggibot simulate``): 30 s of
   exciting motion of a robot whose frame is not the paper's, wheel rates logged with
   sigma = 0.005 rad/s noise at 100 Hz.
2. ``maggibot identify`` (the library call) fits m4, l2, Iz4, f1, f2 to that log.
3. The tracking controller drives the true robot through the paper's manoeuvre (reference
   solver), once with the paper's values as its model and once with the identified ones (and
   with the true ones, the ideal).  Printed: the position error and how much torque the
   feedback had to add to the model's feed-forward (RMS over both wheels).

    python examples/identify_closed_loop.py [--build-dir build]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from maggibot.core.params import Params
from maggibot.cosim.run import run_scenario
from maggibot.cosim.scenario import load_scenario
from maggibot.numerics import identify as idf
from maggibot.numerics.tracking import controller_for, track_reference

HERE = Path(__file__).resolve().parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build-dir", type=Path, default=Path("build"))
    args = ap.parse_args()
    sc = load_scenario(HERE / "identification.toml")
    true = sc.params
    log = args.build_dir / "identification.mcap"
    run_scenario(sc, log, build_dir=args.build_dir)
    meas = idf.read_log(log)
    result = idf.identify(meas, idf.known_params(meas))
    print(f"identified from {log} ({result.samples} samples, rms residual {result.rms_residual:.3g} N.m):")
    paper = Params(rolling_model=true.rolling_model)
    print(f"{'':>5} {'true':>9} {'paper':>9} {'identified':>11}  95 % interval")
    for name, e in result.params.items():
        print(
            f"{name:>5} {getattr(true, name):>9.4g} {getattr(paper, name):>9.4g} {e.value:>11.4g}"
            f"  [{e.ci95[0]:.4g}, {e.ci95[1]:.4g}]"
        )
    models = {"paper's values": paper, "identified": result.identified_params(), "true values": true}
    print("\npaper's manoeuvre on the true robot under the tracking controller:")
    print(
        f"{'controller model':<16} {'max error':>10} {'rms error':>10} {'final':>8} {'feedback torque':>16}"
    )
    for label, model in models.items():
        ctl = controller_for(model)
        res = track_reference(true, ctl)
        s = res.summary()
        ff = np.array([ctl.ref.feed_forward(model, float(t)) for t in res.t])
        fb = float(np.sqrt(np.mean((res.M - ff) ** 2)))
        print(
            f"{label:<16} {1e3 * s['e_max']:>7.3f} mm {1e3 * s['e_rms']:>7.3f} mm"
            f" {1e3 * s['e_final']:>5.3f} mm {1e3 * fb:>11.2f} mN.m"
        )


if __name__ == "__main__":
    main()
