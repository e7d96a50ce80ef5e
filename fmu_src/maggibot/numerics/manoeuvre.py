"""The paper's manoeuvre: start-up, straight, circular arc, straight, braking.

Speed ``vA`` and curvature ``kappa`` follow quintic smooth steps, so ``vA``, ``beta_dot`` and
their first and second derivatives are continuous: the inverse-dynamics torques are
continuous and so is their rate.  The yaw rate is ``beta_dot = vA * kappa``.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..core import model
from ..core.errors import MaggibotError
from ..core.params import Params


class ManoeuvreError(MaggibotError, ValueError):
    """Manoeuvre settings that do not make a manoeuvre (the message names the setting)."""


def _step(s: float) -> tuple[float, float, float]:
    """Quintic smooth step S(s) on [0, 1] and its first two derivatives in s."""
    if s <= 0.0:
        return 0.0, 0.0, 0.0
    if s >= 1.0:
        return 1.0, 0.0, 0.0
    s2 = s * s
    return (
        s2 * s * (10.0 - 15.0 * s + 6.0 * s2),
        30.0 * s2 * (1.0 - s) ** 2,
        60.0 * s * (1.0 - s) * (1.0 - 2.0 * s),
    )


#: Most samples :meth:`Manoeuvre.sample` computes on its own grid (about 0.2 GB of columns; the
#: inverse dynamics loops over them in Python, ~10 s per million).
MAX_SAMPLES = 1_000_000


@dataclass(frozen=True)
class Manoeuvre:
    """The five phases of the paper's Section 3, parametrised (SI units, angles in degrees).

    Defaults: vA = 0.3 m/s, R = 2 m, start-up 2 s, straight 3 s, a 90 degree left arc entered
    and left through 1 s curvature ramps, straight 3 s, braking 2 s.
    """

    vA: float = 0.3
    R: float = 2.0
    turn_deg: float = 90.0
    direction: str = "left"
    t_startup: float = 2.0
    t_straight1: float = 3.0
    t_ramp: float = 1.0
    t_straight2: float = 3.0
    t_brake: float = 2.0

    def __post_init__(self) -> None:
        for name in ("vA", "R", "t_startup", "t_brake"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ManoeuvreError(f"manoeuvre {name}={v}: must be finite and > 0")
        if self.turn_deg > 0 and not self.t_ramp > 0:
            raise ManoeuvreError(f"manoeuvre t_ramp={self.t_ramp}: must be > 0 for a turn (curvature ramps)")
        for name in ("turn_deg", "t_straight1", "t_ramp", "t_straight2"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ManoeuvreError(f"manoeuvre {name}={v}: must be finite and >= 0")
        if self.direction not in ("left", "right"):
            raise ManoeuvreError(f"manoeuvre direction={self.direction!r}: must be 'left' or 'right'")
        if self.turn_deg > 0 and self.t_arc < 0:
            raise ManoeuvreError(
                f"manoeuvre turn_deg={self.turn_deg}: too small for the curvature ramps at "
                f"vA={self.vA} m/s, R={self.R} m, t_ramp={self.t_ramp} s (the two ramps alone turn "
                f"{math.degrees(self.vA * self.t_ramp / self.R):.4g} deg: lower vA or t_ramp, or raise R)"
            )

    @property
    def t_arc(self) -> float:
        """Duration of the constant-curvature part of the arc [s]."""
        if self.turn_deg == 0:
            return 0.0
        # each ramp turns vA/R * t_ramp / 2 (the smooth step averages one half)
        return math.radians(self.turn_deg) * self.R / self.vA - self.t_ramp

    @cached_property
    def phases(self) -> list[tuple[str, float, float]]:
        """(name, start, end) of each phase [s]."""
        names = ["start-up", "straight", "arc entry", "arc", "arc exit", "straight", "braking"]
        turn = self.turn_deg > 0
        durs = [
            self.t_startup,
            self.t_straight1,
            self.t_ramp if turn else 0.0,
            self.t_arc,
            self.t_ramp if turn else 0.0,
            self.t_straight2,
            self.t_brake,
        ]
        out, t = [], 0.0
        for n, d in zip(names, durs, strict=True):
            if d > 0:
                out.append((n, t, t + d))
                t += d
        return out

    @cached_property
    def duration(self) -> float:
        """Total duration [s]."""
        return self.phases[-1][2]

    @property
    def breakpoints(self) -> list[float]:
        """Phase boundaries (where the third derivatives jump) [s]."""
        return [ph[1] for ph in self.phases[1:]]

    def profile(self, t: float) -> tuple[float, float, float, float]:
        """(vA [m/s], vA_dot [m/s2], beta_dot [rad/s], beta_ddot [rad/s2]) at time t [s]."""
        v = vd = k = kd = 0.0
        t1 = self.t_startup
        t4 = self.duration
        t3 = t4 - self.t_brake
        if t < t1:
            S, dS, _ = _step(t / t1)
            v, vd = self.vA * S, self.vA * dS / t1
        elif t < t3:
            v = self.vA
        elif t < t4:
            S, dS, _ = _step((t - t3) / self.t_brake)
            v, vd = self.vA * (1.0 - S), -self.vA * dS / self.t_brake
        kmax = (1.0 if self.direction == "left" else -1.0) / self.R
        if self.turn_deg > 0:
            ta = self.t_startup + self.t_straight1
            tb = ta + self.t_ramp
            tc = tb + self.t_arc
            td = tc + self.t_ramp
            if ta <= t < tb:
                S, dS, _ = _step((t - ta) / self.t_ramp)
                k, kd = kmax * S, kmax * dS / self.t_ramp
            elif tb <= t < tc:
                k = kmax
            elif tc <= t < td:
                S, dS, _ = _step((t - tc) / self.t_ramp)
                k, kd = kmax * (1.0 - S), -kmax * dS / self.t_ramp
        return v, vd, v * k, vd * k + v * kd

    def sample(self, p: Params, t: np.ndarray | None = None, dt: float = 0.01) -> dict[str, np.ndarray]:
        """The commanded motion at times ``t`` [s] (default every ``dt``), with the pose
        integrated at rtol 1e-12: t, xA, yA, beta, alpha1, alpha2, their rates, vA,
        vA_dot, beta_dot, beta_ddot, alpha1_ddot, alpha2_ddot."""
        if t is None:
            if not (math.isfinite(dt) and dt > 0.0):
                raise ManoeuvreError(f"sample interval dt={dt} s: must be finite and > 0")
            n_real = self.duration / dt
            if not 0.5 <= n_real <= MAX_SAMPLES:
                raise ManoeuvreError(
                    f"sample interval dt={dt} s: gives {n_real + 1:.3g} samples over the manoeuvre's "
                    f"{self.duration:.6g} s (about {24 * 8 * (n_real + 1) / 1e9:.3g} GB of columns; "
                    f"need 1 .. {MAX_SAMPLES:.0e}): use a larger dt or a shorter manoeuvre"
                )
            n = round(n_real)
            t = np.linspace(0.0, n * dt, n + 1)
        t = np.asarray(t, dtype=float)
        prof = np.array([self.profile(float(tk)) for tk in t])
        v, vd, w, wd = prof.T

        def kin(tk: float, y: np.ndarray) -> list[float]:
            vk, _, wk, _ = self.profile(tk)
            a1, a2 = model.wheel_rates(p, vk, wk)
            return [vk * math.cos(y[2]), vk * math.sin(y[2]), wk, a1, a2]

        from scipy.integrate import solve_ivp  # here: importing scipy.integrate costs ~0.3 s

        pose = np.empty((t.size, 5))
        edges = [0.0, *self.breakpoints, max(self.duration, float(t[-1]))]
        y = np.zeros(5)
        for a, b in itertools.pairwise(edges):
            mask = (t >= a) & ((t < b) if b != edges[-1] else (t <= b))
            sol = solve_ivp(kin, (a, b), y, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
            if mask.any():
                pose[mask] = sol.sol(t[mask]).T
            y = sol.y[:, -1]
        a1d = (v + p.l1 * w) / p.r
        a2d = (v - p.l1 * w) / p.r
        return {
            "t": t,
            "xA": pose[:, 0],
            "yA": pose[:, 1],
            "beta": pose[:, 2],
            "alpha1": pose[:, 3],
            "alpha2": pose[:, 4],
            "alpha1_dot": a1d,
            "alpha2_dot": a2d,
            "alpha_dot": 0.5 * (a1d + a2d),
            "vA": v,
            "vA_dot": vd,
            "beta_dot": w,
            "beta_ddot": wd,
            "alpha1_ddot": (vd + p.l1 * wd) / p.r,
            "alpha2_ddot": (vd - p.l1 * wd) / p.r,
            "alpha_ddot": vd / p.r,
        }

    def torque_function(self, p: Params):  # type: ignore[no-untyped-def]
        """The inverse-dynamics torques as a function t -> (M1, M2) [N.m] (feed-forward)."""

        def torques(t: float) -> tuple[float, float]:
            v, vd, w, wd = self.profile(t)
            return model.inverse_v(p, v, w, vd, wd)

        return torques
