"""The derivation: Maggi vs Lagrange-with-multipliers vs the paper's reduced form, and the
numeric model (maggibot.core.model) vs the symbolic result at random states."""

from __future__ import annotations

import math
import random

import pytest
import sympy as sp

from maggibot.core import model
from maggibot.core.params import Params
from maggibot.symbolic import derivation as d

SEEDS = range(6)


def random_params(rng: random.Random, rolling: str = "paper") -> Params:
    """An asymmetric, physically valid parameter set."""
    return Params(
        m1=rng.uniform(0.2, 5),
        m2=rng.uniform(0.2, 5),
        m4=rng.uniform(1, 20),
        r=rng.uniform(0.03, 0.3),
        l1=rng.uniform(0.05, 0.5),
        l2=rng.uniform(-0.2, 0.3),
        Iz1=rng.uniform(0, 0.05),
        Iz2=rng.uniform(0, 0.05),
        Ix1=rng.uniform(0, 0.03),
        Ix2=rng.uniform(0, 0.03),
        Iz4=rng.uniform(0.01, 1),
        N1=rng.uniform(0, 80),
        N2=rng.uniform(0, 80),
        f1=rng.uniform(0, 0.02),
        f2=rng.uniform(0, 0.02),
        rolling_model=rolling,
        rolling_eps=rng.uniform(0.02, 1),
    )


def subs_of(p: Params) -> dict[sp.Symbol, float]:
    return {
        getattr(d, n): getattr(p, n)
        for n in ("m1", "m2", "m4", "r", "l1", "l2", "Iz1", "Iz2", "Ix1", "Ix2", "Iz4")
    }


def rel_close(a: float, b: float, tol: float = 1e-12) -> bool:
    return abs(a - b) <= tol * max(1.0, abs(a), abs(b))


@pytest.mark.parametrize("seed", range(8))
def test_lagrange_with_multipliers_equals_maggi_exactly(seed: int) -> None:
    """Route 2 (multipliers eliminated) equals route 1 (Maggi) exactly, in rational arithmetic,
    for accelerations and for the multipliers against the contact-force formulas."""
    pt = d.random_rational_point(seed)
    sol = d.lagrange_solution_at(pt)
    acc = d.maggi_accelerations().subs(pt)
    assert sol.qdd[3] - acc[0] == 0
    assert sol.qdd[4] - acc[1] == 0
    # the constraints hold for the five accelerations
    c, s = pt[sp.cos(d.beta)], pt[sp.sin(d.beta)]
    k, g = pt[d.r] / 2, pt[d.r] / (2 * pt[d.l1])
    v = k * (pt[d.alpha1_d] + pt[d.alpha2_d])
    w = g * (pt[d.alpha1_d] - pt[d.alpha2_d])
    vdot = k * (sol.qdd[3] + sol.qdd[4])
    assert sol.qdd[2] == g * (sol.qdd[3] - sol.qdd[4])
    assert sol.qdd[0] == vdot * c - v * w * s
    assert sol.qdd[1] == vdot * s + v * w * c
    # multipliers: T_10 from wheel 1's spin balance, T_P from the lateral balance
    assert sol.mu[1] == (pt[d.M1] - pt[d.R1] - pt[d.Iz1] * sol.qdd[3]) / pt[d.r]
    assert sol.mu[2] == (pt[d.M2] - pt[d.R2] - pt[d.Iz2] * sol.qdd[4]) / pt[d.r]
    wdot = sol.qdd[2]
    T_P = (
        (pt[d.m1] + pt[d.m2] + pt[d.m4]) * v * w
        + (pt[d.m1] - pt[d.m2]) * pt[d.l1] * w**2
        - pt[d.m4] * pt[d.l2] * wdot
    )
    assert sol.mu[0] == T_P


def test_maggi_mass_matrix_is_C_M_CT_and_energy() -> None:
    """The Maggi mass matrix is C M C^T of the kinetic energy's Hessian; E = 1/2 e' M e."""
    E = d.kinetic_energy_5()
    H = sp.hessian(E, d.qd5)
    C = d.maggi_coefficients()
    f = d.maggi_form()
    assert sp.simplify(C * H * C.T - f.M) == sp.zeros(2, 2)
    ed = sp.Matrix([d.alpha1_d, d.alpha2_d])
    qd = C.T * ed
    E_c = E.subs({d.qd5[i]: qd[i] for i in range(3)})
    assert sp.simplify(E_c - (ed.T * f.M * ed)[0] / 2) == 0
    # the velocity terms do no work: e' h = 0 (the gyroscopic nonholonomic coupling)
    assert sp.simplify((ed.T * f.h)[0]) == 0


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("rolling", ["paper", "smooth"])
def test_numeric_model_equals_symbolic(seed: int, rolling: str) -> None:
    rng = random.Random(1000 + seed)
    p = random_params(rng, rolling)
    f = d.maggi_form()
    a1d, a2d = rng.uniform(-30, 30), rng.uniform(-30, 30)
    M1, M2 = rng.uniform(-5, 5), rng.uniform(-5, 5)
    R1, R2 = model.rolling_torques(p, a1d, a2d)
    sub = {**subs_of(p), d.alpha1_d: a1d, d.alpha2_d: a2d, d.M1: M1, d.M2: M2, d.R1: R1, d.R2: R2}
    Ms = f.M.subs(sub)
    Mn = model.mass_matrix(p)
    for i in range(2):
        for j in range(2):
            assert rel_close(float(Ms[i, j]), Mn[i][j])
    hs = f.h.subs(sub)
    hn = model.velocity_terms(p, a1d, a2d)
    scale = max(abs(float(hs[0])), abs(float(hs[1])), 1e-300)
    assert abs(float(hs[0]) - hn[0]) <= 1e-12 * scale
    assert abs(float(hs[1]) - hn[1]) <= 1e-12 * scale
    acc = d.maggi_accelerations().subs(sub)
    an = model.forward(p, a1d, a2d, M1, M2)
    ad = model.Dynamics(p).accelerations(a1d, a2d, M1, M2)
    for i in range(2):
        assert rel_close(float(acc[i]), an[i], 1e-11)
        assert rel_close(float(acc[i]), ad[i], 1e-11)
    # inverse dynamics undoes forward dynamics
    Mi = model.inverse(p, a1d, a2d, *an)
    assert rel_close(Mi[0], M1, 1e-11) and rel_close(Mi[1], M2, 1e-11)


@pytest.mark.parametrize("seed", SEEDS)
def test_energy_and_forces_equal_symbolic(seed: int) -> None:
    rng = random.Random(2000 + seed)
    p = random_params(rng)
    a1d, a2d = rng.uniform(-30, 30), rng.uniform(-30, 30)
    sub = {**subs_of(p), d.alpha1_d: a1d, d.alpha2_d: a2d}
    E = d.kinetic_energy_5()
    qd = d.maggi_coefficients().T * sp.Matrix([d.alpha1_d, d.alpha2_d])
    beta = rng.uniform(-math.pi, math.pi)
    E_num = float(E.subs({d.qd5[i]: qd[i] for i in range(3)}).subs(sub).subs(d.beta, beta))
    assert rel_close(E_num, model.kinetic_energy(p, a1d, a2d))


def test_general_case_reduces_to_paper_symmetric_case() -> None:
    """With m2 = m1, Iz2 = Iz1, Ix2 = Ix1 the general Maggi form is the paper's symmetric one
    (corrected), and the reduced form's mass matrix decouples as in (1.11)."""
    assert sp.simplify(d.corrected_2_9() - d.printed_2_9(yaw_printed=False, gyro_printed=False)) == sp.zeros(
        2, 1
    )
    assert sp.simplify(d.corrected_1_11() - d.printed_1_11(h1_printed=False, gyro_printed=False)) == sp.zeros(
        2, 1
    )
    M22 = d.symmetric(d.reduced_form().M22)
    assert M22[0, 1] == 0 and M22[1, 0] == 0
    # and the general case is genuinely more general: the coupling does not vanish
    assert sp.simplify(d.reduced_form().M22[0, 1]) != 0


def test_matrix_form_1_5_has_the_paper_structure() -> None:
    """(1.5)/(1.6): the x, y rows of the virtual-wheel model as printed (signs fix the geometry)."""
    mf = d.matrix_form()
    c, s = sp.cos(d.beta), sp.sin(d.beta)
    assert sp.simplify(mf.M[0, 2] - ((d.m1 - d.m2) * d.l1 * c + d.m4 * d.l2 * s)) == 0
    assert sp.simplify(mf.M[1, 2] - ((d.m1 - d.m2) * d.l1 * s - d.m4 * d.l2 * c)) == 0
    assert sp.simplify(mf.M[3, 3] - (d.Iz1 + d.Iz2)) == 0
    assert sp.simplify(mf.M[2, 3] - (d.Iz1 - d.Iz2) * d.h1) == 0
    vel = mf.C * d.qd4
    assert sp.simplify(vel[0] - ((d.m2 - d.m1) * d.l1 * s + d.m4 * d.l2 * c) * d.beta_d**2) == 0
    assert sp.simplify(vel[1] - ((d.m1 - d.m2) * d.l1 * c + d.m4 * d.l2 * s) * d.beta_d**2) == 0
    # J T = 0 for the partition (1.9)
    assert sp.simplify(mf.J * d.reduced_form().T) == sp.zeros(2, 2)


@pytest.mark.parametrize("seed", range(4))
def test_reduced_form_gives_maggi_motion_torques_and_multipliers(seed: int) -> None:
    """The paper's route (1.10)/(1.11) gives the same accelerations, torques and multipliers as Maggi."""
    rng = random.Random(3000 + seed)
    p = random_params(rng)
    rf = d.reduced_form()
    a1d, a2d = rng.uniform(-20, 20), rng.uniform(-20, 20)
    M1, M2 = rng.uniform(-3, 3), rng.uniform(-3, 3)
    beta = rng.uniform(-3, 3)
    R1, R2 = model.rolling_torques(p, a1d, a2d)
    sub = {**subs_of(p), d.M1: M1, d.M2: M2, d.R1: R1, d.R2: R2, d.beta: beta}
    bd = p.r * (a1d - a2d) / (2 * p.l1)
    ad = (a1d + a2d) / 2
    sub.update({d.beta_d: bd, d.alpha_d: ad})
    tau = sp.Matrix([d.M1 - d.R1, d.M2 - d.R2])
    q2dd = rf.M22.subs(sub).LUsolve((rf.B2 * tau - rf.C22q).subs(sub))
    bdd, add = float(q2dd[0]), float(q2dd[1])
    a1dd_n, a2dd_n = model.forward(p, a1d, a2d, M1, M2)
    h = p.l1 / p.r
    assert rel_close(add + h * bdd, a1dd_n, 1e-10)
    assert rel_close(add - h * bdd, a2dd_n, 1e-10)
    # torques: reduced-form inverse dynamics equals the Maggi inverse dynamics
    rhs = (
        (rf.M22 * sp.Matrix([d.beta_dd, d.alpha_dd]) + rf.C22q)
        .subs(sub)
        .subs({d.beta_dd: bdd, d.alpha_dd: add})
    )
    tau_sol = rf.B2.subs(sub).LUsolve(rhs)
    assert rel_close(float(tau_sol[0]) + R1, M1, 1e-10) and rel_close(float(tau_sol[1]) + R2, M2, 1e-10)
    # multipliers from the first block of (1.10): J1^T lambda = M12 q2dd + C12 q2d - B1 tau
    lam = (rf.M12 * sp.Matrix([bdd, add]) + rf.C12q - rf.B1 * tau).subs(sub)
    f = model.contact_forces(p, beta, a1d, a2d, a1dd_n, a2dd_n, M1, M2)
    assert abs(float(lam[0]) - f.lambda1) <= 1e-10 * max(1, abs(f.lambda1))
    assert abs(float(lam[1]) - f.lambda2) <= 1e-10 * max(1, abs(f.lambda2))
