"""The generated Python fast paths (maggibot.core._generated): up to date with the generator, and
the rolling law and the smooth model's stiffness bound equal to the derivation's."""

from __future__ import annotations

import math
import random

import pytest
import sympy as sp

from maggibot.core import _generated, model
from maggibot.core.params import ROLLING_MODELS, Params, mass_matrix
from maggibot.symbolic import codegen_python
from maggibot.symbolic import derivation as d


def test_generated_module_is_up_to_date() -> None:
    assert codegen_python.TARGET.read_text() == codegen_python.generate(), (
        "maggibot/core/_generated.py is stale: run python -m maggibot.symbolic.codegen_python"
    )
    assert _generated.ROLLING_MODELS == ROLLING_MODELS
    assert set(_generated.FACTORIES) == set(_generated.ROLLING_TORQUES) == set(ROLLING_MODELS)


def _random_params(rng: random.Random, rolling: str) -> Params:
    return Params(
        m1=rng.uniform(0.2, 5),
        m2=rng.uniform(0.2, 5),
        N1=rng.uniform(1, 80),
        N2=rng.uniform(1, 80),
        f1=rng.uniform(0, 0.02),
        f2=rng.uniform(0, 0.02),
        Iz1=rng.uniform(0, 0.05),
        Iz2=rng.uniform(0, 0.05),
        l2=rng.uniform(-0.2, 0.3),
        rolling_model=rolling,
        rolling_eps=rng.uniform(0.02, 1),
    )


@pytest.mark.parametrize("rolling", ROLLING_MODELS)
def test_rolling_torques_are_the_derivations_law(rolling: str) -> None:
    rng = random.Random(7)
    law = d.rolling_torques(rolling)
    for _ in range(20):
        p = _random_params(rng, rolling)
        # near rest (where the smooth law bends) and rolling fast, both directions
        a1d, a2d = (rng.choice([1e-3, 0.05, 1.0, 30.0]) * rng.choice([-1, 1]) for _ in range(2))
        sub = {s: getattr(p, s.name) for s in d.ROLLING_SYMBOLS} | {d.alpha1_d: a1d, d.alpha2_d: a2d}
        exact = [float(e.subs(sub)) for e in law]
        got = model.rolling_torques(p, a1d, a2d)
        assert got == pytest.approx(exact, rel=1e-14, abs=1e-300)
        # and the hoisted form inside the generated accelerations: Theta = M - R
        zero = model.Dynamics(p.replace(f1=0.0, f2=0.0)).accelerations(a1d, a2d, 0.0, 0.0)
        acc = model.Dynamics(p).accelerations(a1d, a2d, 0.0, 0.0)
        (a, b), (_, dd) = mass_matrix(p)
        R = (
            -(a * (acc[0] - zero[0]) + b * (acc[1] - zero[1])),
            -(b * (acc[0] - zero[0]) + dd * (acc[1] - zero[1])),
        )
        assert R == pytest.approx(exact, rel=1e-9, abs=1e-12 * max(p.N1 * p.f1, p.N2 * p.f2, 1e-300))


def test_smooth_rolling_is_odd_and_zero_at_rest() -> None:
    law = d.rolling_torques("smooth")
    assert [e.subs({d.alpha1_d: 0, d.alpha2_d: 0}) for e in law] == [0, 0]
    assert [sp.simplify(e.subs({d.alpha1_d: -d.alpha1_d, d.alpha2_d: -d.alpha2_d}) + e) for e in law] == [
        0,
        0,
    ]
    with pytest.raises(ValueError, match="rolling model"):
        d.rolling_torques("dry")


def test_stiffness_bounds_the_slope_of_the_smooth_accelerations() -> None:
    """Dynamics.stiffness (printed from derivation.smooth_stiffness, as the native FMU's) is the
    largest row of |M^-1| N f / eps, and bounds finite-difference slopes d alpha_ddot / d alpha_dot."""
    rng = random.Random(11)
    for _ in range(20):
        p = _random_params(rng, "smooth")
        (a, b), (_, dd) = mass_matrix(p)
        det = a * dd - b * b
        inv = ((dd / det, -b / det), (-b / det, a / det))
        Rs = (p.N1 * p.f1, p.N2 * p.f2)
        expected = max(sum(abs(inv[i][j]) * Rs[j] for j in range(2)) for i in range(2)) / p.rolling_eps
        dyn = model.Dynamics(p)
        assert math.isclose(dyn.stiffness, expected, rel_tol=1e-13)
        # slope of the rolling part only (the velocity terms vanish at rest)
        h = 1e-7 * p.rolling_eps
        for j in range(2):
            da = [0.0, 0.0]
            da[j] = h
            plus = dyn.accelerations(*da, 0.0, 0.0)
            minus = dyn.accelerations(-da[0], -da[1], 0.0, 0.0)
            for i in range(2):
                assert abs(plus[i] - minus[i]) / (2 * h) <= expected * (1 + 1e-6)
