"""Each erratum of the paper: the printed form contradicts the derivation, the correction agrees."""

from __future__ import annotations

import sympy as sp

from maggibot.paper.errata import ERRATA, effect
from maggibot.symbolic import derivation as d


def _zero(m: sp.Matrix) -> bool:
    return all(sp.simplify(x) == 0 for x in m)


def test_E1_h1() -> None:
    # alpha1,2 = alpha +- h1 beta must give (2.5): beta_dot = r (alpha1_dot - alpha2_dot) / (2 l1)
    a_d, b_d = d.alpha_d, d.beta_d
    for h, ok in ((d.h1, True), (d.printed_h1(), False)):
        a1, a2 = a_d + h * b_d, a_d - h * b_d
        assert (sp.simplify(d.r * (a1 - a2) / (2 * d.l1) - b_d) == 0) is ok
    assert not _zero(d.corrected_1_11() - d.printed_1_11(h1_printed=True, gyro_printed=False))


def test_E2_gyro_1_11() -> None:
    assert not _zero(d.corrected_1_11() - d.printed_1_11(h1_printed=False, gyro_printed=True))
    # the corrected line is the reduced form's; its velocity terms do no work
    res = d.corrected_1_11()
    vel = res.subs({d.beta_dd: 0, d.alpha_dd: 0, d.M1: 0, d.M2: 0, d.R1: 0, d.R2: 0})
    assert sp.simplify(vel[0] * d.beta_d + vel[1] * d.alpha_d * d.r / d.r) == 0


def test_E3_yaw_2_9() -> None:
    assert not _zero(d.corrected_2_9() - d.printed_2_9(yaw_printed=True, gyro_printed=False))
    # the printed mass matrix is not C M C^T
    pr = d.printed_2_9(yaw_printed=True, gyro_printed=False)
    M_pr = sp.Matrix(2, 2, lambda i, j: sp.diff(pr[i], (d.alpha1_dd, d.alpha2_dd)[j]))
    assert sp.simplify(M_pr - d.symmetric(d.maggi_form().M)) != sp.zeros(2, 2)


def test_E4_gyro_2_9() -> None:
    assert not _zero(d.corrected_2_9() - d.printed_2_9(yaw_printed=False, gyro_printed=True))
    # corrected Maggi = 1/2 line4 +- r/(2 l1) line3 of corrected (1.11), in wheel coordinates
    red = d.corrected_1_11()
    sub = {
        d.alpha_dd: (d.alpha1_dd + d.alpha2_dd) / 2,
        d.beta_dd: d.r * (d.alpha1_dd - d.alpha2_dd) / (2 * d.l1),
        d.alpha_d: (d.alpha1_d + d.alpha2_d) / 2,
        d.beta_d: d.r * (d.alpha1_d - d.alpha2_d) / (2 * d.l1),
    }
    g = d.r / (2 * d.l1)
    combo = sp.Matrix([red[1] / 2 + g * red[0], red[1] / 2 - g * red[0]]).subs(sub)
    assert _zero(combo - d.corrected_2_9())


def test_all_errata_fully_corrected_agree_with_the_derivation() -> None:
    assert _zero(d.corrected_2_9() - d.printed_2_9(yaw_printed=False, gyro_printed=False))
    assert _zero(d.corrected_1_11() - d.printed_1_11(h1_printed=False, gyro_printed=False))


def test_each_erratum_changes_the_manoeuvre_torques() -> None:
    for e in ERRATA:
        ef = effect(e.id, dt=0.05)
        assert ef.max_dM > 1e-3, e.id
        assert ef.final_position_error > 0.01, e.id
