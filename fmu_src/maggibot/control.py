"""Tracking control: inverse-dynamics feed-forward plus a two-loop feedback.

The controller makes point A follow a :class:`~maggibot.manoeuvre.Manoeuvre` with a model of
the robot (``model``, usually not the true robot).  Three parts, every sample period ``Ts``:

1. **Feed-forward** torques ``(M1_ff, M2_ff) = inverse_v(model, vA_r, beta_dot_r, vA_dot_r,
   beta_ddot_r)``: the paper's converse problem on the commanded motion.
2. **Outer kinematic loop** (Kanayama et al. 1990) on the pose error in the robot frame
   ``e_x, e_y, e_beta``: commanded speeds ``vA_c = vA_r cos(e_beta) + k_x e_x`` and
   ``beta_dot_c = beta_dot_r + vA_r (k_y e_y + k_b sin(e_beta))``, turned into wheel-rate
   commands with :func:`maggibot.model.wheel_rates`.
3. **Inner dynamic loop**: PI on the wheel-rate error ``e_i = alpha_i_dot_c - alpha_i_dot``,
   mapped through the model's mass matrix, ``M = M_ff + Mass (k_p e + k_i integral(e))``, so the
   gains are accelerations [rad/s2 per rad/s] whatever the robot's size.

The inner loop is what stabilises the yaw (straight driving with the frame's centre of mass
behind the axle is yaw-unstable open loop); the integral removes the steady torque error of a
wrong model; the outer loop removes the pose drift the wheel loop cannot see.

The law is written once in :func:`control_law` with plain arithmetic and passed-in ``cos``,
``sin``, ``atan2``: it runs on floats (one robot, inside an FMU or an fmpy loop) and on numpy
arrays (many robots at once, :mod:`maggibot.batched`).  No numpy on the float path.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from . import model
from .manoeuvre import Manoeuvre
from .params import Params


class ControlError(ValueError):
    """Controller settings that cannot work (the message names the setting)."""


@dataclass(frozen=True)
class Gains:
    """Feedback gains.

    k_x [1/s], k_y [1/m2], k_b [1/m]: outer loop; with vA_r = 0.3 m/s the lateral error
    behaves like a 2nd-order system with natural frequency vA_r sqrt(k_y) = 1.5 rad/s and
    damping k_b / (2 sqrt(k_y)) = 1.  k_p [1/s], k_i [1/s2]: inner wheel-rate PI (double pole
    at 10 rad/s, well below the sampling rate and well above the outer loop).
    """

    k_x: float = 2.0
    k_y: float = 25.0
    k_b: float = 10.0
    k_p: float = 20.0
    k_i: float = 100.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
                raise ControlError(f"gain {f.name}={v!r}: must be a finite number >= 0")


#: Signals the controller reads from the robot (FMU output names).
MEASURED = ("xA", "yA", "beta", "alpha1_dot", "alpha2_dot")


def control_law(
    cos: Callable[[Any], Any],
    sin: Callable[[Any], Any],
    atan2: Callable[[Any, Any], Any],
    p: Params,
    g: Gains,
    ref: tuple[Any, ...],
    ff: tuple[Any, Any],
    xA: Any,
    yA: Any,
    beta: Any,
    a1d: Any,
    a2d: Any,
    i1: Any,
    i2: Any,
    Ts: float,
) -> tuple[Any, Any, Any, Any]:
    """One sample of the tracking law: (M1 [N.m], M2 [N.m], i1', i2' [rad]).

    ``ref = (xA_r, yA_r, beta_r, vA_r, beta_dot_r)`` (commanded pose and speeds, SI),
    ``ff`` the feed-forward torques, ``i1, i2`` the integrals of the wheel-rate errors.
    Works on floats and on numpy arrays alike (pass math or numpy functions).
    """
    xr, yr, br, vr, wr = ref
    dx, dy = xr - xA, yr - yA
    c, s = cos(beta), sin(beta)
    ex = c * dx + s * dy
    ey = -s * dx + c * dy
    eb = atan2(sin(br - beta), cos(br - beta))
    v_c = vr * cos(eb) + g.k_x * ex
    w_c = wr + vr * (g.k_y * ey + g.k_b * sin(eb))
    a1c, a2c = model.wheel_rates(p, v_c, w_c)
    e1, e2 = a1c - a1d, a2c - a2d
    i1 = i1 + e1 * Ts
    i2 = i2 + e2 * Ts
    u1 = g.k_p * e1 + g.k_i * i1
    u2 = g.k_p * e2 + g.k_i * i2
    (ma, mb), (_, md) = model.mass_matrix(p)
    return ff[0] + ma * u1 + mb * u2, ff[1] + mb * u1 + md * u2, i1, i2


class Reference:
    """The commanded motion of a manoeuvre as plain-float tables (linear interpolation).

    ``at(t)`` -> (xA_r [m], yA_r [m], beta_r [rad], vA_r [m/s], beta_dot_r [rad/s]);
    ``feed_forward(p, t)`` -> inverse-dynamics torques (M1, M2) [N.m] for model ``p``.
    """

    def __init__(self, man: Manoeuvre, dt: float = 0.005) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ControlError(f"reference dt={dt}: must be finite and > 0")
        self.man = man
        s = man.sample(Params(), dt=dt)  # the pose does not depend on the parameters
        self.t = [float(v) for v in s["t"]]
        self.xA = [float(v) for v in s["xA"]]
        self.yA = [float(v) for v in s["yA"]]
        self.beta = [float(v) for v in s["beta"]]

    def pose(self, t: float) -> tuple[float, float, float]:
        """Commanded (xA [m], yA [m], beta [rad]) at t [s] (held after the end)."""
        ts = self.t
        if t <= ts[0]:
            return self.xA[0], self.yA[0], self.beta[0]
        if t >= ts[-1]:
            return self.xA[-1], self.yA[-1], self.beta[-1]
        i = bisect.bisect_right(ts, t) - 1
        u = (t - ts[i]) / (ts[i + 1] - ts[i])
        return (
            self.xA[i] + u * (self.xA[i + 1] - self.xA[i]),
            self.yA[i] + u * (self.yA[i + 1] - self.yA[i]),
            self.beta[i] + u * (self.beta[i + 1] - self.beta[i]),
        )

    def at(self, t: float) -> tuple[float, float, float, float, float]:
        x, y, b = self.pose(t)
        v, _, w, _ = self.man.profile(t)
        return x, y, b, v, w

    def feed_forward(self, p: Params, t: float) -> tuple[float, float]:
        v, vd, w, wd = self.man.profile(t)
        return model.inverse_v(p, v, w, vd, wd)


class TrackingController:
    """The tracking controller for one robot, in plain floats.

    ``model`` is the controller's idea of the robot; ``Ts`` [s] its sample period.  Call
    :meth:`step` once per period with the measured signals; it returns the torques to hold
    until the next call.
    """

    def __init__(
        self,
        model_params: Params,
        manoeuvre: Manoeuvre | None = None,
        gains: Gains | None = None,
        Ts: float = 0.01,
        reference: Reference | None = None,
    ) -> None:
        if not (math.isfinite(Ts) and Ts > 0):
            raise ControlError(f"sample period Ts={Ts}: must be finite and > 0")
        self.p = model_params
        self.gains = gains or Gains()
        self.Ts = Ts
        self.ref = reference or Reference(manoeuvre or Manoeuvre())
        self.i1 = 0.0
        self.i2 = 0.0

    @property
    def manoeuvre(self) -> Manoeuvre:
        return self.ref.man

    def reset(self) -> None:
        """Clear the integrators."""
        self.i1 = self.i2 = 0.0

    def step(
        self, t: float, xA: float, yA: float, beta: float, a1d: float, a2d: float
    ) -> tuple[float, float]:
        """Torques (M1, M2) [N.m] at time t [s] from the measured pose and wheel rates."""
        ref = self.ref.at(t)
        ff = self.ref.feed_forward(self.p, t)
        M1, M2, self.i1, self.i2 = control_law(
            math.cos, math.sin, math.atan2, self.p, self.gains, ref, ff, xA, yA, beta, a1d, a2d,
            self.i1, self.i2, self.Ts,
        )  # fmt: skip
        return M1, M2


def mismatched(p: Params, factor: float = 1.2) -> Params:
    """The controller's model in the standard robustness test: m4 and Iz4 scaled by ``factor``."""
    return p.replace(m4=p.m4 * factor, Iz4=p.Iz4 * factor)


@dataclass
class TrackingResult:
    """A closed-loop run sampled at the controller's periods (SI units)."""

    t: np.ndarray
    x: np.ndarray  # (n, 7) robot states
    M: np.ndarray  # (n, 2) torques applied from t[k]
    ref: np.ndarray  # (n, 3) commanded xA, yA, beta

    @property
    def position_error(self) -> np.ndarray:
        """|A - A_r| [m] at each sample."""
        return np.hypot(self.x[:, 0] - self.ref[:, 0], self.x[:, 1] - self.ref[:, 1])

    def summary(self) -> dict[str, float]:
        """max and RMS position error [m], final error [m], torque peaks |M| [N.m]."""
        e = self.position_error
        return {
            "e_max": float(e.max()),
            "e_rms": float(np.sqrt(np.mean(e**2))),
            "e_final": float(e[-1]),
            "M1_peak": float(np.abs(self.M[:, 0]).max()),
            "M2_peak": float(np.abs(self.M[:, 1]).max()),
        }


def track_reference(
    plant: Params,
    controller: TrackingController,
    x0: Sequence[float] | None = None,
    t_end: float | None = None,
) -> TrackingResult:
    """Closed loop with the reference solver: the controller sampled every ``Ts`` with its
    torques zero-order held, the robot integrated by :func:`maggibot.reference.simulate`
    (DOP853, rtol=atol=1e-12) over each period."""
    from .reference import TorqueTable, simulate

    Ts = controller.Ts
    T = controller.manoeuvre.duration if t_end is None else t_end
    n = round(T / Ts)
    x = [0.0] * 7 if x0 is None else [float(v) for v in x0]
    ts, xs, Ms, refs = [], [], [], []
    controller.reset()
    for k in range(n + 1):
        t = k * Ts
        M1, M2 = controller.step(t, x[0], x[1], x[2], x[5], x[6])
        if not (math.isfinite(M1) and math.isfinite(M2)):
            raise ControlError(f"controller torques not finite at t={t:.3f} s")
        ts.append(t)
        xs.append(list(x))
        Ms.append((M1, M2))
        refs.append(controller.ref.pose(t))
        if k < n:
            tr = simulate(plant, TorqueTable((t,), (M1,), (M2,)), t + Ts, x0=x, t_eval=[t + Ts], t0=t)
            x = [float(v) for v in tr.x[-1]]
    return TrackingResult(np.array(ts), np.array(xs), np.array(Ms), np.array(refs))


def open_loop_reference(
    plant: Params, controller: TrackingController, x0: Sequence[float] | None = None
) -> TrackingResult:
    """For comparison: only the feed-forward torques of the controller's model, no feedback."""
    from .reference import simulate

    Ts = controller.Ts
    T = controller.manoeuvre.duration
    n = round(T / Ts)
    te = np.linspace(0.0, n * Ts, n + 1)
    tr = simulate(
        plant,
        lambda t: controller.ref.feed_forward(controller.p, t),
        n * Ts,
        x0=x0,
        t_eval=te,
        breakpoints=controller.manoeuvre.breakpoints,
    )
    refs = np.array([controller.ref.pose(float(t)) for t in te])
    return TrackingResult(te, tr.x, tr.M, refs)
