"""The paper's errata: each found by derivation, with its numerical effect on the manoeuvre.

Run ``python -m maggibot.paper.errata`` to print the table that docs/errata.md quotes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from ..core import model
from ..core.params import PAPER, Params
from ..numerics import reference
from ..numerics.manoeuvre import Manoeuvre
from ..symbolic import derivation as d


@dataclass(frozen=True)
class Erratum:
    id: str
    where: str
    printed: str
    correct: str
    evidence: str
    test: str
    #: residual equations (LHS - RHS, symmetric robot) with only this erratum left in
    residual: Callable[[], sp.Matrix]
    #: variables of the residual: "virtual" = (beta, alpha) rates, "wheels" = (alpha1, alpha2)
    coords: str


ERRATA: tuple[Erratum, ...] = (
    Erratum(
        "E1",
        "definition of h1, under (1.5); used in (1.5) and (1.11)",
        "h1 = r1 l1^-1  (= r / l1)",
        "h1 = l1 / r",
        "alpha1,2 = alpha +- h1 beta must reproduce (2.5), beta_dot = r (alpha1_dot - alpha2_dot) / (2 l1), "
        "which gives h1 = l1 / r; with r / l1 the (1.11) yaw equation disagrees with the Maggi form.",
        "tests/paper/test_errata.py::test_E1_h1",
        lambda: d.printed_1_11(h1_printed=True, gyro_printed=False),
        "virtual",
    ),
    Erratum(
        "E2",
        "(1.11), third line (yaw equation), velocity term",
        "- m4 l2 r alpha_ddot beta_dot",
        "- m4 l2 r alpha_dot beta_dot",
        "dimensions: m4 l2 r alpha_ddot beta_dot is kg m^2 s^-3, the equation is in N m = kg m^2 s^-2; "
        "the term is the nonholonomic coupling whose power cancels that of + m4 l2 r beta_dot^2 in "
        "the fourth line; the reduced form T^T (1.6) gives alpha_dot.",
        "tests/paper/test_errata.py::test_E2_gyro_1_11",
        lambda: d.printed_1_11(h1_printed=False, gyro_printed=True),
        "virtual",
    ),
    Erratum(
        "E3",
        "(2.9), both lines, yaw-inertia term",
        "(2 m1 l1^2 + m4 l2^2 + 2 Ix1 + Iz4) r/(2 l1) (alpha1_ddot - alpha2_ddot)",
        "(2 m1 l1^2 + m4 l2^2 + 2 Ix1 + Iz4) (r/(2 l1))^2 (alpha1_ddot - alpha2_ddot)",
        "Maggi's sum C_i3 [d/dt dE/dbeta_dot - dE/dbeta] brings C_i3 = +-r/(2 l1) times "
        "J beta_ddot = J r/(2 l1) (alpha1_ddot - alpha2_ddot): the factor appears twice; the printed "
        "mass matrix is not C M C^T and not symmetric positive definite in general.",
        "tests/paper/test_errata.py::test_E3_yaw_2_9",
        lambda: d.printed_2_9(yaw_printed=True, gyro_printed=False),
        "wheels",
    ),
    Erratum(
        "E4",
        "(2.9), both lines, velocity term",
        "2 m4 (r/(2 l1))^2 r l2 (alpha2_dot - alpha1_dot) alpha2_dot   (and 1 <-> 2)",
        "m4 (r/(2 l1))^2 r l2 (alpha2_dot - alpha1_dot) alpha2_dot   (and 1 <-> 2)",
        "the Maggi equations are (1/2) line4 +- (r/(2 l1)) line3 of the corrected (1.11); their "
        "velocity terms m4 l2 r beta_dot (beta_dot/2 -+ vA/(2 l1)) give the factor 1, not 2.",
        "tests/paper/test_errata.py::test_E4_gyro_2_9",
        lambda: d.printed_2_9(yaw_printed=False, gyro_printed=True),
        "wheels",
    ),
)


_ARGS = (
    d.m1,
    d.m4,
    d.r,
    d.l1,
    d.l2,
    d.Iz1,
    d.Ix1,
    d.Iz4,
    d.R1,
    d.R2,
    d.beta_d,
    d.beta_dd,
    d.alpha_d,
    d.alpha_dd,
    d.alpha1_d,
    d.alpha2_d,
    d.alpha1_dd,
    d.alpha2_dd,
)


@cache
def _torque_function(eid: str) -> Callable[..., tuple[float, float]]:
    """M1, M2 solved from the erratum's residual, as a numeric function of _ARGS."""
    e = next(x for x in ERRATA if x.id == eid)
    sol = sp.solve(list(e.residual()), [d.M1, d.M2], dict=True)[0]
    f = sp.lambdify(_ARGS, (sol[d.M1], sol[d.M2]), "math")
    return f  # type: ignore[no-any-return]


@dataclass(frozen=True)
class Effect:
    """Effect of one erratum on the paper's manoeuvre (default parameters)."""

    max_dM: float  # max |M_printed - M_correct| over both wheels [N.m]
    arc_M1: float  # steady-arc M1 with the erratum [N.m]
    arc_M2: float
    final_position_error: float  # |A_end - A_commanded_end| driving with those torques [m]


def effect(eid: str, p: Params | None = None, man: Manoeuvre | None = None, dt: float = 0.01) -> Effect:
    """Inverse-dynamics torques with only this erratum, and the robot driven by them."""
    p = p or PAPER
    man = man or Manoeuvre()
    f = _torque_function(eid)
    s = man.sample(p, dt=dt)
    n = s["t"].size

    def torques_at(sample: dict[str, float]) -> tuple[float, float]:
        R1, R2 = model.rolling_torques(p, sample["alpha1_dot"], sample["alpha2_dot"])
        return f(
            p.m1,
            p.m4,
            p.r,
            p.l1,
            p.l2,
            p.Iz1,
            p.Ix1,
            p.Iz4,
            R1,
            R2,
            sample["beta_dot"],
            sample["beta_ddot"],
            sample["alpha_dot"],
            sample["alpha_ddot"],
            sample["alpha1_dot"],
            sample["alpha2_dot"],
            sample["alpha1_ddot"],
            sample["alpha2_ddot"],
        )

    def at(t: float) -> dict[str, float]:
        v, vd, w, wd = man.profile(t)
        a1d, a2d = model.wheel_rates(p, v, w)
        a1dd, a2dd = model.wheel_rates(p, vd, wd)
        return {
            "beta_dot": w,
            "beta_ddot": wd,
            "alpha_dot": v / p.r,
            "alpha_ddot": vd / p.r,
            "alpha1_dot": a1d,
            "alpha2_dot": a2d,
            "alpha1_ddot": a1dd,
            "alpha2_ddot": a2dd,
        }

    bad = np.array([torques_at(at(float(t))) for t in s["t"]])
    feed_forward = man.torque_function(p)
    good = np.array([feed_forward(float(t)) for t in s["t"]])
    arc = next(ph for ph in man.phases if ph[0] == "arc")
    tm = 0.5 * (arc[1] + arc[2])
    arc_bad = torques_at(at(tm))

    def drive(t: float) -> tuple[float, float]:
        return torques_at(at(t))

    traj = reference.simulate(p, drive, man.duration, t_eval=[man.duration], breakpoints=man.breakpoints)
    dx = float(traj["xA"][-1] - s["xA"][n - 1])
    dy = float(traj["yA"][-1] - s["yA"][n - 1])
    return Effect(float(np.max(np.abs(bad - good))), arc_bad[0], arc_bad[1], float(np.hypot(dx, dy)))


def main() -> None:
    print(f"{'id':<4} {'max |dM| [N.m]':>15} {'arc M1':>9} {'arc M2':>9} {'end error [m]':>14}")
    for e in ERRATA:
        ef = effect(e.id)
        err = ef.final_position_error
        print(f"{e.id:<4} {ef.max_dM:>15.6f} {ef.arc_M1:>9.5f} {ef.arc_M2:>9.5f} {err:>14.4f}")


if __name__ == "__main__":
    main()
