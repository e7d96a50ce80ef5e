"""Closed-loop runs of the tracking controller with the reference solver (numpy/scipy side).

:mod:`maggibot.core.control_law` holds the controller itself (pure floats, bundled into the controller
FMU); this module builds its reference from a :class:`~maggibot.numerics.manoeuvre.Manoeuvre` and runs
it against the reference solver, for the tests and for reports.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from ..core.control_law import ControlError, Gains, Reference, TrackingController
from ..core.params import Params
from .manoeuvre import Manoeuvre

#: Time step of the reference tables [s] (the controller's period should be a multiple).
REFERENCE_DT = 0.005


def reference_for(man: Manoeuvre | None = None, dt: float = REFERENCE_DT) -> Reference:
    """The commanded motion of ``man`` (default: the paper's) as a :class:`Reference`.

    The pose is integrated at rtol 1e-12 by :meth:`Manoeuvre.sample`; the table ends at the
    manoeuvre's duration exactly.
    """
    man = man or Manoeuvre()
    if not (math.isfinite(dt) and dt > 0):
        raise ControlError(f"reference dt={dt}: must be finite and > 0")
    n = max(1, math.ceil(man.duration / dt - 1e-9))
    t = np.linspace(0.0, man.duration, n + 1)
    s = man.sample(Params(), t=t)  # the pose does not depend on the robot's parameters
    table = {c: [float(v) for v in s[c]] for c in Reference.COLUMNS}
    return Reference(table, {"manoeuvre": asdict(man)})


def controller_for(
    model_params: Params, man: Manoeuvre | None = None, gains: Gains | None = None, Ts: float = 0.01
) -> TrackingController:
    """A tracking controller with model ``model_params`` for manoeuvre ``man``."""
    return TrackingController(model_params, reference_for(man), gains, Ts)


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
        return tracking_summary(self.x, self.M, self.ref)


def tracking_summary(x: np.ndarray, M: np.ndarray, ref: np.ndarray) -> dict[str, float]:
    """Figures of a closed-loop run from states x (n+1, 7), held torques M (n, 2) and the
    commanded xA, yA (ref (n+1, >=2)): max, RMS and final position error [m], torque peaks [N.m]."""
    e = np.hypot(x[:, 0] - ref[:, 0], x[:, 1] - ref[:, 1])
    return {
        "e_max": float(e.max()),
        "e_rms": float(np.sqrt(np.mean(e**2))),
        "e_final": float(e[-1]),
        "M1_peak": float(np.abs(M[:, 0]).max()),
        "M2_peak": float(np.abs(M[:, 1]).max()),
    }


def track_reference(
    plant: Params,
    controller: TrackingController,
    x0: Sequence[float] | None = None,
    t_end: float | None = None,
) -> TrackingResult:
    """Closed loop with the reference solver: the controller sampled every ``Ts`` with its
    torques zero-order held, the robot integrated by :func:`maggibot.numerics.reference.simulate`
    (DOP853, rtol=atol=1e-12) over each period."""
    from .reference import TorqueTable, simulate

    Ts = controller.Ts
    T = controller.ref.duration if t_end is None else t_end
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
    n = round(controller.ref.duration / Ts)
    te = np.linspace(0.0, n * Ts, n + 1)
    tr = simulate(plant, lambda t: controller.ref.feed_forward(controller.p, t), n * Ts, x0=x0, t_eval=te)
    refs = np.array([controller.ref.pose(float(t)) for t in te])
    return TrackingResult(te, tr.x, tr.M, refs)
