"""The symbolic derivation: the robot's single physical definition.

Everything numeric in maggibot (the Python model, the generated C core, the Modelica
package) is tested against the expressions built here.  The derivation starts from the
kinetic energy of frame 4 and wheels 1, 2 and the nonholonomic rolling constraints, in the
general (asymmetric) case, and reaches the equations of motion three ways:

1. Maggi's equations (2.1)-(2.3) with the paper's coefficients C_ij of (2.7);
2. Lagrange's equations with multipliers (5 coordinates, 3 constraints), the multipliers
   then eliminated by solving the linear system for accelerations and multipliers;
3. the paper's own route: the 4-coordinate virtual-wheel model (1.5), its matrix form
   (1.6), the partition (1.7)-(1.9) with q2 = [beta, alpha] and the reduced form (1.10),
   which for the symmetric robot is the corrected (1.11).

Geometry (see :mod:`maggibot.core.model`): wheel 1 right of A at ``A - l1 n``, wheel 2 left at
``A + l1 n``, frame centre of mass at ``A - l2 e`` (behind the axle), beta counter-clockwise.
Symbols keep the paper's names.  ``R1, R2`` stand for the rolling-resistance torques, so the
same equations hold for every rolling model: ``Theta_i = M_i - R_i``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

# --- symbols -------------------------------------------------------------------------------
m1, m2, m4 = sp.symbols("m1 m2 m4", positive=True)
r, l1 = sp.symbols("r l1", positive=True)
l2 = sp.Symbol("l2", real=True)
Iz1, Iz2, Ix1, Ix2, Iz4 = sp.symbols("Iz1 Iz2 Ix1 Ix2 Iz4", nonnegative=True)
M1, M2, R1, R2 = sp.symbols("M1 M2 R1 R2", real=True)

PARAM_SYMBOLS = (m1, m2, m4, r, l1, l2, Iz1, Iz2, Ix1, Ix2, Iz4)
#: Rolling-resistance parameters: wheel loads [N], rolling-friction arms [m], smooth-model scale [rad/s].
N1, N2 = sp.symbols("N1 N2", positive=True)
f1, f2 = sp.symbols("f1 f2", nonnegative=True)
rolling_eps = sp.Symbol("rolling_eps", positive=True)
ROLLING_SYMBOLS = (N1, N2, f1, f2, rolling_eps)

xA, yA, beta, alpha1, alpha2, alpha = sp.symbols("xA yA beta alpha1 alpha2 alpha", real=True)
xA_d, yA_d, beta_d, alpha1_d, alpha2_d, alpha_d = sp.symbols(
    "xA_dot yA_dot beta_dot alpha1_dot alpha2_dot alpha_dot", real=True
)
xA_dd, yA_dd, beta_dd, alpha1_dd, alpha2_dd, alpha_dd = sp.symbols(
    "xA_ddot yA_ddot beta_ddot alpha1_ddot alpha2_ddot alpha_ddot", real=True
)
T_P, T_10, T_20 = sp.symbols("T_P T_10 T_20", real=True)
lambda1, lambda2 = sp.symbols("lambda1 lambda2", real=True)

#: h1 correctly defined (erratum E1: the paper prints h1 = r1 / l1).
h1 = l1 / r

q5 = sp.Matrix([xA, yA, beta, alpha1, alpha2])
qd5 = sp.Matrix([xA_d, yA_d, beta_d, alpha1_d, alpha2_d])
qdd5 = sp.Matrix([xA_dd, yA_dd, beta_dd, alpha1_dd, alpha2_dd])


def total_derivative(expr: sp.Expr, q: sp.Matrix, qd: sp.Matrix, qdd: sp.Matrix) -> sp.Expr:
    """d/dt of an expression in (q, qd), with qdd the second derivatives."""
    return sum(
        (sp.diff(expr, q[i]) * qd[i] + sp.diff(expr, qd[i]) * qdd[i] for i in range(len(q))),
        sp.S.Zero,
    )


def lagrange_operator(E: sp.Expr, q: sp.Matrix, qd: sp.Matrix, qdd: sp.Matrix) -> sp.Matrix:
    """[d/dt(dE/dqd_j) - dE/dq_j]_j."""
    return sp.Matrix(
        [total_derivative(sp.diff(E, qd[j]), q, qd, qdd) - sp.diff(E, q[j]) for j in range(len(q))]
    )


# --- kinetic energy ------------------------------------------------------------------------
def kinetic_energy_5() -> sp.Expr:
    """Kinetic energy in q = [xA, yA, beta, alpha1, alpha2] (no constraint applied)."""
    c, s = sp.cos(beta), sp.sin(beta)
    # Body-point velocities from the positions: wheel 1 at A - l1 n, wheel 2 at A + l1 n,
    # frame centre of mass G at A - l2 e.
    p1 = sp.Matrix([xA + l1 * s, yA - l1 * c])
    p2 = sp.Matrix([xA - l1 * s, yA + l1 * c])
    pG = sp.Matrix([xA - l2 * c, yA - l2 * s])

    def vel(pt: sp.Matrix) -> sp.Matrix:
        return sp.Matrix([total_derivative(pt[i], q5, qd5, qdd5) for i in range(2)])

    v1, v2, vG = vel(p1), vel(p2), vel(pG)
    E = (
        sp.Rational(1, 2) * (m1 * v1.dot(v1) + m2 * v2.dot(v2) + m4 * vG.dot(vG))
        # wheel i: spin alpha_i_dot about its axle (Iz_i), yaw beta_dot about a diameter (Ix_i)
        + sp.Rational(1, 2) * (Iz1 * alpha1_d**2 + Iz2 * alpha2_d**2)
        + sp.Rational(1, 2) * (Ix1 + Ix2 + Iz4) * beta_d**2
    )
    return sp.expand(sp.trigsimp(sp.expand(E)))


def constraint_matrix_5() -> sp.Matrix:
    """A(q) with A qd = 0: rows lateral (A), longitudinal wheel 1, longitudinal wheel 2.

    Each row is the velocity of a contact point along n or e, so the multipliers are the
    road's forces on the robot: [T_P, T_10, T_20].
    """
    c, s = sp.cos(beta), sp.sin(beta)
    return sp.Matrix(
        [
            [-s, c, 0, 0, 0],
            [c, s, l1, -r, 0],
            [c, s, -l1, 0, -r],
        ]
    )


def generalized_forces_5() -> sp.Matrix:
    """Q for q5: drive torques minus rolling-resistance torques on the wheel angles."""
    return sp.Matrix([0, 0, 0, M1 - R1, M2 - R2])


# --- rolling resistance ----------------------------------------------------------------------
def rolling_torques(model: str) -> tuple[sp.Expr, sp.Expr]:
    """The rolling-resistance torques (R1, R2) [N.m] of a rolling model, in the wheel rates.

    ``paper``: the constant N_i f_i of the paper (valid only while a wheel rolls forward);
    ``smooth``: N_i f_i tanh(alpha_i_dot / rolling_eps), which is N_i f_i rolling forward faster
    than a few rolling_eps, reverses sign with the wheel and is zero at rest.  This is the one
    definition of the law; every target (C, Modelica, Python, numpy) prints it from here.
    """
    if model == "paper":
        return N1 * f1, N2 * f2
    if model == "smooth":
        return N1 * f1 * sp.tanh(alpha1_d / rolling_eps), N2 * f2 * sp.tanh(alpha2_d / rolling_eps)
    raise ValueError(f"rolling model {model!r}: must be 'paper' or 'smooth'")


def smooth_stiffness(Minv: sp.Matrix) -> sp.Expr:
    """Bound [1/s] of |d alpha_i_ddot / d alpha_j_dot| from the smooth rolling torques.

    ``alpha_ddot = M^-1 (M - R - h)``, so the rolling part of row i has slope
    ``sum_j |Minv_ij| |dR_j/dalpha_j_dot|``, and ``|dR_j/dalpha_j_dot|`` (N_j f_j sech^2 / eps)
    is largest at rest.  ``Minv`` is the inverse mass matrix (symbols or expressions); the bound
    is the largest row.  Both FMUs choose their fine sub-steps from it.
    """
    R = rolling_torques("smooth")
    slope = [sp.diff(R[j], (alpha1_d, alpha2_d)[j]).subs({alpha1_d: 0, alpha2_d: 0}) for j in range(2)]
    rows = [sum((sp.Abs(Minv[i, j]) * slope[j] for j in range(2)), sp.S.Zero) for i in range(2)]
    return sp.Max(*rows)


# --- route 1: Maggi ------------------------------------------------------------------------
def maggi_coefficients() -> sp.Matrix:
    """The paper's C_ij of (2.7): row i = characteristic e_i (alpha1_dot, alpha2_dot)."""
    c, s = sp.cos(beta), sp.sin(beta)
    return sp.Matrix(
        [
            [r / 2 * c, r / 2 * s, r / (2 * l1), 1, 0],
            [r / 2 * c, r / 2 * s, -r / (2 * l1), 0, 1],
        ]
    )


@dataclass(frozen=True)
class MaggiForm:
    """M e_ddot + h = Theta, with e = [alpha1, alpha2]."""

    M: sp.Matrix
    h: sp.Matrix
    Theta: sp.Matrix


def _constrained_substitution() -> dict[sp.Symbol, sp.Expr]:
    """qd and qdd of q5 in terms of the characteristics alpha1, alpha2 (eq. 2.2 with G = 0)."""
    C = maggi_coefficients()
    e_d = sp.Matrix([alpha1_d, alpha2_d])
    e_dd = sp.Matrix([alpha1_dd, alpha2_dd])
    qd = C.T * e_d
    qdd = C.T * e_dd + sp.diff(C.T, beta) * qd[2] * e_d
    sub: dict[sp.Symbol, sp.Expr] = {}
    for i in range(3):
        sub[qd5[i]] = qd[i]
        sub[qdd5[i]] = qdd[i]
    return sub


@cache
def maggi_form() -> MaggiForm:
    """Route 1: Maggi's equations (2.1), with Theta from (2.3)."""
    E = kinetic_energy_5()
    L = lagrange_operator(E, q5, qd5, qdd5)
    C = maggi_coefficients()
    sub = _constrained_substitution()
    lhs = (C * L).subs(sub)
    lhs = lhs.applyfunc(lambda e: sp.simplify(sp.expand(e)))
    ed = [alpha1_dd, alpha2_dd]
    M = sp.Matrix(2, 2, lambda i, j: sp.simplify(sp.diff(lhs[i], ed[j])))
    h = sp.simplify(lhs - M * sp.Matrix(ed))
    Theta = (C * generalized_forces_5()).applyfunc(sp.simplify)
    return MaggiForm(M, h, Theta)


@cache
def maggi_accelerations() -> sp.Matrix:
    """Forward dynamics from route 1: [alpha1_ddot, alpha2_ddot]."""
    f = maggi_form()
    return (f.M.LUsolve(f.Theta - f.h)).applyfunc(sp.simplify)


# --- route 2: Lagrange with multipliers, multipliers eliminated -------------------------------
@dataclass(frozen=True)
class LagrangeSolution:
    """Accelerations of all five coordinates and the three multipliers at one point."""

    qdd: sp.Matrix
    mu: sp.Matrix  # [T_P, T_10, T_20]


@cache
def lagrange_system() -> tuple[sp.Matrix, sp.Matrix]:
    """Route 2: L(E) = Q + A^T mu with A qdd + A_dot qd = 0, as ``K [qdd; mu] = b``.

    Velocities are those of the wheel rates (which satisfy the constraints).  Eight linear
    equations in eight unknowns (five accelerations, three multipliers).
    """
    E = kinetic_energy_5()
    L = lagrange_operator(E, q5, qd5, qdd5)
    A = constraint_matrix_5()
    mu = sp.Matrix([T_P, T_10, T_20])
    dyn = L - generalized_forces_5() - A.T * mu
    Adot = sp.diff(A, beta) * beta_d
    cons = A * qdd5 + Adot * qd5
    qd = maggi_coefficients().T * sp.Matrix([alpha1_d, alpha2_d])
    vsub = {qd5[i]: qd[i] for i in range(3)}
    eqs = [sp.expand(e.subs(vsub)) for e in (*dyn, *cons)]
    return sp.linear_eq_to_matrix(eqs, [*qdd5, *mu])


def lagrange_solution_at(point: dict[sp.Symbol, sp.Rational]) -> LagrangeSolution:
    """Solve route 2 exactly, in rational arithmetic, at one point.

    ``point`` gives exact rationals for every parameter, the wheel rates, torques, rolling
    torques and ``cos(beta)``/``sin(beta)`` (via a Pythagorean triple, so c^2 + s^2 = 1
    exactly).  A fully symbolic solve of the 8x8 system is correct but takes sympy many
    minutes; comparing the multiplier-eliminated solution with the Maggi form exactly at
    random rational points proves the identity of the two rational functions with
    probability 1 - O(deg / |sample set|) per point (Schwartz-Zippel).
    """
    K, b = lagrange_system()
    trig = {sp.cos(beta): point[sp.cos(beta)], sp.sin(beta): point[sp.sin(beta)]}
    K = K.subs(trig).subs(point)
    b = b.subs(trig).subs(point)
    sol = K.LUsolve(b)
    return LagrangeSolution(sol[:5, 0], sol[5:, 0])


def random_rational_point(seed: int) -> dict[sp.Basic, sp.Rational]:
    """A random exact point for :func:`lagrange_solution_at` (general, asymmetric robot)."""
    import random

    rng = random.Random(seed)

    def rat(lo: int, hi: int) -> sp.Rational:
        return sp.Rational(rng.randint(lo, hi), rng.randint(1, 97))

    pt: dict[sp.Basic, sp.Rational] = {
        m1: rat(1, 500),
        m2: rat(1, 500),
        m4: rat(1, 900),
        r: rat(1, 50),
        l1: rat(1, 60),
        l2: rat(-40, 40),
        Iz1: rat(0, 30),
        Iz2: rat(0, 30),
        Ix1: rat(0, 30),
        Ix2: rat(0, 30),
        Iz4: rat(1, 60),
        alpha1_d: rat(-300, 300),
        alpha2_d: rat(-300, 300),
        M1: rat(-100, 100),
        M2: rat(-100, 100),
        R1: rat(-20, 20),
        R2: rat(-20, 20),
    }
    a, b = rng.randint(1, 50), rng.randint(1, 50)
    sign = rng.choice((-1, 1))
    pt[sp.cos(beta)] = sp.Rational(a * a - b * b, a * a + b * b)
    pt[sp.sin(beta)] = sign * sp.Rational(2 * a * b, a * a + b * b)
    return pt


# --- route 3: the paper's virtual-wheel model and its reduced form ------------------------------
q4 = sp.Matrix([xA, yA, beta, alpha])
qd4 = sp.Matrix([xA_d, yA_d, beta_d, alpha_d])
qdd4 = sp.Matrix([xA_dd, yA_dd, beta_dd, alpha_dd])


def kinetic_energy_4() -> sp.Expr:
    """Kinetic energy in the paper's q = [xA, yA, beta, alpha]: alpha_{1,2} = alpha +- h1 beta."""
    E5 = kinetic_energy_5()
    return sp.expand(E5.subs({alpha1_d: alpha_d + h1 * beta_d, alpha2_d: alpha_d - h1 * beta_d}))


def jacobian_4() -> sp.Matrix:
    """J(q) of (1.3): xA_dot - r alpha_dot cos beta = 0, yA_dot - r alpha_dot sin beta = 0."""
    return sp.Matrix([[1, 0, 0, -r * sp.cos(beta)], [0, 1, 0, -r * sp.sin(beta)]])


@dataclass(frozen=True)
class MatrixForm:
    """(1.6): M(q) qdd + C(q, qd) qd = B(q) tau + J^T lambda, tau = [M1 - R1, M2 - R2]."""

    M: sp.Matrix
    C: sp.Matrix
    B: sp.Matrix
    J: sp.Matrix


@cache
def matrix_form() -> MatrixForm:
    """The matrix form (1.6) of the virtual-wheel equations (1.5), general case."""
    E = kinetic_energy_4()
    L = lagrange_operator(E, q4, qd4, qdd4)
    M = sp.Matrix(4, 4, lambda i, j: sp.simplify(sp.diff(L[i], qdd4[j])))
    cqd = sp.expand(L - M * qdd4)
    # C with C qd = velocity terms: every term is quadratic in qd; take C_ij = d/dqd_j of
    # the terms, halved where symmetric, via the Christoffel-free split c_i = sum_j C_ij qd_j.
    C = sp.zeros(4, 4)
    for i in range(4):
        poly = sp.Poly(cqd[i], *qd4)
        for monom, coeff in poly.terms():
            if coeff == 0:
                continue
            js = [j for j, k in enumerate(monom) for _ in range(k)]
            if len(js) != 2:
                raise AssertionError(f"velocity term of degree {len(js)} in row {i}")
            C[i, js[-1]] += coeff * qd4[js[0]]
    # Generalised forces of (1.5): M1 - R1 acts on alpha1 = alpha + h1 beta, so on beta with
    # h1 and on alpha with 1; likewise wheel 2 with -h1.
    B = sp.Matrix([[0, 0], [0, 0], [h1, -h1], [1, 1]])
    return MatrixForm(M, C.applyfunc(sp.simplify), B, jacobian_4())


@dataclass(frozen=True)
class ReducedForm:
    """(1.10) with q1 = [xA, yA], q2 = [beta, alpha]:

    M12 q2_ddot + C12 q2_dot = B1 tau + J1^T lambda   (gives the multipliers)
    M22 q2_ddot + C22 q2_dot = B2 tau                 (multiplier-free: the motion)
    """

    T: sp.Matrix
    M12: sp.Matrix
    C12q: sp.Matrix  # C12 q2_dot (a vector)
    B1: sp.Matrix
    J1: sp.Matrix
    M22: sp.Matrix
    C22q: sp.Matrix
    B2: sp.Matrix


@cache
def reduced_form() -> ReducedForm:
    """The paper's partition (1.7)-(1.9) and reduced equations (1.10)."""
    mf = matrix_form()
    J = mf.J
    J1, J2 = J[:, :2], J[:, 2:]
    J12 = -J1.inv() * J2
    T = J12.col_join(sp.eye(2))
    q2d = sp.Matrix([beta_d, alpha_d])
    q2dd = sp.Matrix([beta_dd, alpha_dd])
    qd = T * q2d
    Tdot = sp.diff(T, beta) * beta_d
    qdd = Tdot * q2d + T * q2dd
    sub = {qd4[i]: qd[i] for i in range(4)}
    full = mf.M * qdd + (mf.C * qd4).subs(sub)  # M qdd + C qd along the constraint
    full = full.applyfunc(sp.expand)
    # first block (rows of q1): keeps the multipliers
    M12 = sp.Matrix(2, 2, lambda i, j: sp.simplify(sp.diff(full[i], q2dd[j])))
    C12q = (full[:2, 0] - M12 * q2dd).applyfunc(sp.simplify)
    # multiplier-free block: T^T (1.6), since J T = 0
    red = (T.T * full).applyfunc(lambda e: sp.simplify(sp.expand(e)))
    M22 = sp.Matrix(2, 2, lambda i, j: sp.simplify(sp.diff(red[i], q2dd[j])))
    C22q = (red - M22 * q2dd).applyfunc(sp.simplify)
    B2 = (T.T * mf.B).applyfunc(sp.simplify)
    return ReducedForm(T, M12, C12q, mf.B[:2, :], J1, M22, C22q, B2)


def symmetric(expr: sp.Expr | sp.Matrix) -> sp.Expr | sp.Matrix:
    """The paper's symmetric robot: m2 = m1, Iz2 = Iz1, Ix2 = Ix1."""
    return sp.simplify(expr.subs({m2: m1, Iz2: Iz1, Ix2: Ix1}))


# --- the paper's printed forms, for the errata -----------------------------------------------
def printed_h1() -> sp.Expr:
    """h1 as printed under (1.5): h1 = r1 l1^-1."""
    return r / l1


def printed_1_11(*, h1_printed: bool = True, gyro_printed: bool = True) -> sp.Matrix:
    """The two multiplier-free lines of (1.11) as printed, as LHS - RHS (symmetric robot).

    The OCR runs lines 3 and 4 together; they are separated at the '=' signs.  With
    ``h1_printed`` h1 is the paper's r / l1 (erratum E1); with ``gyro_printed`` the
    velocity term of line 3 is the printed ``m4 l2 r alpha_ddot beta_dot`` (erratum E2).
    Switching a flag off applies that one correction, to measure each erratum alone.
    """
    h = printed_h1() if h1_printed else h1
    tau_b = (M1 - M2 - R1 + R2) * h
    tau_a = M1 + M2 - R1 - R2
    Jb = 2 * m1 * l1**2 + m4 * l2**2 + Iz4 + 2 * Ix1 + 2 * Iz1 * h**2
    gyro = alpha_dd if gyro_printed else alpha_d
    line3 = Jb * beta_dd - m4 * l2 * r * gyro * beta_d - tau_b
    line4 = ((2 * m1 + m4) * r**2 + 2 * Iz1) * alpha_dd + m4 * l2 * r * beta_d**2 - tau_a
    return sp.Matrix([line3, line4])


def printed_2_9(*, yaw_printed: bool = True, gyro_printed: bool = True) -> sp.Matrix:
    """Maggi's equations (2.9) as printed, as LHS - RHS (symmetric robot).

    ``yaw_printed``: the yaw-inertia term carries r/(2 l1) once instead of squared (E3);
    ``gyro_printed``: the velocity term carries a spurious factor 2 (E4).
    """
    Jb = 2 * m1 * l1**2 + m4 * l2**2 + 2 * Ix1 + Iz4
    g = r / (2 * l1)
    yaw = g if yaw_printed else g**2
    k = 2 if gyro_printed else 1
    a = (2 * m1 + m4) * (r / 2) ** 2 * (alpha1_dd + alpha2_dd)
    e1 = a + k * m4 * g**2 * r * l2 * (alpha2_d - alpha1_d) * alpha2_d + Iz1 * alpha1_dd
    e1 += Jb * yaw * (alpha1_dd - alpha2_dd) - (M1 - R1)
    e2 = a + k * m4 * g**2 * r * l2 * (alpha1_d - alpha2_d) * alpha1_d + Iz1 * alpha2_dd
    e2 += -Jb * yaw * (alpha1_dd - alpha2_dd) - (M2 - R2)
    return sp.Matrix([e1, e2])


def corrected_1_11() -> sp.Matrix:
    """The multiplier-free lines of (1.11) derived here (symmetric robot), as LHS - RHS."""
    rf = reduced_form()
    tau = sp.Matrix([M1 - R1, M2 - R2])
    q2dd = sp.Matrix([beta_dd, alpha_dd])
    res = rf.M22 * q2dd + rf.C22q - rf.B2 * tau
    return symmetric(res)  # type: ignore[return-value]


def corrected_2_9() -> sp.Matrix:
    """Maggi's equations derived here (symmetric robot), as LHS - RHS."""
    f = maggi_form()
    res = f.M * sp.Matrix([alpha1_dd, alpha2_dd]) + f.h - f.Theta
    return symmetric(res)  # type: ignore[return-value]


@cache
def contact_forces() -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """(T_P, T_10, T_20): the multipliers from Lagrange's equations along the constraints.

    ``L(E) = Q + A^T [T_P, T_10, T_20]``: the wheel rows give ``T_i0 = (M_i - R_i - L_i) / r``,
    the left normal ``n = (-sin beta, cos beta)`` of the xA, yA rows gives ``T_P``.  In the wheel
    rates, their accelerations, the torques, the rolling torques and beta.
    """
    L = lagrange_operator(kinetic_energy_5(), q5, qd5, qdd5).subs(_constrained_substitution())
    L = L.applyfunc(sp.expand)
    c, s = sp.cos(beta), sp.sin(beta)
    T_P_expr = sp.expand(-s * L[0] + c * L[1]).subs(s**2, 1 - c**2)
    return sp.expand(T_P_expr), (M1 - R1 - L[3]) / r, (M2 - R2 - L[4]) / r


# --- friction use: the floor friction each wheel needs ------------------------------------------
mu = sp.Symbol("mu", nonnegative=True)


@dataclass(frozen=True)
class FrictionUse:
    """The friction coefficient each wheel needs and the margin to the floor's ``mu``.

    The multipliers ``T_P, T_10, T_20`` are the road's forces in the contact plane; a rigid axle
    determines only the sum ``T_P`` of the lateral forces (statically indeterminate), so it is
    split in proportion to the normal loads, ``T_Pi = T_P N_i / (N1 + N2)``: both wheels then use
    friction equally in the lateral direction.  ``mu_req_i = |(T_i0, T_Pi)| / N_i``;
    ``slip_margin_i = 1 - mu_req_i / mu`` (negative: wheel i would slip; the no-slip model no
    longer holds).  A frictionless floor (``mu = 0``) has ``slip_margin_i = -mu_req_i``: negative
    whenever the wheel needs any force, finite, zero at rest.
    """

    T_P1: sp.Expr
    T_P2: sp.Expr
    mu_req1: sp.Expr
    mu_req2: sp.Expr
    slip_margin1: sp.Expr
    slip_margin2: sp.Expr


def friction_use() -> FrictionUse:
    """mu_req1, mu_req2, slip_margin1, slip_margin2 in T_P, T_10, T_20, N1, N2 and mu."""
    T_P1 = T_P * N1 / (N1 + N2)
    T_P2 = T_P * N2 / (N1 + N2)
    mu_req1 = sp.sqrt(T_10**2 + T_P1**2) / N1
    mu_req2 = sp.sqrt(T_20**2 + T_P2**2) / N2
    return FrictionUse(T_P1, T_P2, mu_req1, mu_req2, slip_margin(mu_req1), slip_margin(mu_req2))


def slip_margin(mu_req: sp.Expr) -> sp.Expr:
    """1 - mu_req / mu, and -mu_req on a frictionless floor (mu = 0)."""
    return sp.Piecewise((1 - mu_req / mu, mu > 0), (-mu_req, True))
