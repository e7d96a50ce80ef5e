"""How the identification's accuracy grows with wheel-rate noise and run duration.

The robot of ``examples/identification.toml`` (paper rolling model) under the excitation,
simulated once per duration with the reference solver; then ``SEEDS`` noise draws per noise
level.  Printed per cell: the largest relative error over the draws of m4, l2, Iz4, f1, f2 [%],
and how often the 95 % interval held the true value.

    python examples/identify_accuracy.py
"""

from __future__ import annotations

import numpy as np

from maggibot.core.control_law import TrackingController
from maggibot.core.params import Params
from maggibot.numerics import identify as idf
from maggibot.numerics.excitation import Excitation
from maggibot.numerics.tracking import track_reference

TRUE = Params(rolling_model="paper", m4=6.3, l2=0.09, Iz4=0.18, f1=0.012, f2=0.009)
KNOWN = Params(rolling_model="paper")
SIGMAS = (0.005, 0.02, 0.05)  # [rad/s]
DURATIONS = (10.0, 30.0, 60.0)  # [s]
SEEDS = 20


def main() -> None:
    names = idf.PHYSICAL_NAMES
    print(f"{'sigma':>7} {'T':>5}  " + "  ".join(f"{n:>6}" for n in names) + "  ci95 held")
    for T in DURATIONS:
        ex = Excitation(duration=T)
        ctl = TrackingController(KNOWN, ex.reference(), Ts=0.01)
        w1, w2 = ex.initial_wheel_rates(TRUE.r, TRUE.l1)
        res = track_reference(TRUE, ctl, x0=[0, 0, 0, 0, 0, w1, w2])
        for sigma in SIGMAS:
            worst = dict.fromkeys(names, 0.0)
            held = 0
            for seed in range(SEEDS):
                rng = np.random.default_rng(seed)
                noisy = res.x[:, 5:7] + sigma * rng.standard_normal((res.t.size, 2))
                meas = idf.Measurement(res.t, res.M[:, 0], res.M[:, 1], noisy[:, 0], noisy[:, 1])
                out = idf.identify(meas, KNOWN)
                for n in names:
                    e = out.params[n]
                    truth = getattr(TRUE, n)
                    worst[n] = max(worst[n], abs(e.value / truth - 1))
                    held += e.ci95[0] <= truth <= e.ci95[1]
            cells = "  ".join(f"{100 * worst[n]:>6.2f}" for n in names)
            print(f"{sigma:>7.3f} {T:>5.0f}  {cells}  {100 * held / (SEEDS * len(names)):>5.0f} %")


if __name__ == "__main__":
    main()
