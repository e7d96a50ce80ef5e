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
from dataclasses import dataclass

from .params import Params, mass_matrix, yaw_inertia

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
    than a few rolling_eps, reverses sign with the wheel and is zero at rest.
    """
    R1 = p.N1 * p.f1
    R2 = p.N2 * p.f2
    if p.rolling_model == "smooth":
        return R1 * math.tanh(alpha1_dot / p.rolling_eps), R2 * math.tanh(alpha2_dot / p.rolling_eps)
    return R1, R2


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

    State ``x = [xA, yA, beta, alpha1, alpha2, alpha1_dot, alpha2_dot]``.
    """

    __slots__ = (
        "_R1",
        "_R2",
        "_c4",
        "_eps",
        "_fric",
        "_g",
        "_i11",
        "_i12",
        "_i22",
        "_k",
        "_out",
        "_rk",
        "_smooth",
        "p",
    )

    def __init__(self, p: Params) -> None:
        self.p = p
        (a, b), (_, d) = mass_matrix(p)
        det = a * d - b * b
        self._i11, self._i12, self._i22 = d / det, -b / det, a / det
        self._k = p.r / 2.0
        self._g = p.r / (2.0 * p.l1)
        self._c4 = p.m4 * p.l2
        self._R1 = p.N1 * p.f1
        self._R2 = p.N2 * p.f2
        self._eps = p.rolling_eps
        self._smooth = p.rolling_model == "smooth"
        m = p.m1 + p.m2 + p.m4
        dl = (p.m1 - p.m2) * p.l1
        # constants of output_values: m, (m1 - m2) l1, Iz1, Iz2, 1/r, and the halves for E
        # the constants of rk4 and output_values in one tuple (one attribute load per call)
        self._rk = (
            self._k,
            self._g,
            self._c4,
            self._i11,
            self._i12,
            self._i22,
            self._R1,
            self._R2,
            self._eps,
            self._smooth,
        )
        self._out = (m, dl, p.Iz1, p.Iz2, 1.0 / p.r, 0.5 * m, 0.5 * yaw_inertia(p), 0.5 * p.Iz1, 0.5 * p.Iz2)
        # constants of the friction use: 1/N1, 1/N2, 1/(N1 + N2), slip_margin = one - inv_mu mu_req
        self._fric = (1.0 / p.N1, 1.0 / p.N2, 1.0 / (p.N1 + p.N2), *_margin_constants(p))

    def accelerations(self, a1d: float, a2d: float, M1: float, M2: float) -> tuple[float, float]:
        """Wheel angular accelerations [rad/s2]."""
        k, g = self._k, self._g
        v = k * (a1d + a2d)
        w = g * (a1d - a2d)
        c = self._c4 * w
        if self._smooth:
            u1 = M1 - self._R1 * math.tanh(a1d / self._eps) - c * (k * w - g * v)
            u2 = M2 - self._R2 * math.tanh(a2d / self._eps) - c * (k * w + g * v)
        else:
            u1 = M1 - self._R1 - c * (k * w - g * v)
            u2 = M2 - self._R2 - c * (k * w + g * v)
        return self._i11 * u1 + self._i12 * u2, self._i12 * u1 + self._i22 * u2

    def rhs(self, x: list[float] | tuple[float, ...], M1: float, M2: float) -> list[float]:
        """Time derivative of the state for torques M1, M2 [N.m]."""
        beta, a1d, a2d = x[2], x[5], x[6]
        v = self._k * (a1d + a2d)
        a1dd, a2dd = self.accelerations(a1d, a2d, M1, M2)
        return [v * math.cos(beta), v * math.sin(beta), self._g * (a1d - a2d), a1d, a2d, a1dd, a2dd]

    def outputs(self, x: list[float] | tuple[float, ...], M1: float, M2: float) -> dict[str, float]:
        """All derived quantities at a state (names as in the FMU)."""
        p = self.p
        beta, a1d, a2d = x[2], x[5], x[6]
        a1dd, a2dd = self.accelerations(a1d, a2d, M1, M2)
        f = contact_forces(p, beta, a1d, a2d, a1dd, a2dd, M1, M2)
        mu1, mu2, s1, s2 = friction_use(p, f.T_P, f.T_10, f.T_20)
        return {
            "beta_dot": self._g * (a1d - a2d),
            "vA": self._k * (a1d + a2d),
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

    def rk4(
        self, x: list[float] | tuple[float, ...], M1: float, M2: float, step_size: float, n: int
    ) -> list[float]:
        """Advance ``x`` by ``step_size`` [s] in ``n`` classical RK4 sub-steps, M1, M2 [N.m] held.

        The fast path of the FMU's ``do_step``: the same arithmetic, operation for operation, as
        RK4 on :meth:`rhs` and :meth:`accelerations` (so the same bits; tested), unrolled on
        scalars with the function calls inlined.  Only the wheel rates and beta enter the
        right-hand side, so the stage values of xA, yA, alpha1, alpha2 are never formed.
        """
        k, g, c4, i11, i12, i22, R1, R2, eps, smooth = self._rk
        cos, sin, tanh = math.cos, math.sin, math.tanh
        h = step_size / n
        h2 = 0.5 * h
        h6 = h / 6.0
        xA, yA, beta, a1, a2, w1, w2 = x
        for _ in range(n):
            # each stage: the wheel rates (p, q) and heading z there; the derivatives of
            # (xA, yA, beta, alpha1, alpha2, alpha1_dot, alpha2_dot) are (vx, vy, b, p, q, d, e),
            # with d, e as in accelerations() and v, b as in rhs()
            p1, q1, z = w1, w2, beta
            v, b1 = k * (p1 + q1), g * (p1 - q1)
            c = c4 * b1
            vx1, vy1 = v * cos(z), v * sin(z)
            u1 = M1 - (R1 * tanh(p1 / eps) if smooth else R1) - c * (k * b1 - g * v)
            u2 = M2 - (R2 * tanh(q1 / eps) if smooth else R2) - c * (k * b1 + g * v)
            d1, e1 = i11 * u1 + i12 * u2, i12 * u1 + i22 * u2
            p2, q2, z = w1 + h2 * d1, w2 + h2 * e1, beta + h2 * b1
            v, b2 = k * (p2 + q2), g * (p2 - q2)
            c = c4 * b2
            vx2, vy2 = v * cos(z), v * sin(z)
            u1 = M1 - (R1 * tanh(p2 / eps) if smooth else R1) - c * (k * b2 - g * v)
            u2 = M2 - (R2 * tanh(q2 / eps) if smooth else R2) - c * (k * b2 + g * v)
            d2, e2 = i11 * u1 + i12 * u2, i12 * u1 + i22 * u2
            p3, q3, z = w1 + h2 * d2, w2 + h2 * e2, beta + h2 * b2
            v, b3 = k * (p3 + q3), g * (p3 - q3)
            c = c4 * b3
            vx3, vy3 = v * cos(z), v * sin(z)
            u1 = M1 - (R1 * tanh(p3 / eps) if smooth else R1) - c * (k * b3 - g * v)
            u2 = M2 - (R2 * tanh(q3 / eps) if smooth else R2) - c * (k * b3 + g * v)
            d3, e3 = i11 * u1 + i12 * u2, i12 * u1 + i22 * u2
            p4, q4, z = w1 + h * d3, w2 + h * e3, beta + h * b3
            v, b4 = k * (p4 + q4), g * (p4 - q4)
            c = c4 * b4
            vx4, vy4 = v * cos(z), v * sin(z)
            u1 = M1 - (R1 * tanh(p4 / eps) if smooth else R1) - c * (k * b4 - g * v)
            u2 = M2 - (R2 * tanh(q4 / eps) if smooth else R2) - c * (k * b4 + g * v)
            d4, e4 = i11 * u1 + i12 * u2, i12 * u1 + i22 * u2
            xA = xA + h6 * (vx1 + 2.0 * (vx2 + vx3) + vx4)
            yA = yA + h6 * (vy1 + 2.0 * (vy2 + vy3) + vy4)
            beta = beta + h6 * (b1 + 2.0 * (b2 + b3) + b4)
            a1 = a1 + h6 * (p1 + 2.0 * (p2 + p3) + p4)
            a2 = a2 + h6 * (q1 + 2.0 * (q2 + q3) + q4)
            w1 = w1 + h6 * (d1 + 2.0 * (d2 + d3) + d4)
            w2 = w2 + h6 * (e1 + 2.0 * (e2 + e3) + e4)
        return [xA, yA, beta, a1, a2, w1, w2]

    def mu_req_sq(self, x: list[float] | tuple[float, ...], M1: float, M2: float) -> tuple[float, float]:
        """(mu_req1², mu_req2²) [-] at a state and torques [N.m]: the FMU's cheap slip test.

        Wheel i slips when ``mu_req_i² > mu²`` (slip_margin_i < 0, also for mu = 0).  The
        accelerations and contact forces of :meth:`output_values`, nothing else (equal to its
        mu_req squared to rounding; tested).
        """
        m, dl, Iz1, Iz2, inv_r = self._out[:5]
        k, g, c4, i11, i12, i22, R1, R2, eps, smooth = self._rk
        w1, w2 = x[5], x[6]
        v = k * (w1 + w2)
        w = g * (w1 - w2)
        c = c4 * w
        if smooth:
            R1 = R1 * math.tanh(w1 / eps)
            R2 = R2 * math.tanh(w2 / eps)
        u1 = M1 - R1 - c * (k * w - g * v)
        u2 = M2 - R2 - c * (k * w + g * v)
        d1 = i11 * u1 + i12 * u2
        d2 = i12 * u1 + i22 * u2
        inv_N1, inv_N2, inv_N = self._fric[:3]
        lateral = (m * v * w + dl * w * w - c4 * g * (d1 - d2)) * inv_N
        a1 = (M1 - R1 - Iz1 * d1) * inv_r * inv_N1
        a2 = (M2 - R2 - Iz2 * d2) * inv_r * inv_N2
        return a1 * a1 + lateral * lateral, a2 * a2 + lateral * lateral

    def output_values(self, x: list[float] | tuple[float, ...], M1: float, M2: float) -> tuple[float, ...]:
        """:meth:`outputs` as a tuple in the order of :data:`DERIVED_NAMES`, without the dict.

        The fast path of the FMU's output getters: :meth:`accelerations`,
        :func:`contact_forces` and :func:`kinetic_energy` combined with their constants
        precomputed (equal to them to rounding; tested).  Units as in :meth:`outputs`.
        """
        m, dl, Iz1, Iz2, inv_r, m_half, Jb_half, Iz1_half, Iz2_half = self._out
        k, g, c4, i11, i12, i22, R1, R2, eps, smooth = self._rk
        beta, w1, w2 = x[2], x[5], x[6]
        v = k * (w1 + w2)
        w = g * (w1 - w2)
        c = c4 * w
        if smooth:
            R1 = R1 * math.tanh(w1 / eps)
            R2 = R2 * math.tanh(w2 / eps)
        u1 = M1 - R1 - c * (k * w - g * v)
        u2 = M2 - R2 - c * (k * w + g * v)
        d1 = i11 * u1 + i12 * u2
        d2 = i12 * u1 + i22 * u2
        T_10 = (M1 - R1 - Iz1 * d1) * inv_r
        T_20 = (M2 - R2 - Iz2 * d2) * inv_r
        T_P = m * v * w + dl * w * w - c4 * g * (d1 - d2)
        T_long = T_10 + T_20
        cb, sb = math.cos(beta), math.sin(beta)
        E = m_half * v * v + dl * v * w + Jb_half * w * w + Iz1_half * w1 * w1 + Iz2_half * w2 * w2
        inv_N1, inv_N2, inv_N, one, inv_mu = self._fric
        lateral = T_P * inv_N
        mu1 = math.hypot(T_10 * inv_N1, lateral)
        mu2 = math.hypot(T_20 * inv_N2, lateral)
        return (
            w,
            v,
            d1,
            d2,
            T_P,
            T_10,
            T_20,
            cb * T_long - sb * T_P,
            sb * T_long + cb * T_P,
            E,
            mu1,
            mu2,
            one - inv_mu * mu1,
            one - inv_mu * mu2,
        )
