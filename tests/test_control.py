"""Tracking controller against the reference solver, with a 20 % wrong model and an offset."""

from __future__ import annotations

import math

import numpy as np
import pytest

from maggibot import control
from maggibot.manoeuvre import Manoeuvre
from maggibot.params import Params

P = Params()
#: The bound the controller must hold (README): never more than 5 mm beyond the 5 cm initial
#: offset, within 5 mm of the commanded path once the offset has been removed (t > 6 s).
E_MAX = 0.055
E_SETTLED = 0.005
OFFSETS = {"lateral": (0.0, 0.05), "longitudinal": (-0.05, 0.0), "diagonal": (0.05 / 2**0.5, -0.05 / 2**0.5)}


@pytest.mark.parametrize("offset", sorted(OFFSETS))
def test_tracking_under_mismatch_reference_solver(offset: str) -> None:
    dx, dy = OFFSETS[offset]
    ctl = control.TrackingController(control.mismatched(P, 1.2))
    res = control.track_reference(P, ctl, x0=[dx, dy, 0, 0, 0, 0, 0])
    s = res.summary()
    e = res.position_error
    assert e[0] == pytest.approx(0.05, abs=1e-12)
    assert s["e_max"] <= E_MAX
    assert e[res.t > 6.0].max() <= E_SETTLED
    assert s["e_final"] <= 0.002
    # bounded torques: at most the feed-forward peak (0.44 N.m) plus the initial kick of
    # k_x * 5 cm through the wheel loop (no chattering, no blow-up)
    assert max(s["M1_peak"], s["M2_peak"]) < 1.5


def test_open_loop_drifts_under_mismatch() -> None:
    """Without feedback the same wrong model and offset lose the path: the feedback is needed."""
    ctl = control.TrackingController(control.mismatched(P, 1.2))
    res = control.open_loop_reference(P, ctl, x0=[0, 0.05, 0, 0, 0, 0, 0])
    assert res.summary()["e_final"] > 0.2


def test_exact_model_no_offset_is_feed_forward_exactly() -> None:
    """With the true model and no offset the feedback stays idle: the error is the sampling error only."""
    man = Manoeuvre(turn_deg=45.0)
    ctl = control.TrackingController(P, man)
    res = control.track_reference(P, ctl)
    assert res.summary()["e_max"] < 2e-4
    ff = np.array([ctl.ref.feed_forward(P, float(t)) for t in res.t])
    assert np.abs(res.M - ff).max() < 0.02


def test_control_law_floats_equal_arrays() -> None:
    rng = np.random.default_rng(1)
    n = 16
    X = rng.normal(size=(7, n)) * 0.1
    ref = (0.1, 0.02, 0.05, 0.3, 0.1)
    g = control.Gains()
    arr = control.control_law(np.cos, np.sin, np.arctan2, P, g, ref, (0.4, 0.41), *X, 0.01)
    for k in range(n):
        flt = control.control_law(
            math.cos, math.sin, math.atan2, P, g, ref, (0.4, 0.41), *(float(v) for v in X[:, k]), 0.01
        )
        assert np.allclose([a[k] for a in arr], flt, rtol=1e-14, atol=1e-15)


def test_bad_settings_are_named() -> None:
    with pytest.raises(control.ControlError, match="k_p"):
        control.Gains(k_p=float("nan"))
    with pytest.raises(control.ControlError, match="Ts"):
        control.TrackingController(P, Ts=0.0)
