"""Identify the robot's inertia and rolling resistance from a measured run (``maggibot identify``).

Maggi's equations are linear in six base parameters ``theta = (M11, M12, M22, m4_l2, R1, R2)``
(the regressor is generated from the sympy derivation, :mod:`maggibot.symbolic.regressor`).
Measured wheel rates are noisy, so they are never differentiated: the equations are
integrated over short windows ``[t_a, t_b]`` (torque impulse = momentum change)::

    int M_i dt = Y_acc(alpha_dot(t_b) - alpha_dot(t_a)) theta + int Y_vel(alpha_dot, rho) dt theta

with the torques held from each sample to the next (as ``/robot/torques`` defines them) and
the velocity terms by Simpson's rule.  Consecutive windows share no sample, so their
noise is independent.  Least squares gives theta and, from the residuals, the covariance and
95 % intervals (Student t).  The physical parameters follow from a second fit in
``phi = (m4, J4A, m4_l2, R1, R2)`` with the mass matrix affine in ``m4`` and
``J4A = Iz4 + m4 l2^2`` (the wheels' data known):
``l2 = m4_l2 / m4``, ``Iz4 = J4A - m4_l2^2 / m4``, ``f_i = R_i / N_i`` (intervals by the
delta method).

Identifiability is checked on the regressor scaled by the nominal (known) parameter values:
a direction that the run determines only to worse than :data:`MAX_RELATIVE_UNCERTAINTY` of
its nominal size (or not at all) is refused, naming the base parameters involved and why.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from ..core.errors import MaggibotError
from ..core.params import ParameterError, Params, params_from_mapping
from ..logs.reader import is_mcap, read_series
from ..logs.writer import LogError
from . import identify_regressor as gen

BASE_NAMES: tuple[str, ...] = gen.BASE_NAMES
PHYSICAL_NAMES = ("m4", "l2", "Iz4", "f1", "f2")
BASE_UNITS = {"M11": "kg.m2", "M12": "kg.m2", "M22": "kg.m2", "m4_l2": "kg.m", "R1": "N.m", "R2": "N.m"}
PHYSICAL_UNITS = {"m4": "kg", "l2": "m", "Iz4": "kg.m2", "f1": "m", "f2": "m"}
CSV_COLUMNS = ("t", "M1", "M2", "alpha1_dot", "alpha2_dot")
#: Default window of the integrated equations [s].
DEFAULT_WINDOW = 0.5
#: Fewest windows a fit accepts (2 equations each, 6 unknowns).
MIN_WINDOWS = 12
#: Windows in which a rolling shape rho changes by more than this between two samples are left
#: out: the smooth model's tanh is not resolved there (a wheel passing through zero rate).
RHO_STEP_MAX = 0.02
#: A direction of the base parameters known worse than this fraction of its nominal size (for the
#: mass-matrix entries: of the matrix's largest entry) is refused.
MAX_RELATIVE_UNCERTAINTY = 0.25


#: Each direction's excitation must exceed this multiple of what the rate noise alone gives
#: (the errors-in-variables bias then stays below about 1/MIN_SIGNAL_TO_NOISE**2).
MIN_SIGNAL_TO_NOISE = 5.0


def rate_noise(*rates: np.ndarray) -> float:
    """Estimated white-noise sigma of sampled rates [rad/s]: robust spread of second differences / sqrt(6)."""
    d2 = np.concatenate([np.diff(np.asarray(w, float), 2) for w in rates])
    if d2.size == 0:
        return 0.0
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / math.sqrt(6.0))


class IdentificationError(MaggibotError, ValueError):
    """Data that cannot identify the robot (the message names the problem)."""


@dataclass
class Measurement:
    """A measured run: times [s], torques [N.m], wheel rates [rad/s]; ``known`` from the log."""

    t: np.ndarray
    M1: np.ndarray
    M2: np.ndarray
    alpha1_dot: np.ndarray
    alpha2_dot: np.ndarray
    known: dict[str, float | str] = dataclasses.field(default_factory=dict)
    source: str = "measurement"

    def check(self) -> None:
        """Raise IdentificationError for unequal lengths, non-finite values or unsorted times."""
        cols = {c: np.asarray(getattr(self, c), dtype=float) for c in CSV_COLUMNS}
        n = cols["t"].size
        for c, v in cols.items():
            if v.ndim != 1 or v.size != n:
                raise IdentificationError(f"{self.source}: column {c} has {v.size} values, t has {n}")
            bad = np.flatnonzero(~np.isfinite(v))
            if bad.size:
                raise IdentificationError(
                    f"{self.source}: {c} is not finite ({v[bad[0]]}) at sample {bad[0]} ({bad.size} such)"
                )
        dt = np.diff(cols["t"])
        if dt.size and np.any(dt <= 0):
            k = int(np.flatnonzero(dt <= 0)[0])
            raise IdentificationError(
                f"{self.source}: times not strictly increasing at sample {k + 1} "
                f"(t={cols['t'][k]} then {cols['t'][k + 1]})"
            )


def read_csv(path: Path) -> Measurement:
    """A CSV with a header naming at least t, M1, M2, alpha1_dot, alpha2_dot; ``#`` lines skipped."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise IdentificationError(f"{path}: cannot read: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise IdentificationError(f"{path}: neither an MCAP log nor a text CSV file") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise IdentificationError(f"{path}: empty (no header row)")
    rows = list(csv.reader(lines))
    header = [h.strip() for h in rows[0]]
    missing = [c for c in CSV_COLUMNS if c not in header]
    if missing:
        raise IdentificationError(
            f"{path}: header lacks column(s) {', '.join(missing)} (needs {', '.join(CSV_COLUMNS)})"
        )
    idx = {c: header.index(c) for c in CSV_COLUMNS}
    data: dict[str, list[float]] = {c: [] for c in CSV_COLUMNS}
    for lineno, row in enumerate(rows[1:], start=2):
        for c, i in idx.items():
            try:
                data[c].append(float(row[i]))
            except (IndexError, ValueError):
                cell = row[i] if i < len(row) else "(missing)"
                raise IdentificationError(
                    f"{path}: data row {lineno - 1}, column {c}: {cell!r} is not a number"
                ) from None
    a = {c: np.array(data[c]) for c in CSV_COLUMNS}
    return Measurement(a["t"], a["M1"], a["M2"], a["alpha1_dot"], a["alpha2_dot"], source=str(path))


def read_log(path: Path) -> Measurement:
    """A log of ``maggibot simulate``: /robot/torques, /robot/state and the ``parameters`` metadata."""
    try:
        s = read_series(path, {"/robot/torques": ("M1", "M2"), "/robot/state": ("alpha1_dot", "alpha2_dot")})
    except LogError as exc:
        raise IdentificationError(str(exc)) from None
    tq, st = s.times["/robot/torques"], s.times["/robot/state"]
    if tq != st:
        raise IdentificationError(
            f"{path}: /robot/torques and /robot/state are not sampled at the same times"
        )
    known: dict[str, float | str] = {}
    fields = {f.name for f in dataclasses.fields(Params)}
    for k, v in s.metadata.get("parameters", {}).items():
        if k in fields:
            try:
                known[k] = v if k == "rolling_model" else float(v)
            except ValueError:
                raise IdentificationError(f"{path}: metadata parameters.{k}={v!r} is not a number") from None
    return Measurement(
        np.array(tq),
        np.array(s.values["/robot/torques.M1"]),
        np.array(s.values["/robot/torques.M2"]),
        np.array(s.values["/robot/state.alpha1_dot"]),
        np.array(s.values["/robot/state.alpha2_dot"]),
        known,
        str(path),
    )


def read_measurement(path: Path) -> Measurement:
    """An MCAP log (by its magic bytes) or a CSV file."""
    path = Path(path)
    if not path.is_file():
        raise IdentificationError(f"{path}: no such file")
    return read_log(path) if is_mcap(path) else read_csv(path)


def known_params(
    meas: Measurement, overrides: Mapping[str, float | str] | None = None, default_rolling: str = "paper"
) -> Params:
    """The known values: the paper's, then the log's ``parameters``, then ``overrides``."""
    values: dict[str, float | str] = {"rolling_model": default_rolling}
    values.update(meas.known)
    values.update(dict(overrides or {}))
    try:
        return params_from_mapping(values, base=Params(rolling_model=str(values["rolling_model"])))
    except ParameterError as exc:
        raise IdentificationError(f"known values: {exc}") from None


def nominal_base(p: Params) -> np.ndarray:
    """The base parameters theta of a parameter set (generated from the derivation)."""
    m = gen.mass_matrix_entries(p.m1, p.m2, p.m4, p.r, p.l1, p.l2, p.Iz1, p.Iz2, p.Ix1, p.Ix2, p.Iz4)
    return np.array([*m, p.m4 * p.l2, p.N1 * p.f1, p.N2 * p.f2])


# --- the windowed regression ------------------------------------------------------------------
@dataclass
class Windows:
    """The integrated equations: ``Phi theta = y``, rows [wheel 1 of every window, wheel 2 ...]."""

    Phi: np.ndarray  # (2 n, 6)
    y: np.ndarray  # (2 n,) torque impulses [N.m.s]
    duration: np.ndarray  # (n,) window lengths [s]
    t_mid: np.ndarray  # (n,) window centres [s]
    dropped: int = 0  # windows left out (rolling shape not resolved by the samples)


def windows(meas: Measurement, p: Params, window: float = DEFAULT_WINDOW) -> Windows:
    """Integrate the regressor over consecutive windows of about ``window`` seconds."""
    t = np.asarray(meas.t, float)
    w1, w2 = np.asarray(meas.alpha1_dot, float), np.asarray(meas.alpha2_dot, float)
    M1, M2 = np.asarray(meas.M1, float), np.asarray(meas.M2, float)
    if not (math.isfinite(window) and window > 0):
        raise IdentificationError(f"window={window}: must be > 0 s")
    dt = float(np.median(np.diff(t))) if t.size > 1 else math.inf
    per = 2 * max(1, round(window / dt / 2)) if math.isfinite(dt) else 2  # intervals (even: Simpson)
    starts = np.arange(0, t.size - per, per + 1)
    if starts.size < MIN_WINDOWS:
        raise IdentificationError(
            f"{meas.source}: too few samples: {t.size} samples give {starts.size} windows of {per} "
            f"intervals ({per * dt:.3g} s); need {MIN_WINDOWS} ({MIN_WINDOWS * (per + 1) + 1} samples)"
        )
    if p.rolling_model == "smooth":
        rho1, rho2 = np.tanh(w1 / p.rolling_eps), np.tanh(w2 / p.rolling_eps)
    else:
        rho1, rho2 = np.ones_like(w1), np.ones_like(w2)
    Yv = np.array(gen.regressor_velocity(w1, w2, rho1, rho2, p.r, p.l1), dtype=float)  # (2, 6, n)
    h = np.diff(t)
    # Simpson's rule (for unequal steps) on every pair of intervals [t_i, t_i+2]
    h1, h2 = h[:-1], h[1:]
    pair = (
        (h1 + h2)
        / 6.0
        * (
            (2.0 - h2 / h1) * Yv[..., :-2]
            + (h1 + h2) ** 2 / (h1 * h2) * Yv[..., 1:-1]
            + (2.0 - h1 / h2) * Yv[..., 2:]
        )
    )
    # the held-torque impulse, cumulative, differenced per window
    cum_M = np.stack([np.concatenate([[0.0], np.cumsum(M[:-1] * h)]) for M in (M1, M2)])
    # windows where the samples do not resolve the rolling shape are left out
    step = np.maximum(np.abs(np.diff(rho1)), np.abs(np.diff(rho2)))
    worst = np.array([step[i : i + per].max() for i in starts])
    keep = worst <= RHO_STEP_MAX
    dropped = int(starts.size - keep.sum())
    starts = starts[keep]
    if starts.size < MIN_WINDOWS:
        raise IdentificationError(
            f"{meas.source}: too few usable windows ({starts.size}, {dropped} left out because a wheel "
            f"passes through zero rate faster than the samples resolve the smooth rolling model)"
        )
    a, b = starts, starts + per
    Ya = np.array(gen.regressor_acceleration(w1[b] - w1[a], w2[b] - w2[a], p.r, p.l1), dtype=float)
    Phi = Ya + np.stack([pair[..., i : i + per : 2].sum(axis=-1) for i in a], axis=-1)  # (2, 6, n)
    y = cum_M[:, b] - cum_M[:, a]  # (2, n)
    Phi2 = np.concatenate([Phi[0].T, Phi[1].T])
    return Windows(Phi2, np.concatenate([y[0], y[1]]), t[b] - t[a], 0.5 * (t[a] + t[b]), dropped)


@dataclass(frozen=True)
class Estimate:
    value: float
    ci95: tuple[float, float]

    def as_dict(self) -> dict[str, Any]:
        return {"value": self.value, "ci95": list(self.ci95)}


@dataclass
class Identification:
    """The result: base and physical parameters with 95 % intervals, and the fit's figures."""

    base: dict[str, Estimate]
    params: dict[str, Estimate]
    samples: int
    windows: int
    rms_residual: float  # [N.m], residual impulse / window length
    condition: float  # of the nominally scaled regressor
    known: Params
    theta: np.ndarray
    regression: Windows

    def as_dict(self) -> dict[str, Any]:
        return {
            "base": {k: v.as_dict() for k, v in self.base.items()},
            "params": {k: v.as_dict() for k, v in self.params.items()},
            "fit": {
                "samples": self.samples,
                "windows": self.windows,
                "windows_left_out": self.regression.dropped,
                "rms_residual": self.rms_residual,
                "condition": self.condition,
                "rolling_model": self.known.rolling_model,
            },
        }

    def identified_params(self) -> Params:
        """The known values with m4, l2, Iz4, f1, f2 replaced by the identified ones."""
        return self.known.replace(**{k: v.value for k, v in self.params.items()})

    def format(self) -> str:
        lines = [f"{'parameter':<10} {'value':>12} {'95 % interval':>27}  unit"]
        for group, units in ((self.base, BASE_UNITS), (self.params, PHYSICAL_UNITS)):
            for k, e in group.items():
                lines.append(f"{k:<10} {e.value:>12.6g} [{e.ci95[0]:>12.6g}, {e.ci95[1]:>12.6g}]  {units[k]}")
            lines.append("")
        lines.append(
            f"fit: {self.samples} samples, {self.windows} windows ({self.regression.dropped} left out), "
            f"rms residual {self.rms_residual:.3g} N.m "
            f"(window-mean torque), condition {self.condition:.3g}, rolling model {self.known.rolling_model}"
        )
        return "\n".join(lines)

    def predicted_window_torques(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(window centres [s], measured, predicted window-mean torques (n, 2) [N.m])."""
        w = self.regression
        n = w.duration.size
        meas = (w.y / np.tile(w.duration, 2)).reshape(2, n).T
        pred = (w.Phi @ self.theta / np.tile(w.duration, 2)).reshape(2, n).T
        return w.t_mid, meas, pred


def _reason(names: list[str], U: np.ndarray, beta_dot_max: float) -> str:
    """Why the directions ``U`` (rows, in theta) are not determined, in the robot's terms."""
    parts = []
    if "m4_l2" in names:
        parts.append(
            f"m4_l2 (so l2): too little yaw rate while moving (max |beta_dot| = {beta_dot_max:.3g} rad/s), "
            "the velocity terms m4 l2 vA beta_dot are not excited"
        )
    if any(n in names for n in ("M11", "M12", "M22")):
        # the mass part of each direction against yaw (1, -1, 1) and forward (1, 1, 1) changes
        mass = U[:, :3] / (np.linalg.norm(U[:, :3], axis=1, keepdims=True) + 1e-300)
        yaw = float(np.abs(mass @ np.array([1.0, -1.0, 1.0])).max()) / math.sqrt(3)
        fwd = float(np.abs(mass @ np.array([1.0, 1.0, 1.0])).max()) / math.sqrt(3)
        if yaw > 0.5:
            parts.append(
                "the yaw inertia (so Iz4): too little yaw acceleration; drive turns of changing rate"
            )
        if fwd > 0.5:
            parts.append("the mass (so m4): too little forward acceleration; change speed")
    for i in (1, 2):
        if f"R{i}" in names:
            parts.append(f"R{i} (so f{i}): the rolling torque of wheel {i} is not separated from its inertia")
    return "; ".join(parts)


def _fit(Phi: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, int]:
    """Least squares: (estimate, covariance, residual variance, degrees of freedom)."""
    sol, *_ = np.linalg.lstsq(Phi, y, rcond=None)
    res = y - Phi @ sol
    dof = Phi.shape[0] - Phi.shape[1]
    s2 = float(res @ res) / dof
    cov = s2 * np.linalg.pinv(Phi.T @ Phi)
    return sol, cov, s2, dof


def identify(meas: Measurement, known: Params, window: float = DEFAULT_WINDOW) -> Identification:
    """Fit the base and physical parameters of ``known``'s robot to the measured run."""
    meas.check()
    for i, N in ((1, known.N1), (2, known.N2)):
        if not N > 0:
            raise IdentificationError(f"known N{i}={N} N: f{i} = R{i}/N{i} needs a normal load > 0")
    w1, w2 = np.asarray(meas.alpha1_dot, float), np.asarray(meas.alpha2_dot, float)
    if max(np.abs(w1).max(initial=0.0), np.abs(w2).max(initial=0.0)) < 1e-3:
        raise IdentificationError(
            f"{meas.source}: the wheels do not turn (|alpha_dot| < 1e-3 rad/s): nothing to identify"
        )
    reg = windows(meas, known, window)
    Phi, y = reg.Phi, reg.y
    nominal = nominal_base(known)
    # the identifiability check, on the regressor in units of the nominal values (the mass-matrix
    # entries all in units of the matrix's size: M12 is a small difference of large terms)
    scale = np.abs(nominal)
    scale[:3] = np.abs(nominal[:3]).max()
    scale = np.where(scale > 0, scale, 1e-3 * scale.max())
    Phis = Phi * scale
    _, sv, Vt = np.linalg.svd(Phis, full_matrices=False)
    sol_s, *_ = np.linalg.lstsq(Phis, y, rcond=None)
    dof = Phi.shape[0] - Phi.shape[1]
    res = y - Phis @ sol_s
    s = math.sqrt(float(res @ res) / dof)
    tq = float(stats.t.ppf(0.975, dof))
    beta_dot_max = float(np.abs(known.r * (w1 - w2) / (2 * known.l1)).max())
    zero = sv <= 1e-9 * sv[0]
    rel = np.where(zero, np.inf, tq * s / np.where(zero, 1.0, sv))
    # Noise in the measured rate changes also looks like excitation (and biases the fit towards
    # zero): each direction's singular value must exceed the one that noise alone would give.
    sigma = rate_noise(w1, w2)
    n_w = reg.duration.size
    s2v = scale[:3, None] ** 2 * Vt[:, :3].T ** 2  # (3, 6)
    floor = np.sqrt(2.0 * sigma**2 * n_w * (s2v[0] + 2.0 * s2v[1] + s2v[2]))
    snr = sv / np.maximum(floor, 1e-300)
    rel = np.where(snr < MIN_SIGNAL_TO_NOISE, np.inf, rel)
    bad = rel > MAX_RELATIVE_UNCERTAINTY
    if bad.any():
        V = Vt[bad]  # the poorly determined directions (scaled units)
        weight = np.sqrt((V**2).sum(axis=0))  # each parameter's share in them
        names = [BASE_NAMES[j] for j in range(6) if weight[j] > 0.3]
        if any(n in names for n in ("M11", "M12", "M22")):
            names = ["M11", "M12", "M22", *(n for n in names if n not in ("M11", "M12", "M22"))]
        worst = float(rel[bad].max())
        how = (
            f"not beyond what the rate noise (sigma ~ {sigma:.2g} rad/s) alone gives"
            if not math.isfinite(worst)
            else f"only to +-{100 * worst:.0f} % of the nominal size"
        )
        raise IdentificationError(
            f"{meas.source}: cannot identify {', '.join(names)}: the run determines "
            f"{'it' if len(names) == 1 else 'them'} {how}; {_reason(names, V * scale, beta_dot_max)}"
        )
    condition = float(sv[0] / sv[-1])
    theta, cov, _, dof = _fit(Phi, y)
    se = np.sqrt(np.diag(cov))
    base = {
        n: Estimate(float(theta[j]), (float(theta[j] - tq * se[j]), float(theta[j] + tq * se[j])))
        for j, n in enumerate(BASE_NAMES)
    }
    # physical parameters: theta = c0 + T phi, phi = (m4, J4A, m4_l2, R1, R2)
    p = known
    c, B = gen.mass_matrix_affine(p.m1, p.m2, p.r, p.l1, p.Iz1, p.Iz2, p.Ix1, p.Ix2)
    c0 = np.array([*c, 0.0, 0.0, 0.0], dtype=float)
    T = np.zeros((6, 5))
    T[:3, :2] = np.array(B, dtype=float)
    T[3:, 2:] = np.eye(3)
    phi, cov_phi, _, _ = _fit(Phi @ T, y - Phi @ c0)
    m4, J4A, c4, R1, R2 = phi
    if not m4 > 0:
        raise IdentificationError(
            f"{meas.source}: identified frame mass m4={m4:.4g} kg is not positive; check the known wheel data"
        )
    values = np.array([m4, c4 / m4, J4A - c4 * c4 / m4, R1 / p.N1, R2 / p.N2])
    # Jacobian of (m4, l2, Iz4, f1, f2) with respect to phi
    Jac = np.zeros((5, 5))
    Jac[0, 0] = 1.0
    Jac[1, 0], Jac[1, 2] = -c4 / m4**2, 1.0 / m4
    Jac[2, 0], Jac[2, 1], Jac[2, 2] = c4 * c4 / m4**2, 1.0, -2.0 * c4 / m4
    Jac[3, 3], Jac[4, 4] = 1.0 / p.N1, 1.0 / p.N2
    se_p = np.sqrt(np.diag(Jac @ cov_phi @ Jac.T))
    params = {
        n: Estimate(float(values[j]), (float(values[j] - tq * se_p[j]), float(values[j] + tq * se_p[j])))
        for j, n in enumerate(PHYSICAL_NAMES)
    }
    rms = float(np.sqrt(np.mean(((y - Phi @ theta) / np.tile(reg.duration, 2)) ** 2)))
    return Identification(base, params, int(np.asarray(meas.t).size), n_w, rms, condition, known, theta, reg)
