"""The high-accuracy reference solver (scipy) that every FMU is validated against.

The 7-state ODE ``[xA, yA, beta, alpha1, alpha2, alpha1_dot, alpha2_dot]`` is integrated
with DOP853 (or Radau) at rtol = atol = 1e-12 and restarted at every input discontinuity,
so no step straddles a jump of the torques.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.errors import MaggibotError
from ..core.model import STATE_NAMES, Dynamics
from ..core.params import Params

TorqueFunction = Callable[[float], tuple[float, float]]


class InputError(MaggibotError, ValueError):
    """A torque input that cannot be used (non-finite, unordered times, ...)."""


@dataclass(frozen=True)
class TorqueTable:
    """Piecewise-constant torques: ``M[i]`` holds on ``[t[i], t[i+1])`` (zero-order hold).

    The last value holds beyond the last time.  Units: s, N.m.
    """

    t: tuple[float, ...]
    M1: tuple[float, ...]
    M2: tuple[float, ...]

    def __post_init__(self) -> None:
        n = len(self.t)
        if n == 0 or len(self.M1) != n or len(self.M2) != n:
            raise InputError("torque table: t, M1 and M2 must be non-empty and of equal length")
        if not all(math.isfinite(v) for v in (*self.t, *self.M1, *self.M2)):
            raise InputError("torque table: times and torques must be finite")
        if any(b <= a for a, b in zip(self.t, self.t[1:], strict=False)):
            raise InputError("torque table: times must be strictly increasing")

    @classmethod
    def from_arrays(cls, t: Sequence[float], M1: Sequence[float], M2: Sequence[float]) -> TorqueTable:
        return cls(tuple(map(float, t)), tuple(map(float, M1)), tuple(map(float, M2)))

    def __call__(self, t: float) -> tuple[float, float]:
        i = max(bisect.bisect_right(self.t, t) - 1, 0)
        return self.M1[i], self.M2[i]

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return self.t


@dataclass
class Trajectory:
    """A solved run: ``x[k]`` is the state at ``t[k]``, ``M[k]`` the torques applied from ``t[k]``."""

    params: Params
    t: np.ndarray
    x: np.ndarray  # shape (n, 7)
    M: np.ndarray  # shape (n, 2)
    nfev: int = 0
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        if name in STATE_NAMES:
            return self.x[:, STATE_NAMES.index(name)]
        if name in ("M1", "M2"):
            return self.M[:, ("M1", "M2").index(name)]
        if name == "t":
            return self.t
        return self.outputs()[name]

    def outputs(self) -> dict[str, np.ndarray]:
        """All FMU outputs along the trajectory (states and derived quantities)."""
        if not self.extra:
            dyn = Dynamics(self.params)
            rows = [
                dyn.outputs(xk, float(Mk[0]), float(Mk[1])) for xk, Mk in zip(self.x, self.M, strict=True)
            ]
            self.extra = {k: np.array([r[k] for r in rows]) for k in rows[0]} if rows else {}
        out = {name: self.x[:, i] for i, name in enumerate(STATE_NAMES)}
        out.update(self.extra)
        return out


def _held(dyn: Dynamics, M: tuple[float, float]) -> Callable[[float, Any], list[float]]:
    M1, M2 = M
    return lambda t, y: dyn.rhs(y, M1, M2)


def _varying(dyn: Dynamics, torques: TorqueFunction) -> Callable[[float, Any], list[float]]:
    def fun(t: float, y: Any) -> list[float]:
        M1, M2 = torques(t)
        return dyn.rhs(y, M1, M2)

    return fun


def simulate(
    params: Params,
    torques: TorqueFunction | TorqueTable,
    t_end: float,
    x0: Sequence[float] | None = None,
    t_eval: Sequence[float] | np.ndarray | None = None,
    *,
    t0: float = 0.0,
    breakpoints: Sequence[float] = (),
    method: str = "DOP853",
    rtol: float = 1e-12,
    atol: float = 1e-12,
) -> Trajectory:
    """Integrate the robot from ``t0`` to ``t_end`` [s] under ``torques`` [N.m].

    ``breakpoints`` are times where a callable's torques jump (a TorqueTable brings its own);
    the integration restarts at each.  ``t_eval`` defaults to 1001 equally spaced points.
    """
    if not (math.isfinite(t0) and math.isfinite(t_end) and t_end > t0):
        raise InputError(f"need finite t_end > t0, got t0={t0}, t_end={t_end}")
    x = [0.0] * 7 if x0 is None else [float(v) for v in x0]
    if len(x) != 7 or not all(math.isfinite(v) for v in x):
        raise InputError("x0 must be 7 finite numbers: " + ", ".join(STATE_NAMES))
    te = np.linspace(t0, t_end, 1001) if t_eval is None else np.asarray(t_eval, dtype=float)
    if te.size and (te[0] < t0 or te[-1] > t_end or np.any(np.diff(te) < 0)):
        raise InputError("t_eval must be sorted and inside [t0, t_end]")
    bps = set(breakpoints)
    if isinstance(torques, TorqueTable):
        bps |= set(torques.breakpoints)
    edges = [t0, *sorted(b for b in bps if t0 < b < t_end), t_end]
    dyn = Dynamics(params)
    from scipy.integrate import solve_ivp  # here: importing scipy.integrate costs ~0.3 s

    xs = np.empty((te.size, 7))
    Ms = np.empty((te.size, 2))
    nfev = 0
    for a, b in itertools.pairwise(edges):
        last = b == t_end
        mask = (te >= a) & ((te <= b) if last else (te < b))
        fun = _held(dyn, torques(a)) if isinstance(torques, TorqueTable) else _varying(dyn, torques)
        sol = solve_ivp(fun, (a, b), x, method=method, rtol=rtol, atol=atol, dense_output=True)
        if not sol.success:
            raise RuntimeError(f"reference solver failed on [{a}, {b}]: {sol.message}")
        nfev += sol.nfev
        if mask.any():
            xs[mask] = sol.sol(te[mask]).T
            xs[mask & (te == a)] = x  # exact start values, no interpolation at the segment start
            for i in np.flatnonzero(mask):
                Ms[i] = torques(float(te[i]))
        x = list(sol.y[:, -1])
    if not np.all(np.isfinite(xs)):
        raise RuntimeError("reference solution is not finite: check the torques and parameters")
    return Trajectory(params, te, xs, Ms, nfev)
