"""The friction use: derivation.friction_use / contact_forces against the float model."""

from __future__ import annotations

import math
import random

import pytest
import sympy as sp

from maggibot.core import model
from maggibot.core.params import Params
from maggibot.symbolic import derivation as d


def random_params(rng: random.Random) -> Params:
    """An asymmetric, physically valid parameter set with unequal loads."""
    return Params(
        m1=rng.uniform(0.2, 5),
        m2=rng.uniform(0.2, 5),
        m4=rng.uniform(1, 20),
        r=rng.uniform(0.03, 0.3),
        l1=rng.uniform(0.05, 0.5),
        l2=rng.uniform(-0.2, 0.3),
        Iz1=rng.uniform(0, 0.05),
        Iz2=rng.uniform(0, 0.05),
        Iz4=rng.uniform(0.01, 1),
        N1=rng.uniform(5, 80),
        N2=rng.uniform(5, 80),
        f1=rng.uniform(0, 0.02),
        f2=rng.uniform(0, 0.02),
    )


def subs_of(p: Params) -> dict[sp.Basic, float]:
    return {s: float(getattr(p, s.name)) for s in d.PARAM_SYMBOLS}


def rel_close(a: float, b: float, tol: float = 1e-12) -> bool:
    return abs(a - b) <= tol * max(1.0, abs(a), abs(b))


def test_lateral_split_is_proportional_to_load() -> None:
    """T_P1 + T_P2 = T_P and T_P1 / N1 = T_P2 / N2: both wheels use lateral friction equally."""
    fu = d.friction_use()
    assert sp.simplify(fu.T_P1 + fu.T_P2 - d.T_P) == 0
    assert sp.simplify(fu.T_P1 / d.N1 - fu.T_P2 / d.N2) == 0


@pytest.mark.parametrize("seed", range(2))
def test_contact_forces_equal_the_eliminated_multipliers_exactly(seed: int) -> None:
    """derivation.contact_forces() at Maggi's accelerations = route 2's multipliers, in rationals."""
    pt = d.random_rational_point(seed)
    sol = d.lagrange_solution_at(pt)
    acc = d.maggi_accelerations().subs(pt)
    pt = {**pt, d.alpha1_dd: acc[0], d.alpha2_dd: acc[1]}
    trig = {sp.cos(d.beta): pt[sp.cos(d.beta)], sp.sin(d.beta): pt[sp.sin(d.beta)]}
    for expr, want in zip(d.contact_forces(), sol.mu, strict=True):
        assert sp.nsimplify(expr.subs(trig).subs(pt) - want) == 0


@pytest.mark.parametrize("seed", range(6))
def test_numeric_friction_use_equals_symbolic(seed: int) -> None:
    """model.friction_use, Dynamics.outputs and Dynamics.output_values = the derivation."""
    rng = random.Random(100 + seed)
    p = random_params(rng).replace(mu=[0.0, rng.uniform(0.05, 1.2)][seed % 2])
    if seed % 3 == 2:
        p = p.replace(rolling_model="smooth", rolling_eps=rng.uniform(0.05, 2))
    fu = d.friction_use()
    exprs = [fu.mu_req1, fu.mu_req2, fu.slip_margin1, fu.slip_margin2]
    dyn = model.Dynamics(p)
    x = [rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-4, 4), 0.0, 0.0]
    x += [rng.uniform(-20, 20), rng.uniform(-20, 20)]
    M1, M2 = rng.uniform(-2, 2), rng.uniform(-2, 2)
    out = dyn.outputs(x, M1, M2)
    fast = dict(zip(model.DERIVED_NAMES, dyn.output_values(x, M1, M2), strict=True))
    sub = {d.T_P: out["T_P"], d.T_10: out["T_10"], d.T_20: out["T_20"], d.N1: p.N1, d.N2: p.N2, d.mu: p.mu}
    want = [float(e.subs(sub)) for e in exprs]
    got = model.friction_use(p, out["T_P"], out["T_10"], out["T_20"])
    for name, w, g in zip(("mu_req1", "mu_req2", "slip_margin1", "slip_margin2"), want, got, strict=True):
        assert rel_close(g, w), (name, g, w)
        assert rel_close(out[name], w), (name, out[name], w)
        assert rel_close(fast[name], w), (name, fast[name], w)
    q = dyn.mu_req_sq(x, M1, M2)  # the FMU's slip test: mu_req^2 > mu^2
    assert rel_close(q[0], want[0] ** 2) and rel_close(q[1], want[1] ** 2)
    assert (q[0] > p.mu**2) == (want[2] < 0) and (q[1] > p.mu**2) == (want[3] < 0)
    if p.mu == 0.0:  # frictionless floor: the margin is -mu_req (negative whenever a force is needed)
        assert out["slip_margin1"] == -out["mu_req1"] and out["slip_margin2"] == -out["mu_req2"]
    # the derivation's contact forces at these accelerations are the model's
    pt = {**subs_of(p), d.beta: x[2], d.alpha1_d: x[5], d.alpha2_d: x[6], d.M1: M1, d.M2: M2}
    pt.update({d.alpha1_dd: out["alpha1_ddot"], d.alpha2_dd: out["alpha2_ddot"]})
    R1, R2 = model.rolling_torques(p, x[5], x[6])
    pt.update({d.R1: R1, d.R2: R2})
    for name, expr in zip(("T_P", "T_10", "T_20"), d.contact_forces(), strict=True):
        assert rel_close(float(expr.subs(pt)), out[name], 1e-10), name


def test_at_rest_nothing_is_needed() -> None:
    # smooth rolling: no rolling torque at rest (the paper's constant N f would push the wheels)
    dyn = model.Dynamics(Params(mu=0.0, rolling_model="smooth"))
    out = dyn.outputs([0.0] * 7, 0.0, 0.0)
    assert out["mu_req1"] == 0.0 and out["slip_margin1"] == 0.0  # even on a frictionless floor
    assert math.isfinite(out["slip_margin2"])
