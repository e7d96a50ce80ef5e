"""The numbers a reader of the paper checks: key torques of Fig. 4, and the converse problem's
self-checks (round trip through the reference solver, work-energy balance)."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from ..core import model
from ..core.params import Params
from ..numerics.manoeuvre import Manoeuvre


@dataclass(frozen=True)
class KeyNumbers:
    """The numbers a reader checks against the paper's Fig. 4 [N.m]."""

    straight_M: float
    arc_M1: float
    arc_M2: float
    startup_max_M: float
    braking_min_M: float

    def rows(self) -> list[tuple[str, float, str]]:
        return [
            ("steady straight torque M1 = M2", self.straight_M, "N.m"),
            ("steady arc M1 (outer, right wheel)", self.arc_M1, "N.m"),
            ("steady arc M2 (inner, left wheel)", self.arc_M2, "N.m"),
            ("start-up peak torque", self.startup_max_M, "N.m"),
            ("braking minimum torque", self.braking_min_M, "N.m"),
        ]


def key_numbers(p: Params, man: Manoeuvre) -> KeyNumbers:
    """Torques at the middle of the straight and of the arc, and the extremes of start-up and braking."""
    torques = man.torque_function(p)
    phases = {name: (a, b) for name, a, b in man.phases}
    a, b = phases["straight"]
    st = torques(0.5 * (a + b))
    if "arc" in phases:
        a, b = phases["arc"]
        arc = torques(0.5 * (a + b))
    else:
        arc = st
    a, b = phases["start-up"]
    ts = np.linspace(a, b, 401)
    up = max(max(torques(float(t))) for t in ts)
    a, b = phases["braking"]
    ts = np.linspace(a, b, 401)
    down = min(min(torques(float(t))) for t in ts)
    return KeyNumbers(st[0], arc[0], arc[1], up, down)


@dataclass(frozen=True)
class Checks:
    """Self-checks of the converse problem on a manoeuvre."""

    round_trip_error: float  # max |A_reference - A_commanded| driving with the torques [m]
    energy_residual: float  # max |work - rolling loss - dE| over the phase ends [J]


def checks(p: Params, man: Manoeuvre, dt: float = 0.01) -> Checks:
    """Drive the reference solver with the inverse-dynamics torques and compare with the
    commanded path; integrate motor power minus rolling loss and compare with the kinetic energy."""
    from scipy.integrate import quad

    from ..numerics import reference

    s = man.sample(p, dt=dt)
    f = man.torque_function(p)
    tr = reference.simulate(p, f, man.duration, t_eval=s["t"], breakpoints=man.breakpoints)
    err = float(np.max(np.hypot(tr["xA"] - s["xA"], tr["yA"] - s["yA"])))

    def rates(t: float) -> tuple[float, float]:
        v, _, w, _ = man.profile(t)
        return model.wheel_rates(p, v, w)

    def net_power(t: float) -> float:
        a1, a2 = rates(t)
        M1, M2 = f(t)
        return model.input_power(M1, M2, a1, a2) - model.rolling_loss_power(p, a1, a2)

    E0 = model.kinetic_energy(p, *rates(0.0))
    work, worst = 0.0, 0.0
    edges = [0.0, *man.breakpoints, man.duration]
    for a, b in itertools.pairwise(edges):
        work += quad(net_power, a, b, epsabs=1e-14, epsrel=1e-13, limit=200)[0]
        worst = max(worst, abs(work - (model.kinetic_energy(p, *rates(b)) - E0)))
    return Checks(err, worst)
