"""The robot's equations of motion in plain float arithmetic.

This is the numeric form of the Maggi equations derived symbolically in
:mod:`maggibot.symbolic.derivation` (the single physical definition); the tests check every
function here against that derivation at random states.  No numpy on purpose: it runs
inside the FMU's ``do_step`` for 7 states, where float math is several times faster.

Conventions (fixed by the signs of the paper's equations (1.5) and (2.5)):

* world frame X, Y, Z up; ``beta`` is the heading of the frame from X, counter-clockwise;
* ``A`` is the axle midpoint, heading ``e = (cos beta, sin beta)``, left ``n = (-sin beta, cos beta)``;
* wheel 1 is the RIGHT wheel (at ``A - l1 n``), wheel 2 the LEFT wheel (at ``A + l1 n``), so
  ``beta_dot = r (alpha1_dot - alpha2_dot) / (2 l1)``; positive wheel rates drive forward;
* the frame's centre of mass lies ``l2`` BEHIND A (at ``A - l2 e``).

Quasi-velocities: ``vA = r (alpha1_dot + alpha2_dot) / 2``, ``omega = beta_dot``.
In those, with ``m = m1 + m2 + m4`` and ``Jb = (m1 + m2) l1^2 + m4 l2^2 + Iz4 + Ix1 + Ix2``:

    F := m vA' + (m1 - m2) l1 omega' + m4 l2 omega^2          (longitudinal, T_10 + T_20)
    G := (m1 - m2) l1 vA' + Jb omega' - m4 l2 vA omega          (yaw moment, l1 (T_10 - T_20))
    Iz1 alpha1'' = M1 - R1 - r T_10,   Iz2 alpha2'' = M2 - R2 - r T_20

and the Maggi equations are ``(r/2) F +- (r/(2 l1)) G + Iz_i alpha_i'' = M_i - R_i``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from . import _generated
from .params import REAL_NAMES, Params, mass_matrix, yaw_inertia

#: Names of the 7 ODE states, in order.
STATE_NAMES = ("xA", "yA", "beta", "alpha1", "alpha2", "alpha1_dot", "alpha2_dot")
#: Names of the derived outputs of :meth:`Dynamics.outputs`, in the order of :meth:`Dynamics.output_values`.
DERIVED_NAMES = (
    "beta_dot",
    "vA",
    "alpha1_ddot",
    "alpha2_ddot",
    "T_P",
    "T_10",
    "T_20",
    "lambda1",
    "lambda2",
    "E",
    "mu_req1",
    "mu_req2",
    "slip_margin1",
    "slip_margin2",
)


def kinematics(
    p: Params, beta: float, alpha1_dot: float, alpha2_dot: float
) -> tuple[float, float, float, float]:
    """Eq. (2.5): (xA_dot [m/s], yA_dot [m/s], beta_dot [rad/s], vA [m/s])."""
    vA = 0.5 * p.r * (alpha1_dot + alpha2_dot)
    beta_dot = p.r * (alpha1_dot - alpha2_dot) / (2.0 * p.l1)
    return vA * math.cos(beta), vA * math.sin(beta), beta_dot, vA


def wheel_rates(p: Params, vA: float, beta_dot: float) -> tuple[float, float]:
    """Inverse of (2.5): wheel rates (alpha1_dot, alpha2_dot) [rad/s] from vA [m/s], beta_dot [rad/s]."""
    return (vA + p.l1 * beta_dot) / p.r, (vA - p.l1 * beta_dot) / p.r


def rolling_torques(p: Params, alpha1_dot: float, alpha2_dot: float) -> tuple[float, float]:
    """Rolling-resistance torques (R1, R2) [N.m] opposing the wheels' spin.

    ``paper``: constant N f (valid only while a wheel rolls forward);
    ``smooth``: N f tanh(alpha_dot / rolling_eps), which is N f when rolling forward faster
    than a few rolling_eps, reverses sign with the wheel and is zero at rest.  The law is
    :func:`maggibot.symbolic.derivation.rolling_torques`, printed into :mod:`._generated`.
    """
    law = _generated.ROLLING_TORQUES[p.rolling_model]
    return law(p.N1, p.N2, p.f1, p.f2, p.rolling_eps, alpha1_dot, alpha2_dot)


def velocity_terms(p: Params, alpha1_dot: float, alpha2_dot: float) -> tuple[float, float]:
    """Velocity (gyroscopic) terms of the Maggi equations, per wheel [N.m]."""
    k = p.r / 2.0
    g = p.r / (2.0 * p.l1)
    v = k * (alpha1_dot + alpha2_dot)
    w = g * (alpha1_dot - alpha2_dot)
    c = p.m4 * p.l2 * w
    return c * (k * w - g * v), c * (k * w + g * v)


def forward(p: Params, alpha1_dot: float, alpha2_dot: float, M1: float, M2: float) -> tuple[float, float]:
    """Forward dynamics: wheel angular accelerations [rad/s2] from torques [N.m]."""
    (a, b), (_, d) = mass_matrix(p)
    c1, c2 = velocity_terms(p, alpha1_dot, alpha2_dot)
    R1, R2 = rolling_torques(p, alpha1_dot, alpha2_dot)
    u1 = M1 - R1 - c1
    u2 = M2 - R2 - c2
    det = a * d - b * b
    return (d * u1 - b * u2) / det, (a * u2 - b * u1) / det


def inverse(
    p: Params, alpha1_dot: float, alpha2_dot: float, alpha1_ddot: float, alpha2_ddot: float
) -> tuple[float, float]:
    """Inverse dynamics (the converse problem): torques (M1, M2) [N.m] from wheel rates and accelerations."""
    (a, b), (_, d) = mass_matrix(p)
    c1, c2 = velocity_terms(p, alpha1_dot, alpha2_dot)
    R1, R2 = rolling_torques(p, alpha1_dot, alpha2_dot)
    return a * alpha1_ddot + b * alpha2_ddot + c1 + R1, b * alpha1_ddot + d * alpha2_ddot + c2 + R2


def inverse_v(p: Params, vA: float, beta_dot: float, vA_dot: float, beta_ddot: float) -> tuple[float, float]:
    """Inverse dynamics from vA [m/s], beta_dot [rad/s] and their rates: torques (M1, M2) [N.m]."""
    a1d, a2d = wheel_rates(p, vA, beta_dot)
    a1dd, a2dd = wheel_rates(p, vA_dot, beta_ddot)
    return inverse(p, a1d, a2d, a1dd, a2dd)


@dataclass(frozen=True)
class ContactForces:
    """Forces of the road on the robot [N] (the Lagrange multipliers).

    T_P: lateral force along the left normal n, both wheels together (only the sum is
    determined by a rigid axle); T_10, T_20: longitudinal force on wheel 1 and 2 along e;
    lambda1, lambda2: the total horizontal force in world X, Y (the paper's multipliers).
    """

    T_P: float
    T_10: float
    T_20: float
    lambda1: float
    lambda2: float


def contact_forces(
    p: Params,
    beta: float,
    alpha1_dot: float,
    alpha2_dot: float,
    alpha1_ddot: float,
    alpha2_ddot: float,
    M1: float,
    M2: float,
) -> ContactForces:
    """Contact forces [N] for a state, its wheel accelerations and the torques."""
    R1, R2 = rolling_torques(p, alpha1_dot, alpha2_dot)
    T_10 = (M1 - R1 - p.Iz1 * alpha1_ddot) / p.r
    T_20 = (M2 - R2 - p.Iz2 * alpha2_ddot) / p.r
    v = 0.5 * p.r * (alpha1_dot + alpha2_dot)
    w = p.r * (alpha1_dot - alpha2_dot) / (2.0 * p.l1)
    w_dot = p.r * (alpha1_ddot - alpha2_ddot) / (2.0 * p.l1)
    T_P = (p.m1 + p.m2 + p.m4) * v * w + (p.m1 - p.m2) * p.l1 * w * w - p.m4 * p.l2 * w_dot
    c, s = math.cos(beta), math.sin(beta)
    T_long = T_10 + T_20
    return ContactForces(T_P, T_10, T_20, c * T_long - s * T_P, s * T_long + c * T_P)


def friction_use(p: Params, T_P: float, T_10: float, T_20: float) -> tuple[float, float, float, float]:
    """(mu_req1, mu_req2, slip_margin1, slip_margin2) [-] from the contact forces [N].

    The friction coefficient wheel i needs, ``|(T_i0, T_Pi)| / N_i``, with the lateral force
    split in proportion to the loads, ``T_Pi = T_P N_i / (N1 + N2)`` (so ``T_Pi / N_i`` is the
    same for both wheels), and the margin to the floor, ``1 - mu_req_i / mu`` (``-mu_req_i`` on a
    frictionless floor, mu = 0: negative whenever the wheel needs a force).
    """
    lateral = T_P / (p.N1 + p.N2)
    mu_req1 = math.hypot(T_10 / p.N1, lateral)
    mu_req2 = math.hypot(T_20 / p.N2, lateral)
    one, inv_mu = _margin_constants(p)
    return mu_req1, mu_req2, one - inv_mu * mu_req1, one - inv_mu * mu_req2


def _margin_constants(p: Params) -> tuple[float, float]:
    """(a, b) with slip_margin = a - b mu_req: (1, 1/mu) for mu > 0, (0, 1) for mu = 0."""
    return (1.0, 1.0 / p.mu) if p.mu > 0.0 else (0.0, 1.0)


def kinetic_energy(p: Params, alpha1_dot: float, alpha2_dot: float) -> float:
    """Kinetic energy E [J] of frame and wheels."""
    v = 0.5 * p.r * (alpha1_dot + alpha2_dot)
    w = p.r * (alpha1_dot - alpha2_dot) / (2.0 * p.l1)
    m = p.m1 + p.m2 + p.m4
    return (
        0.5 * m * v * v
        + (p.m1 - p.m2) * p.l1 * v * w
        + 0.5 * yaw_inertia(p) * w * w
        + 0.5 * p.Iz1 * alpha1_dot**2
        + 0.5 * p.Iz2 * alpha2_dot**2
    )


def input_power(M1: float, M2: float, alpha1_dot: float, alpha2_dot: float) -> float:
    """Mechanical power delivered by the two drives [W]."""
    return M1 * alpha1_dot + M2 * alpha2_dot


def rolling_loss_power(p: Params, alpha1_dot: float, alpha2_dot: float) -> float:
    """Power dissipated by rolling resistance [W] (negative if the paper model pushes a reversing wheel)."""
    R1, R2 = rolling_torques(p, alpha1_dot, alpha2_dot)
    return R1 * alpha1_dot + R2 * alpha2_dot


class Dynamics:
    """The 7-state ODE with the parameter-dependent constants computed once.

    State ``x = [xA, yA, beta, alpha1, alpha2, alpha1_dot, alpha2_dot]``.  The fast paths are
    generated from the derivation (:mod:`maggibot.symbolic.codegen_python` ->
    :mod:`maggibot.core._generated`), one set per rolling model, with this parameter set's
    constants bound (plain attributes, so a call is one Python call):

    * ``accelerations(a1d, a2d, M1, M2)``: wheel angular accelerations [rad/s2];
    * ``rhs(x, M1, M2)``: time derivative of the state for torques M1, M2 [N.m];
    * ``rk4(x, M1, M2, step_size, n)``: advance x by step_size [s] in n classical RK4
      sub-steps, torques held: the fast path of the FMU's ``do_step``, RK4 on ``rhs`` unrolled
      on scalars with the same operations in the same order (the same bits as
      :func:`maggibot.core.integrator.rk4` on ``rhs``; tested);
    * ``output_values(x, M1, M2)``: :meth:`outputs` as a tuple in the order of
      :data:`DERIVED_NAMES` (equal to it to rounding; tested), the FMU's output getters;
    * ``mu_req_sq(x, M1, M2)``: (mu_req1², mu_req2²) alone, the FMU's cheap slip test (wheel i
      slips when ``mu_req_i² > mu²``; equal to the outputs' mu_req squared to rounding; tested).
    """

    __slots__ = ("accelerations", "mu_req_sq", "output_values", "p", "rhs", "rk4", "stiffness")

    accelerations: Callable[[float, float, float, float], tuple[float, float]]
    rhs: Callable[[Sequence[float], float, float], list[float]]
    rk4: Callable[[Sequence[float], float, float, float, int], list[float]]
    output_values: Callable[[Sequence[float], float, float], tuple[float, ...]]
    mu_req_sq: Callable[[Sequence[float], float, float], tuple[float, float]]
    #: Smooth rolling model: bound of |d alpha_ddot / d alpha_dot| [1/s]
    #: (derivation.smooth_stiffness); both FMUs choose their fine sub-steps from it.
    stiffness: float

    def __init__(self, p: Params) -> None:
        self.p = p
        k, self.stiffness = _generated.setup(*(float(getattr(p, n)) for n in REAL_NAMES))
        fns = _generated.FACTORIES[p.rolling_model](k)
        self.accelerations, self.rhs, self.rk4, self.output_values, self.mu_req_sq = fns

    def outputs(self, x: list[float] | tuple[float, ...], M1: float, M2: float) -> dict[str, float]:
        """All derived quantities at a state (names as in the FMU), from the hand-written
        functions of this module (the slow path :meth:`output_values` is tested against)."""
        p = self.p
        beta, a1d, a2d = x[2], x[5], x[6]
        a1dd, a2dd = forward(p, a1d, a2d, M1, M2)
        f = contact_forces(p, beta, a1d, a2d, a1dd, a2dd, M1, M2)
        mu1, mu2, s1, s2 = friction_use(p, f.T_P, f.T_10, f.T_20)
        _, _, beta_dot, vA = kinematics(p, beta, a1d, a2d)
        return {
            "beta_dot": beta_dot,
            "vA": vA,
            "alpha1_ddot": a1dd,
            "alpha2_ddot": a2dd,
            "T_P": f.T_P,
            "T_10": f.T_10,
            "T_20": f.T_20,
            "lambda1": f.lambda1,
            "lambda2": f.lambda2,
            "E": kinetic_energy(p, a1d, a2d),
            "mu_req1": mu1,
            "mu_req2": mu2,
            "slip_margin1": s1,
            "slip_margin2": s2,
        }
