"""The identification regressor: generated from the derivation, equal to the model's torques."""

from __future__ import annotations

import random

from maggibot.core import model
from maggibot.core.params import Params
from maggibot.numerics import identify_regressor as gen
from maggibot.numerics.identify import nominal_base
from maggibot.symbolic import regressor


def test_generated_module_is_current() -> None:
    assert regressor.GENERATED_PATH.read_text() == regressor.generated_source()


def test_regressor_gives_the_inverse_dynamics_torques() -> None:
    rng = random.Random(5)
    for rolling in ("paper", "smooth"):
        for _ in range(20):
            p = Params(
                rolling_model=rolling,
                rolling_eps=rng.uniform(0.05, 3.0),
                m1=rng.uniform(0.5, 3),
                m2=rng.uniform(0.5, 3),
                m4=rng.uniform(1, 10),
                l2=rng.uniform(-0.1, 0.2),
                Iz1=rng.uniform(0, 0.02),
                Iz2=rng.uniform(0, 0.02),
                Iz4=rng.uniform(0.01, 0.5),
                f1=rng.uniform(0, 0.03),
                f2=rng.uniform(0, 0.03),
            )
            w1, w2, d1, d2 = (rng.uniform(-10, 10) for _ in range(4))
            rho = model.rolling_torques(p.replace(f1=1.0 / p.N1, f2=1.0 / p.N2), w1, w2)  # unit N f
            Ya = gen.regressor_acceleration(d1, d2, p.r, p.l1)
            Yv = gen.regressor_velocity(w1, w2, rho[0], rho[1], p.r, p.l1)
            theta = nominal_base(p)
            M = [sum((Ya[i][j] + Yv[i][j]) * theta[j] for j in range(6)) for i in (0, 1)]
            expected = model.inverse(p, w1, w2, d1, d2)
            assert abs(M[0] - expected[0]) < 1e-12 and abs(M[1] - expected[1]) < 1e-12
            # the affine form of the mass matrix in (m4, J4A)
            c, B = gen.mass_matrix_affine(p.m1, p.m2, p.r, p.l1, p.Iz1, p.Iz2, p.Ix1, p.Ix2)
            J4A = p.Iz4 + p.m4 * p.l2**2
            (a, b), (_, dd) = model.mass_matrix(p)
            for k, v in enumerate((a, b, dd)):
                assert abs(theta[k] - v) < 1e-14
                assert abs(c[k] + B[k][0] * p.m4 + B[k][1] * J4A - v) < 1e-14
