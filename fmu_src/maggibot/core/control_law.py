"""Tracking control: inverse-dynamics feed-forward plus a two-loop feedback.

The controller makes point A follow a :class:`~maggibot.numerics.manoeuvre.Manoeuvre` with a model of
the robot (``model``, usually not the true robot).  Three parts, every sample period ``Ts``:

1. **Feed-forward** torques ``(M1_ff, M2_ff) = inverse_v(model, vA_r, beta_dot_r, vA_dot_r,
   beta_ddot_r)``: the paper's converse problem on the commanded motion.
2. **Outer kinematic loop** (Kanayama et al. 1990) on the pose error in the robot frame
   ``e_x, e_y, e_beta``: commanded speeds ``vA_c = vA_r cos(e_beta) + k_x e_x`` and
   ``beta_dot_c = beta_dot_r + vA_r (k_y e_y + k_b sin(e_beta))``, turned into wheel-rate
   commands with :func:`maggibot.core.model.wheel_rates`.
3. **Inner dynamic loop**: PI on the wheel-rate error ``e_i = alpha_i_dot_c - alpha_i_dot``,
   mapped through the model's mass matrix, ``M = M_ff + Mass (k_p e + k_i integral(e))``, so the
   gains are accelerations [rad/s2 per rad/s] whatever the robot's size.

The inner loop is what stabilises the yaw (straight driving with the frame's centre of mass
behind the axle is yaw-unstable open loop); the integral removes the steady torque error of a
wrong model; the outer loop removes the pose drift the wheel loop cannot see.

The law is written once in :func:`control_law` with plain arithmetic and passed-in ``cos``,
``sin``: it runs on floats (one robot, inside an FMU or an fmpy loop) and on numpy
arrays (many robots at once, :mod:`maggibot.numerics.batched`).  This module imports no numpy: it is
bundled into the controller FMU.  Closed-loop runs with the reference solver are in
:mod:`maggibot.numerics.tracking`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

from . import model
from .errors import MaggibotError
from .params import Params


class ControlError(MaggibotError, ValueError):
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


#: Torque limit of each wheel [N.m] by default: six times the paper's steady torque N*f, far
#: above what tracking needs (peaks below 1 N.m), low enough that open inputs cannot wind up.
DEFAULT_TORQUE_LIMIT = 2.0

#: The robot <-> controller signal table (the same names on both FMUs), used by the controller FMU,
#: the co-simulation master and the SSP package.
#: Robot outputs the controller reads (the controller FMU's inputs), in this order.
MEASURED = ("xA", "yA", "beta", "alpha1_dot", "alpha2_dot")
#: Controller outputs the robot reads (the robot FMU's inputs) [N.m].
TORQUES = ("M1", "M2")
#: Further controller outputs: the commanded pose at t [m, m, rad] and |A - A_ref| [m].
REFERENCE_OUTPUTS = ("xA_ref", "yA_ref", "beta_ref", "e_pos")
#: Every controller output, in the controller FMU's order.
CONTROLLER_OUTPUTS = (*TORQUES, *REFERENCE_OUTPUTS)


def control_law(
    cos: Callable[[Any], Any],
    sin: Callable[[Any], Any],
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
    Works on floats and on numpy arrays alike (pass math or numpy functions).  The heading
    error e_beta = beta_r - beta enters only through cos and sin, formed from those of beta
    and beta_r (no angle wrapping needed).
    """
    xr, yr, br, vr, wr = ref
    dx, dy = xr - xA, yr - yA
    c, s = cos(beta), sin(beta)
    cr, sr = cos(br), sin(br)
    ex = c * dx + s * dy
    ey = -s * dx + c * dy
    cos_eb = cr * c + sr * s
    sin_eb = sr * c - cr * s
    v_c = vr * cos_eb + g.k_x * ex
    w_c = wr + vr * (g.k_y * ey + g.k_b * sin_eb)
    a1c, a2c = model.wheel_rates(p, v_c, w_c)
    e1, e2 = a1c - a1d, a2c - a2d
    i1 = i1 + e1 * Ts
    i2 = i2 + e2 * Ts
    u1 = g.k_p * e1 + g.k_i * i1
    u2 = g.k_p * e2 + g.k_i * i2
    (ma, mb), (_, md) = model.mass_matrix(p)
    return ff[0] + ma * u1 + mb * u2, ff[1] + mb * u1 + md * u2, i1, i2


class Reference:
    """The commanded motion as plain-float tables on an equal time grid (linear interpolation).

    Columns: t [s], xA, yA [m], beta [rad], vA [m/s], vA_dot [m/s2], beta_dot [rad/s],
    beta_ddot [rad/s2]; values hold after the end.  Build one from a manoeuvre with
    :func:`maggibot.numerics.tracking.reference_for` (needs numpy/scipy) or from stored tables (the
    controller FMU does, so its runtime is pure Python).
    """

    COLUMNS = ("t", "xA", "yA", "beta", "vA", "vA_dot", "beta_dot", "beta_ddot")

    def __init__(self, table: dict[str, list[float]], info: dict[str, Any] | None = None) -> None:
        missing = [c for c in self.COLUMNS if c not in table]
        if missing:
            raise ControlError(f"reference table: missing column(s) {', '.join(missing)}")
        self.t = [float(v) for v in table["t"]]
        n = len(self.t)
        if n < 2 or any(len(table[c]) != n for c in self.COLUMNS):
            raise ControlError("reference table: needs >= 2 rows and columns of equal length")
        self.dt = (self.t[-1] - self.t[0]) / (n - 1)
        if not self.dt > 0:
            raise ControlError("reference table: times must increase")
        self.cols = [[float(v) for v in table[c]] for c in self.COLUMNS[1:]]
        self.xA, self.yA, self.beta = self.cols[0], self.cols[1], self.cols[2]
        self.info = dict(info or {})

    @property
    def duration(self) -> float:
        """Last time of the table [s]."""
        return self.t[-1]

    def _row(self, t: float) -> list[float]:
        ts = self.t
        if t <= ts[0]:
            return [c[0] for c in self.cols]
        if t >= ts[-1]:
            return [c[-1] for c in self.cols]
        i = min(int((t - ts[0]) / self.dt), len(ts) - 2)
        u = (t - ts[i]) / self.dt
        return [c[i] + u * (c[i + 1] - c[i]) for c in self.cols]

    def pose(self, t: float) -> tuple[float, float, float]:
        """Commanded (xA [m], yA [m], beta [rad]) at t [s]."""
        r = self._row(t)
        return r[0], r[1], r[2]

    def at(self, t: float) -> tuple[float, float, float, float, float]:
        """Commanded (xA, yA, beta, vA, beta_dot) at t [s]."""
        r = self._row(t)
        return r[0], r[1], r[2], r[3], r[5]

    def feed_forward(self, p: Params, t: float) -> tuple[float, float]:
        """Inverse-dynamics torques (M1, M2) [N.m] of model ``p`` on the commanded motion at t [s]."""
        r = self._row(t)
        return model.inverse_v(p, r[3], r[5], r[4], r[6])


class TrackingController:
    """The tracking controller for one robot, in plain floats.

    ``model_params`` is the controller's idea of the robot; ``reference`` the commanded
    motion; ``Ts`` [s] the sample period; ``torque_limit`` [N.m] bounds each torque, and while
    a torque would exceed it the integrators hold (conditional integration: no wind-up).
    Below the limit the law is exactly :func:`control_law`; :mod:`maggibot.numerics.batched` and
    the compiled sweep core apply the same limit.  Call :meth:`step` once per period with the
    measured signals; it returns the torques to hold until the next call.  (Build one for a
    manoeuvre with :func:`maggibot.numerics.tracking.controller_for`.)
    """

    def __init__(
        self,
        model_params: Params,
        reference: Reference,
        gains: Gains | None = None,
        Ts: float = 0.01,
        torque_limit: float = DEFAULT_TORQUE_LIMIT,
    ) -> None:
        if not (math.isfinite(Ts) and Ts > 0):
            raise ControlError(f"sample period Ts={Ts}: must be finite and > 0")
        if isinstance(torque_limit, bool) or not (isinstance(torque_limit, int | float) and torque_limit > 0):
            raise ControlError(f"torque limit M_max={torque_limit!r} N.m: must be > 0")
        self.torque_limit = float(torque_limit)
        self.p = model_params
        self.gains = gains or Gains()
        self.Ts = Ts
        self.ref = reference
        self.i1 = 0.0
        self.i2 = 0.0

    def reset(self) -> None:
        """Clear the integrators."""
        self.i1 = self.i2 = 0.0

    def step(
        self, t: float, xA: float, yA: float, beta: float, a1d: float, a2d: float
    ) -> tuple[float, float]:
        """Torques (M1, M2) [N.m] at time t [s] from the measured pose and wheel rates."""
        if not (
            math.isfinite(t) and math.isfinite(xA) and math.isfinite(yA) and math.isfinite(beta)
            and math.isfinite(a1d) and math.isfinite(a2d)
        ):  # fmt: skip
            values = dict(zip(("t", *MEASURED), (t, xA, yA, beta, a1d, a2d), strict=True))
            bad = ", ".join(f"{k}={v}" for k, v in values.items() if not math.isfinite(v))
            raise ControlError(f"controller input not finite: {bad}")
        ref = self.ref.at(t)
        ff = self.ref.feed_forward(self.p, t)
        args = (math.cos, math.sin, self.p, self.gains, ref, ff, xA, yA, beta, a1d, a2d, self.i1, self.i2)
        M1, M2, i1, i2 = control_law(*args, self.Ts)
        L = self.torque_limit
        if abs(M1) > L or abs(M2) > L:  # saturated: hold the integrals (anti-windup)
            M1, M2, i1, i2 = control_law(*args, 0.0)
        self.i1, self.i2 = i1, i2
        return self.limit(M1, M2)

    def limit(self, M1: float, M2: float) -> tuple[float, float]:
        """The torques clipped to +-torque_limit [N.m]."""
        L = self.torque_limit
        return min(max(M1, -L), L), min(max(M2, -L), L)


def mismatched(p: Params, factor: float = 1.2) -> Params:
    """The controller's model in the standard robustness test: m4 and Iz4 scaled by ``factor``."""
    return p.replace(m4=p.m4 * factor, Iz4=p.Iz4 * factor)
