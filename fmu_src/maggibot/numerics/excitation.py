"""An exciting motion for identification: speed and yaw rate as sums of sines, tracked in closed loop.

Open loop the robot is yaw-unstable when driving forward (its centre of mass is behind the
axle), so the excitation is a commanded motion for the tracking controller
(:class:`maggibot.core.control_law.TrackingController`)::

    vA(t)       = vA_mean + sum_i a_i sin(2 pi f_i t)          [m/s]
    beta_dot(t) =           sum_i b_i sin(2 pi g_i t)          [rad/s]

Changing speed excites the mass (m4), changing yaw rate the yaw inertia (Iz4), yaw rate while
moving the coupling m4 l2, and the run's duration the rolling resistance.  With the defaults
both wheels keep rolling forward (the paper's rolling model holds only then).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..core.control_law import ControlError, Reference

#: Default sines: (amplitude, frequency [Hz]); incommensurate frequencies.
VA_SINES: tuple[tuple[float, float], ...] = ((0.2, 0.11), (0.1, 0.37))
BETA_DOT_SINES: tuple[tuple[float, float], ...] = ((0.8, 0.13), (0.5, 0.41))


@dataclass(frozen=True)
class Excitation:
    """The commanded motion (SI units); ``duration`` [s]."""

    duration: float = 30.0
    vA_mean: float = 0.6
    vA_sines: tuple[tuple[float, float], ...] = VA_SINES
    beta_dot_sines: tuple[tuple[float, float], ...] = BETA_DOT_SINES

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ControlError(f"excitation duration={self.duration}: must be finite and > 0")
        if not math.isfinite(self.vA_mean):
            raise ControlError(f"excitation vA_mean={self.vA_mean}: must be finite")
        for name in ("vA_sines", "beta_dot_sines"):
            for i, pair in enumerate(getattr(self, name)):
                if len(pair) != 2 or not all(math.isfinite(v) for v in pair) or not pair[1] > 0:
                    raise ControlError(f"excitation {name}[{i}]={pair!r}: needs [amplitude, frequency > 0]")

    def speeds(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(vA, vA_dot, beta, beta_dot, beta_ddot) at times t [s] (beta from 0 at t = 0)."""
        t = np.asarray(t, dtype=float)
        vA, vA_dot = np.full_like(t, self.vA_mean), np.zeros_like(t)
        for a, f in self.vA_sines:
            w = 2 * math.pi * f
            vA = vA + a * np.sin(w * t)
            vA_dot = vA_dot + a * w * np.cos(w * t)
        beta, bd, bdd = np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)
        for b, g in self.beta_dot_sines:
            w = 2 * math.pi * g
            beta = beta + b * (1.0 - np.cos(w * t)) / w
            bd = bd + b * np.sin(w * t)
            bdd = bdd + b * w * np.cos(w * t)
        return vA, vA_dot, beta, bd, bdd

    def reference(self, dt: float = 0.005) -> Reference:
        """The commanded motion from the origin, heading along X, as a controller Reference."""
        n = max(2, math.ceil(self.duration / dt - 1e-9))
        t = np.linspace(0.0, self.duration, n + 1)
        vA, vA_dot, beta, bd, bdd = self.speeds(t)
        # pose: Simpson-accurate enough on the fine grid (midpoint values from the closed form)
        tm = 0.5 * (t[1:] + t[:-1])
        vm, _, bm, _, _ = self.speeds(tm)
        h = np.diff(t)

        def integral(f: np.ndarray, fm: np.ndarray) -> np.ndarray:
            return np.concatenate([[0.0], np.cumsum(h / 6.0 * (f[:-1] + 4.0 * fm + f[1:]))])

        xA = integral(vA * np.cos(beta), vm * np.cos(bm))
        yA = integral(vA * np.sin(beta), vm * np.sin(bm))
        cols = {"t": t, "xA": xA, "yA": yA, "beta": beta, "vA": vA, "vA_dot": vA_dot}
        cols.update({"beta_dot": bd, "beta_ddot": bdd})
        table = {k: [float(x) for x in v] for k, v in cols.items()}
        return Reference(table, {"excitation": self.describe()})

    def initial_wheel_rates(self, r: float, l1: float) -> tuple[float, float]:
        """Wheel rates [rad/s] of the commanded motion at t = 0 (start moving, no transient)."""
        vA, _, _, bd, _ = self.speeds(np.array([0.0]))
        return float((vA[0] + l1 * bd[0]) / r), float((vA[0] - l1 * bd[0]) / r)

    def describe(self) -> dict[str, str]:
        return {
            "duration": repr(self.duration),
            "vA_mean": repr(self.vA_mean),
            "vA_sines": repr([list(p) for p in self.vA_sines]),
            "beta_dot_sines": repr([list(p) for p in self.beta_dot_sines]),
        }


def sines(values: Sequence[Sequence[float]]) -> tuple[tuple[float, float], ...]:
    """Pairs [amplitude, frequency] as a tuple of tuples."""
    return tuple((float(a), float(f)) for a, f in values)
