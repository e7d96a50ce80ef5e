"""Batched, vectorised numpy solver: many parameter sets at once.

The equations are generated from :mod:`maggibot.symbolic.derivation` (``maggi_form()``: the mass
matrix M and the velocity terms h, ``M e'' + h = M_i - R_i``) by sympy's NumPy printer into
numpy functions of the parameters and wheel rates (:mod:`maggibot.numerics.batched_generated`,
written at build time by :mod:`maggibot.symbolic.codegen_batched`), so there is no second
hand-written copy of the dynamics and no sympy at run time.  Integration is the FMU's own
scheme (classical RK4 with
:func:`maggibot.core.integrator.substeps` equal sub-steps per communication step, torques held
over the step), so a batched run reproduces the FMU loop up to rounding for the paper's
rolling model.  (For the smooth model the FMU refines its sub-steps where a wheel rate nears
zero; the batched solver keeps them fixed: within 1e-6 of the reference solver there.)

Arrays are state-major: a state is ``X[7, N]`` for N parameter sets, rows in
:data:`maggibot.core.model.STATE_NAMES` order.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import lru_cache
from typing import Any

import numpy as np

from ..core.control_law import DEFAULT_TORQUE_LIMIT, ControlError, Gains, Reference, control_law
from ..core.integrator import MAX_SUBSTEP
from ..core.model import STATE_NAMES
from ..core.params import REAL_NAMES, ROLLING_MODELS, Params

Array = np.ndarray


def substeps(step_size: float, max_substep: float = MAX_SUBSTEP) -> int:
    """Number of equal RK4 sub-steps for a communication step [s] (the FMU's rule)."""
    if not (math.isfinite(max_substep) and max_substep > 0):
        raise ValueError(f"max_substep={max_substep}: must be finite and > 0")
    return max(1, math.ceil(step_size / max_substep * (1.0 - 1e-12)))


@lru_cache(maxsize=1)
def _rolling_laws() -> dict[str, Callable[..., Any]]:
    """derivation.rolling_torques of each rolling model as a numpy function of
    (N1, N2, f1, f2, rolling_eps, alpha1_dot, alpha2_dot), returning (R1, R2)."""
    import sympy as sp

    from ..symbolic import derivation as d

    args = [*d.ROLLING_SYMBOLS, d.alpha1_d, d.alpha2_d]
    return {
        name: sp.lambdify(args, list(d.rolling_torques(name)), modules="numpy") for name in ROLLING_MODELS
    }


@lru_cache(maxsize=1)
def _generated() -> tuple[Callable[..., Any], Callable[..., Any], Callable[..., Any]]:
    """From the derivation, as numpy functions (printed at build time into
    :mod:`maggibot.numerics.batched_generated` by :mod:`maggibot.symbolic.codegen_batched`, so no
    sympy here): the mass matrix entries (a, b, d) of the parameters; the velocity terms split
    as h_i = C_i(params) * H_i(alpha1_dot, alpha2_dot): C of the parameters (evaluated once per
    set) and H of the wheel rates (per step)."""
    from . import batched_generated as g

    return g.mass, g.coefficients, g.velocity


@lru_cache(maxsize=1)
def _generated_friction() -> Callable[..., Any]:
    """From the derivation, as a numpy function: (mu_req1, mu_req2) of the parameters, N1, N2,
    the wheel rates and accelerations, the torques and rolling torques (friction_use of the
    contact forces; printed at build time into :mod:`maggibot.numerics.batched_generated`)."""
    from . import batched_generated as g

    return g.friction


class ParamBatch:
    """N parameter sets as arrays: ``batch.values[name]`` has shape (N,) for every real parameter."""

    def __init__(self, params: Sequence[Params]) -> None:
        if not params:
            raise ValueError("a parameter batch needs at least one parameter set")
        self.params = list(params)
        self.values = {name: np.array([float(getattr(p, name)) for p in params]) for name in REAL_NAMES}
        self.smooth = np.array([p.rolling_model == "smooth" for p in params])
        self.n = len(self.params)

    def symbol_args(self) -> list[Array]:
        """The parameter arrays in derivation.PARAM_SYMBOLS order."""
        from .batched_generated import PARAM_NAMES

        return [self.values[name] for name in PARAM_NAMES]


class BatchedDynamics:
    """The 7-state ODE for N parameter sets (generated from the derivation)."""

    def __init__(self, batch: ParamBatch) -> None:
        self.batch = batch
        mass, C, self._H = _generated()
        n = batch.n
        args = batch.symbol_args()
        a, b, d = (np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy() for v in mass(*args))
        det = a * d - b * b
        self.mass = (a, b, d)
        self.i11, self.i12, self.i22 = d / det, -b / det, a / det
        self._C = [np.broadcast_to(np.asarray(c, dtype=float), (n,)).copy() for c in C(*args)]
        self._args = args
        v = batch.values
        self.k = v["r"] / 2.0
        self.g = v["r"] / (2.0 * v["l1"])
        self._laws = _rolling_laws()
        self._rolling_args = [v[s] for s in ("N1", "N2", "f1", "f2", "rolling_eps")]
        zero = np.zeros(n)
        # the paper model's torques are constant: evaluated once (used directly while no set is smooth)
        self.R1, self.R2 = (np.broadcast_to(r, (n,)).copy() for r in self._law("paper", zero, zero))
        self.smooth = batch.smooth
        self.any_smooth = bool(batch.smooth.any())

    def _law(self, model: str, a1d: Array, a2d: Array) -> list[Array]:
        return self._laws[model](*self._rolling_args, a1d, a2d)  # type: ignore[no-any-return]

    def rolling(self, a1d: Array, a2d: Array) -> tuple[Array, Array]:
        """Rolling-resistance torques [N.m] per set: derivation.rolling_torques of each set's model."""
        if not self.any_smooth:
            return self.R1, self.R2
        S1, S2 = self._law("smooth", a1d, a2d)
        return np.where(self.smooth, S1, self.R1), np.where(self.smooth, S2, self.R2)

    def velocity_terms(self, a1d: Array, a2d: Array) -> tuple[Array, Array]:
        """The derivation's h (velocity terms) [N.m] per set."""
        H1, H2 = self._H(*self._args, a1d, a2d)
        return self._C[0] * H1, self._C[1] * H2

    def accelerations(self, a1d: Array, a2d: Array, M1: Array, M2: Array) -> tuple[Array, Array]:
        """Wheel angular accelerations [rad/s2]."""
        h1, h2 = self.velocity_terms(a1d, a2d)
        R1, R2 = self.rolling(a1d, a2d)
        u1 = M1 - R1 - h1
        u2 = M2 - R2 - h2
        return self.i11 * u1 + self.i12 * u2, self.i12 * u1 + self.i22 * u2

    def _accelerations_paper(self, a1d: Array, a2d: Array, M1: Array, M2: Array) -> tuple[Array, Array]:
        """accelerations() for the paper's constant rolling torques, given M1 - R1, M2 - R2."""
        h1, h2 = self.velocity_terms(a1d, a2d)
        u1 = M1 - h1
        u2 = M2 - h2
        return self.i11 * u1 + self.i12 * u2, self.i12 * u1 + self.i22 * u2

    def rhs(self, X: Array, M1: Array, M2: Array) -> Array:
        """dX/dt for X of shape (7, N)."""
        beta, a1d, a2d = X[2], X[5], X[6]
        out = np.empty_like(X)
        v = self.k * (a1d + a2d)
        np.multiply(v, np.cos(beta), out=out[0])
        np.multiply(v, np.sin(beta), out=out[1])
        np.multiply(self.g, a1d - a2d, out=out[2])
        out[3] = a1d
        out[4] = a2d
        out[5], out[6] = self.accelerations(a1d, a2d, M1, M2)
        return out

    def step(self, X: Array, M1: Array, M2: Array, H: float, max_substep: float = MAX_SUBSTEP) -> Array:
        """Advance X by one communication step H [s], torques held, in RK4 sub-steps of at most
        ``max_substep`` (default: the FMU's, so the result equals the FMU's to rounding).

        The classical RK4 of the 7-state ODE, arranged for speed: the derivatives depend on
        beta and the wheel rates only, so the stage values of xA, yA, alpha1, alpha2 are never
        formed (they would not be used); the update of every state is the usual RK4 sum.
        """
        n = substeps(H, max_substep)
        h = H / n
        h2, h6 = 0.5 * h, h / 6.0
        k, g = self.k, self.g
        x, y, b, a1, a2, w1, w2 = X
        if self.any_smooth:
            accelerations = self.accelerations
        else:  # constant rolling torques: M - R once per step
            accelerations = self._accelerations_paper
            M1, M2 = M1 - self.R1, M2 - self.R2
        for _ in range(n):
            ks = []
            bs, w1s, w2s = b, w1, w2
            for stage in range(4):
                v = k * (w1s + w2s)
                kx = v * np.cos(bs)
                ky = v * np.sin(bs)
                kb = g * (w1s - w2s)
                d1, d2 = accelerations(w1s, w2s, M1, M2)
                ks.append((kx, ky, kb, w1s, w2s, d1, d2))
                if stage < 3:
                    c = h2 if stage < 2 else h
                    bs, w1s, w2s = b + c * kb, w1 + c * d1, w2 + c * d2
            q1, q2, q3, q4 = ks
            x, y, b, a1, a2, w1, w2 = (
                s0 + h6 * (r1 + 2.0 * (r2 + r3) + r4)
                for s0, r1, r2, r3, r4 in zip((x, y, b, a1, a2, w1, w2), q1, q2, q3, q4, strict=True)
            )
        return np.stack((x, y, b, a1, a2, w1, w2))

    def mu_req(self, X: Array, M1: Array, M2: Array) -> tuple[Array, Array]:
        """Friction coefficient each wheel needs (mu_req1, mu_req2) [-] at states X[7, N], torques (N,)."""
        a1d, a2d = X[5], X[6]
        a1dd, a2dd = self.accelerations(a1d, a2d, M1, M2)
        R1, R2 = self.rolling(a1d, a2d)
        v = self.batch.values
        f = _generated_friction()
        mu1, mu2 = f(*self._args, v["N1"], v["N2"], a1d, a2d, a1dd, a2dd, M1, M2, R1, R2)
        return mu1, mu2

    def inverse(self, a1d: Array, a2d: Array, a1dd: Array, a2dd: Array) -> tuple[Array, Array]:
        """Inverse dynamics: torques (M1, M2) [N.m] per set from wheel rates and accelerations."""
        a, b, d = self.mass
        h1, h2 = self.velocity_terms(a1d, a2d)
        R1, R2 = self.rolling(a1d, a2d)
        return a * a1dd + b * a2dd + h1 + R1, b * a1dd + d * a2dd + h2 + R2


def _x0_array(x0: Sequence[float] | Array | None, n: int) -> Array:
    if x0 is None:
        return np.zeros((7, n))
    a = np.asarray(x0, dtype=float)
    if a.shape == (7,):
        return np.repeat(a[:, None], n, axis=1)
    if a.shape == (n, 7):
        return a.T.copy()
    raise ValueError(f"x0 must have shape (7,) or ({n}, 7), got {a.shape}")


def simulate(
    params: Sequence[Params],
    torques: Callable[[float], tuple[Any, Any]],
    t_end: float,
    H: float = 0.01,
    x0: Sequence[float] | Array | None = None,
) -> tuple[Array, Array]:
    """Open loop for N sets: ``torques(t)`` -> (M1, M2) (scalars or (N,) arrays) held over each
    communication step [t, t+H).  Returns (t (n+1,), X (n+1, N, 7))."""
    if not (math.isfinite(t_end) and t_end > 0 and math.isfinite(H) and H > 0):
        raise ValueError(f"need finite t_end > 0 and H > 0, got t_end={t_end}, H={H}")
    dyn = BatchedDynamics(ParamBatch(params))
    n = round(t_end / H)
    X = _x0_array(x0, dyn.batch.n)
    out = np.empty((n + 1, dyn.batch.n, 7))
    out[0] = X.T
    for k in range(n):
        M1, M2 = torques(k * H)
        X = dyn.step(X, np.asarray(M1, dtype=float), np.asarray(M2, dtype=float), H)
        out[k + 1] = X.T
    return np.arange(n + 1) * H, out


def inverse_manoeuvre(params: Sequence[Params], ref: Reference) -> dict[str, Array]:
    """The converse problem for N sets along a reference: t (n,), M1, M2 (N, n) [N.m]."""
    dyn = BatchedDynamics(ParamBatch(params))
    t = np.asarray(ref.t)
    cols = dict(zip(Reference.COLUMNS[1:], (np.asarray(c) for c in ref.cols), strict=True))
    # time along axis 0, sets along axis 1: the per-set constants (N,) broadcast
    r, l1 = dyn.batch.values["r"], dyn.batch.values["l1"]
    v, w = cols["vA"][:, None], cols["beta_dot"][:, None]
    vd, wd = cols["vA_dot"][:, None], cols["beta_ddot"][:, None]
    a1d, a2d = (v + l1 * w) / r, (v - l1 * w) / r
    M1, M2 = dyn.inverse(a1d, a2d, (vd + l1 * wd) / r, (vd - l1 * wd) / r)
    M1, M2, a1d, a2d = M1.T, M2.T, a1d.T, a2d.T
    return {"t": t, "M1": M1, "M2": M2, "alpha1_dot": a1d, "alpha2_dot": a2d}


def track(
    params: Sequence[Params],
    model_params: Params,
    ref: Reference,
    gains: Gains | None = None,
    Ts: float = 0.01,
    x0: Sequence[float] | Array | None = None,
    t_end: float | None = None,
    keep: bool = False,
    max_substep: float = MAX_SUBSTEP,
    torque_limit: float = DEFAULT_TORQUE_LIMIT,
) -> dict[str, Array]:
    """Closed loop for N robots (one controller model ``model_params``, one reference) with the
    controller law of :mod:`maggibot.core.control_law` on arrays, torques limited to
    ``torque_limit`` [N.m] as :meth:`~maggibot.core.control_law.TrackingController.step` does.
    Returns the per-run figures of :data:`FIGURES` (accumulated step by step, the definitions
    of :func:`run_figures`), and with ``keep`` also t, X (n+1, N, 7), M (n, N, 2), ref (n+1, 3).
    ``max_substep`` [s]: the RK4 sub-step bound (default the FMU's; ``Ts`` itself is 4x
    cheaper, see the README)."""
    g = gains or Gains()
    if isinstance(torque_limit, bool) or not (isinstance(torque_limit, int | float) and torque_limit > 0):
        raise ControlError(f"torque limit M_max={torque_limit!r} N.m: must be > 0")
    L = float(torque_limit)
    dyn = BatchedDynamics(ParamBatch(params))
    N = dyn.batch.n
    n = round((ref.duration if t_end is None else t_end) / Ts)
    X = _x0_array(x0, N)
    i1 = np.zeros(N)
    i2 = np.zeros(N)
    e_max = np.zeros(N)
    e_sq = np.zeros(N)
    M_peak = np.zeros((2, N))
    M_sq = np.zeros((2, N))
    energy = np.zeros(N)
    mu_peak = np.zeros(N)
    if keep:
        xs = np.empty((n + 1, N, 7))
        Ms = np.empty((n, N, 2))
        refs = np.empty((n + 1, 3))
    for k in range(n + 1):
        t = k * Ts
        pose = ref.pose(t)
        e = np.hypot(X[0] - pose[0], X[1] - pose[1])
        np.maximum(e_max, e, out=e_max)
        e_sq += e * e
        if keep:
            xs[k] = X.T
            refs[k] = pose
        if k == n:
            break
        ff = ref.feed_forward(model_params, t)
        args = (np.cos, np.sin, model_params, g, ref.at(t), ff, X[0], X[1], X[2], X[5], X[6], i1, i2)
        M1, M2, i1_new, i2_new = control_law(*args, Ts)
        sat = (np.abs(M1) > L) | (np.abs(M2) > L)
        if sat.any():  # saturated: these robots' integrals hold (TrackingController.step)
            H1, H2, _, _ = control_law(*args, 0.0)
            M1, M2 = np.where(sat, H1, M1), np.where(sat, H2, M2)
            i1_new, i2_new = np.where(sat, i1, i1_new), np.where(sat, i2, i2_new)
        i1, i2 = i1_new, i2_new
        M1, M2 = np.minimum(np.maximum(M1, -L), L), np.minimum(np.maximum(M2, -L), L)
        mu1, mu2 = dyn.mu_req(X, M1, M2)
        np.maximum(mu_peak, np.maximum(mu1, mu2), out=mu_peak)
        X_new = dyn.step(X, M1, M2, Ts, max_substep)
        np.maximum(M_peak[0], np.abs(M1), out=M_peak[0])
        np.maximum(M_peak[1], np.abs(M2), out=M_peak[1])
        M_sq[0] += M1 * M1
        M_sq[1] += M2 * M2
        energy += M1 * (X_new[3] - X[3]) + M2 * (X_new[4] - X[4])
        if keep:
            Ms[k, :, 0], Ms[k, :, 1] = M1, M2
        X = X_new
    out = {
        "e_max": e_max,
        "e_rms": np.sqrt(e_sq / (n + 1)),
        "e_final": e,
        "M1_peak": M_peak[0],
        "M2_peak": M_peak[1],
        "M1_rms": np.sqrt(M_sq[0] / n),
        "M2_rms": np.sqrt(M_sq[1] / n),
        "energy": energy,
        "mu_req_peak": mu_peak,
    }
    if keep:
        out.update({"t": np.arange(n + 1) * Ts, "X": xs, "M": Ms, "ref": refs})
    return out


#: Per-run figures of a tracking run and their units.
FIGURES = {
    "e_max": "m",
    "e_rms": "m",
    "e_final": "m",
    "M1_peak": "N.m",
    "M2_peak": "N.m",
    "M1_rms": "N.m",
    "M2_rms": "N.m",
    "energy": "J",
    "mu_req_peak": "1",  # the larger wheel's peak friction need over the held steps
}


def run_figures(t: Array, X: Array, M: Array, ref: Array, mu_req: Array | None = None) -> dict[str, Array]:
    """Figures of tracking runs sampled every step: t (n+1,), X (n+1, N, 7), M (n, N, 2) held
    over each step, ref (n+1, 3) commanded pose.  Position error at the samples; torque RMS
    over the held steps (exact for a zero-order hold); energy delivered by both drives
    sum M_i (alpha_i(t+H) - alpha_i(t)) (exact for held torques).  ``mu_req`` (n, N, 2): the
    wheels' friction need at the start of each held step (gives mu_req_peak)."""
    e = np.hypot(X[:, :, 0] - ref[:, None, 0], X[:, :, 1] - ref[:, None, 1])
    i1, i2 = STATE_NAMES.index("alpha1"), STATE_NAMES.index("alpha2")
    dA1 = np.diff(X[:, :, i1], axis=0)
    dA2 = np.diff(X[:, :, i2], axis=0)
    return {
        "e_max": e.max(axis=0),
        "e_rms": np.sqrt(np.mean(e**2, axis=0)),
        "e_final": e[-1],
        "M1_peak": np.abs(M[:, :, 0]).max(axis=0),
        "M2_peak": np.abs(M[:, :, 1]).max(axis=0),
        "M1_rms": np.sqrt(np.mean(M[:, :, 0] ** 2, axis=0)),
        "M2_rms": np.sqrt(np.mean(M[:, :, 1] ** 2, axis=0)),
        "energy": np.sum(M[:, :, 0] * dA1 + M[:, :, 1] * dA2, axis=0),
    } | ({} if mu_req is None else {"mu_req_peak": mu_req.max(axis=(0, 2))})
