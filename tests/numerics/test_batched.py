"""The batched numpy solver against the reference solver and the float model, per parameter set."""

from __future__ import annotations

import numpy as np
import pytest

from maggibot.core import control_law as control
from maggibot.core import model
from maggibot.core.integrator import rk4, substeps
from maggibot.core.params import Params
from maggibot.numerics import batched, tracking
from maggibot.numerics import inverse as converse
from maggibot.numerics.manoeuvre import Manoeuvre
from maggibot.numerics.reference import TorqueTable, simulate

RNG = np.random.default_rng(7)
SETS = [
    Params(
        m4=float(RNG.uniform(4.0, 7.0)),
        Iz4=float(RNG.uniform(0.1, 0.2)),
        l2=float(RNG.uniform(-0.05, 0.1)),
        m1=float(RNG.uniform(1.3, 1.7)),
        N2=float(RNG.uniform(25, 35)),
        rolling_model="smooth" if i % 2 else "paper",
    )
    for i in range(4)
]


def test_rhs_and_inverse_equal_the_float_model() -> None:
    dyn = batched.BatchedDynamics(batched.ParamBatch(SETS))
    X = RNG.normal(size=(7, len(SETS)))
    M1, M2 = RNG.normal(size=len(SETS)), RNG.normal(size=len(SETS))
    R = dyn.rhs(X, M1, M2)
    acc = RNG.normal(size=(2, len(SETS)))
    I1, I2 = dyn.inverse(X[5], X[6], acc[0], acc[1])
    for i, p in enumerate(SETS):
        want = model.Dynamics(p).rhs(list(X[:, i]), float(M1[i]), float(M2[i]))
        np.testing.assert_allclose(R[:, i], want, rtol=1e-13, atol=1e-14)
        inv = model.inverse(p, X[5, i], X[6, i], acc[0, i], acc[1, i])
        np.testing.assert_allclose([I1[i], I2[i]], inv, rtol=1e-13, atol=1e-14)


def test_inverse_manoeuvre_equals_converse_solve() -> None:
    man = Manoeuvre(R=1.5, direction="right")
    ref = tracking.reference_for(man, dt=0.02)
    inv = batched.inverse_manoeuvre(SETS, ref)
    for i, p in enumerate(SETS):
        d = converse.solve(p, man, t=np.asarray(ref.t))
        np.testing.assert_allclose(inv["M1"][i], d["M1"], rtol=0, atol=1e-13)
        np.testing.assert_allclose(inv["M2"][i], d["M2"], rtol=0, atol=1e-13)


def test_open_loop_matches_reference_solver_and_fmu_integrator() -> None:
    H, T = 0.01, 6.0
    ff = Manoeuvre().torque_function(Params())
    t, X = batched.simulate(SETS, ff, T, H=H, x0=[0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    held = np.array([ff(float(tk)) for tk in t])
    for i, p in enumerate(SETS):
        tr = simulate(p, TorqueTable.from_arrays(t, held[:, 0], held[:, 1]), T, x0=X[0, i], t_eval=t)
        # RK4 truncation only (the smooth rolling model's tanh near rest is the stiffest part)
        tol = 1e-6 if p.smooth else 1e-10
        assert np.abs(tr.x - X[:, i, :]).max() < tol
        # the FMU's own float integrator: equal up to rounding
        dyn = model.Dynamics(p)
        x = list(X[0, i])
        for k in range(len(t) - 1):
            x = rk4(dyn.rhs, x, *held[k], H, substeps(H))
        np.testing.assert_allclose(X[-1, i], x, rtol=1e-12, atol=1e-12)


def test_closed_loop_matches_reference_solver_per_set() -> None:
    man = Manoeuvre(turn_deg=45.0)
    ref = tracking.reference_for(man)
    mdl = control.mismatched(Params())
    x0 = [0.0, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0]
    res = batched.track(SETS[:2], mdl, ref, x0=x0, keep=True)
    for i, p in enumerate(SETS[:2]):
        r = tracking.track_reference(p, control.TrackingController(mdl, ref), x0=x0)
        assert np.abs(r.x - res["X"][:, i, :]).max() < 1e-6
        s = r.summary()
        for name in ("e_max", "e_rms", "e_final", "M1_peak", "M2_peak"):
            assert res[name][i] == pytest.approx(s[name], rel=1e-5, abs=1e-8), name
        assert res["e_max"][i] < 0.055


def test_bad_batches_are_named() -> None:
    with pytest.raises(ValueError, match="at least one"):
        batched.ParamBatch([])
    with pytest.raises(ValueError, match="x0"):
        batched.simulate(SETS, lambda t: (0.0, 0.0), 1.0, x0=[0.0] * 6)


def test_generated_sources_are_current() -> None:
    from maggibot.numerics import compiled
    from maggibot.symbolic import codegen_batched

    for name, text in codegen_batched.generate().items():
        assert (compiled.NATIVE_DIR / name).read_text() == text, (
            f"{name} is stale: run python -m maggibot.symbolic.codegen_batched"
        )
    assert codegen_batched.NUMPY_PATH.read_text() == codegen_batched.numpy_source(), (
        "numerics/batched_generated.py is stale: run python -m maggibot.symbolic.codegen_batched"
    )
    assert compiled.MODEL_ORDER == codegen_batched.MODEL_FIELDS
    assert compiled.GAIN_ORDER == codegen_batched.GAIN_FIELDS


def test_compiled_core_equals_the_numpy_solver_per_set() -> None:
    from maggibot.numerics import compiled

    ref = tracking.reference_for(Manoeuvre(turn_deg=45.0, t_straight1=0.5, t_straight2=0.5))
    mdl = control.mismatched(Params())
    gains = control.Gains(k_x=3.0, k_p=15.0)
    x0 = np.array([[0.01 * i, 0.05, 0.02 * i, 0.0, 0.0, 0.1 * i, 0.0] for i in range(len(SETS))])
    for sub in (2.5e-3, 0.01):
        want = batched.track(SETS, mdl, ref, gains, 0.01, x0=x0, max_substep=sub)
        got, status = compiled.track(SETS, mdl, ref, gains, 0.01, x0, sub)
        assert not status.any()
        for k in batched.FIGURES:  # atol: e_final is a few 1e-5 m, a difference of ~1 m positions
            np.testing.assert_allclose(got[k], want[k], rtol=1e-11, atol=1e-14, err_msg=k)


def test_torque_limit_and_friction_need_as_the_float_controller_and_model() -> None:
    """With a torque limit that binds (and holds the integrals), both batched cores give the
    figures of TrackingController on the float model, mu_req_peak from the float model's
    friction need at each sample with the new torques (what the sweep's FMU loop reads)."""
    from maggibot.numerics import compiled

    ref = tracking.reference_for(Manoeuvre(turn_deg=90.0, t_straight1=0.3, t_straight2=0.3))
    mdl = control.mismatched(Params())
    limit, Ts = 0.35, 0.01
    x0 = np.array([[0.0, 0.05 * (i + 1), 0.0, 0.0, 0.0, 0.0, 0.0] for i in range(len(SETS))])
    fast = batched.track(SETS, mdl, ref, None, Ts, x0=x0, torque_limit=limit)
    comp, status = compiled.track(SETS, mdl, ref, None, Ts, x0, torque_limit=limit)
    assert not status.any()
    n = round(ref.duration / Ts)
    for i, p in enumerate(SETS):
        ctl = control.TrackingController(mdl, ref, torque_limit=limit)
        dyn = model.Dynamics(p)
        x = list(x0[i])
        X, M, mu = [x], [], []
        for k in range(n):
            M1, M2 = ctl.step(k * Ts, x[0], x[1], x[2], x[5], x[6])
            mu.append(np.sqrt(dyn.mu_req_sq(x, M1, M2)))
            x = rk4(dyn.rhs, x, M1, M2, Ts, substeps(Ts))
            X.append(x)
            M.append((M1, M2))
        refs = np.array([ref.pose(k * Ts) for k in range(n + 1)])
        want = batched.run_figures(
            np.arange(n + 1) * Ts, np.array(X)[:, None], np.array(M)[:, None], refs, np.array(mu)[:, None]
        )
        assert want["M1_peak"][0] == limit or want["M2_peak"][0] == limit  # the limit binds
        for k in batched.FIGURES:
            for got in (fast, comp):
                assert got[k][i] == pytest.approx(want[k][0], rel=1e-9, abs=1e-14), (i, k)


def test_no_compiler_means_the_numpy_fallback(monkeypatch: pytest.MonkeyPatch, tmp_path) -> None:
    from maggibot.cosim import sweep
    from maggibot.numerics import compiled

    monkeypatch.setenv("PATH", str(tmp_path))  # no cc, gcc or clang
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("MAGGIBOT_CACHE", str(tmp_path / "cache"))  # and nothing cached
    compiled._library.cache_clear()
    compiled.available.cache_clear()
    try:
        with pytest.raises(compiled.CompiledCoreError, match="no C compiler"):
            compiled.build()
        assert sweep.resolve_solver("batched") == "numpy"
        with pytest.raises(sweep.SweepError, match="compiled core is not available"):
            sweep.resolve_solver("compiled")
    finally:
        compiled._library.cache_clear()
        compiled.available.cache_clear()
