"""Tracking controller against the reference solver, with a 20 % wrong model and an offset."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from maggibot.core import control_law as control
from maggibot.core.params import Params
from maggibot.numerics import tracking
from maggibot.numerics.manoeuvre import Manoeuvre

P = Params()
#: The bound the controller must hold (README): never more than 5 mm beyond the 5 cm initial
#: offset, within 5 mm of the commanded path once the offset has been removed (t > 6 s).
E_MAX = 0.055
E_SETTLED = 0.005
OFFSETS = {"lateral": (0.0, 0.05), "longitudinal": (-0.05, 0.0), "diagonal": (0.05 / 2**0.5, -0.05 / 2**0.5)}


@pytest.mark.parametrize("offset", sorted(OFFSETS))
def test_tracking_under_mismatch_reference_solver(offset: str) -> None:
    dx, dy = OFFSETS[offset]
    ctl = tracking.controller_for(control.mismatched(P, 1.2))
    res = tracking.track_reference(P, ctl, x0=[dx, dy, 0, 0, 0, 0, 0])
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
    ctl = tracking.controller_for(control.mismatched(P, 1.2))
    res = tracking.open_loop_reference(P, ctl, x0=[0, 0.05, 0, 0, 0, 0, 0])
    assert res.summary()["e_final"] > 0.2


def test_exact_model_no_offset_is_feed_forward_exactly() -> None:
    """With the true model and no offset the feedback stays idle: the error is the sampling error only."""
    man = Manoeuvre(turn_deg=45.0)
    ctl = tracking.controller_for(P, man)
    res = tracking.track_reference(P, ctl)
    assert res.summary()["e_max"] < 2e-4
    ff = np.array([ctl.ref.feed_forward(P, float(t)) for t in res.t])
    assert np.abs(res.M - ff).max() < 0.02


def test_control_law_floats_equal_arrays() -> None:
    rng = np.random.default_rng(1)
    n = 16
    X = rng.normal(size=(7, n)) * 0.1
    ref = (0.1, 0.02, 0.05, 0.3, 0.1)
    g = control.Gains()
    arr = control.control_law(np.cos, np.sin, P, g, ref, (0.4, 0.41), *X, 0.01)
    for k in range(n):
        flt = control.control_law(
            math.cos, math.sin, P, g, ref, (0.4, 0.41), *(float(v) for v in X[:, k]), 0.01
        )
        assert np.allclose([a[k] for a in arr], flt, rtol=1e-14, atol=1e-15)


def test_bad_settings_are_named() -> None:
    with pytest.raises(control.ControlError, match="k_p"):
        control.Gains(k_p=float("nan"))
    with pytest.raises(control.ControlError, match="Ts"):
        tracking.controller_for(P, Ts=0.0)
    ctl = tracking.controller_for(P)
    with pytest.raises(control.ControlError, match=r"alpha2_dot=nan"):
        ctl.step(0.0, 0.0, 0.0, 0.0, 0.0, float("nan"))


def test_controller_source_from_scenario_table() -> None:
    """The scenario source drives the reference solver like the class does."""
    from maggibot.cosim.torque_sources import Config, ScenarioError, SourceContext, make_source
    from maggibot.numerics.reference import TorqueTable, simulate

    ctx = SourceContext(P, Path("."))
    table = {
        "type": "controller",
        "k_p": 20.0,
        "manoeuvre": {"turn_deg": 45.0},
        "model": {"m4": 6.804, "Iz4": 0.1848},
    }
    src = make_source(Config(table, "torques"), ctx)
    assert src.default_stop_time() == Manoeuvre(turn_deg=45.0).duration
    x = [0.0, 0.05, 0, 0, 0, 0, 0]
    src.start(P, x, 0.0)
    Ts, n = 0.02, 400
    errs = []
    for k in range(n):
        t = k * Ts
        outs = dict(zip(("xA", "yA", "beta", "alpha1", "alpha2", "alpha1_dot", "alpha2_dot"), x, strict=True))
        M1, M2 = src.torques(t, outs)
        xr, yr, _ = src.controller.ref.pose(t)  # type: ignore[attr-defined]
        errs.append(math.hypot(x[0] - xr, x[1] - yr))
        x = list(simulate(P, TorqueTable((t,), (M1,), (M2,)), t + Ts, x0=x, t_eval=[t + Ts], t0=t).x[-1])
    assert max(errs) <= E_MAX and max(errs[-100:]) < E_SETTLED
    assert src.commanded_path()[0] == (0.0, 0.0)
    with pytest.raises(ScenarioError, match=r"torques\.model"):
        make_source(Config({"type": "controller", "model": {"m4": -1.0}}, "torques"), ctx)
    with pytest.raises(ScenarioError, match=r"torques\.k_y"):
        make_source(Config({"type": "controller", "k_y": "big"}, "torques"), ctx)
    with pytest.raises(ScenarioError, match=r"torques\.gain"):
        make_source(Config({"type": "controller", "gain": 1.0}, "torques"), ctx)
