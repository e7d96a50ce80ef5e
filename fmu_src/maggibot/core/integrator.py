"""The integrator inside the FMU's ``do_step``: classical Runge-Kutta 4 with fixed sub-steps.

Pure-Python floats (no numpy): the state has 7 entries, where list arithmetic is faster than
array dispatch.  A communication step ``H`` is split into ``n = ceil(H / MAX_SUBSTEP)`` equal
sub-steps, so the result depends on the master's step only through the RK4 truncation error
(below 1e-12 m over the paper's manoeuvre at ``MAX_SUBSTEP``, 3e-11 m on the validation's
random profiles; see the README).  Fixed
sub-steps make a replay after a state rollback bit-identical.
"""

from __future__ import annotations

import math
from collections.abc import Callable

#: Longest internal RK4 sub-step [s] (as the native FMU's): keeps the RK4 truncation error
#: below the validation tolerance of 1e-9 m on any seeded profile (2.5 ms did not: issue 15).
MAX_SUBSTEP = 1.0e-3

Rhs = Callable[[list[float], float, float], list[float]]


def substeps(step_size: float, max_substep: float = MAX_SUBSTEP) -> int:
    """Number of equal RK4 sub-steps for a communication step of ``step_size`` [s]."""
    # the small relative slack keeps e.g. 0.01 / 0.0025 at 4, not 5, despite rounding
    return max(1, math.ceil(step_size / max_substep * (1.0 - 1e-12)))


def rk4(rhs: Rhs, x: list[float], M1: float, M2: float, step_size: float, n: int) -> list[float]:
    """Advance state ``x`` by ``step_size`` [s] in ``n`` RK4 sub-steps, torques M1, M2 [N.m] held."""
    h = step_size / n
    h2 = 0.5 * h
    h6 = h / 6.0
    for _ in range(n):
        k1 = rhs(x, M1, M2)
        k2 = rhs([a + h2 * b for a, b in zip(x, k1)], M1, M2)  # noqa: B905 (equal lengths, hot loop)
        k3 = rhs([a + h2 * b for a, b in zip(x, k2)], M1, M2)  # noqa: B905
        k4 = rhs([a + h * b for a, b in zip(x, k3)], M1, M2)  # noqa: B905
        x = [a + h6 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]  # noqa: B905
    return x


#: Largest sub-step times stiffness where the smooth rolling model's tanh is steep.
STIFF_STEP = 0.01
#: |alpha_dot| / rolling_eps beyond which tanh is flat to 1e-6 (sech^2 < 1e-6 from 7.3).
FLAT_TANH = 8.0


def smooth_substeps(
    step_size: float,
    rates: tuple[float, float],
    accelerations: tuple[float, float],
    rolling_eps: float,
    stiffness: float,
) -> int:
    """Sub-steps for the smooth rolling model: fine (``stiffness * h <= STIFF_STEP``) when a
    wheel rate [rad/s] may come within ``FLAT_TANH * rolling_eps`` of zero during the step,
    where the tanh makes the ODE stiff; ``stiffness`` [1/s] bounds d(alpha_ddot)/d(alpha_dot)."""
    n = substeps(step_size)
    closest = min(abs(w) - 2.0 * abs(a) * step_size for w, a in zip(rates, accelerations, strict=True))
    if closest < FLAT_TANH * rolling_eps:
        n = max(n, math.ceil(step_size * stiffness / STIFF_STEP))
    return n


#: Longest communication step an FMU accepts [s] (as the native FMU: 1e7 sub-steps of 1 ms).
MAX_STEP_SIZE = 1.0e4
#: Most RK4 sub-steps one communication step may take (bounds the work of one fmi2DoStep).
MAX_SUBSTEPS = 10_000_000
