"""The tracking controller as a scenario torque source: ``[torques] type = "controller"``.

Scenario keys (all optional)::

    [torques]
    type = "controller"
    k_x = 2.0   k_y = 25.0   k_b = 10.0   k_p = 20.0   k_i = 100.0    # see control.Gains
    [torques.manoeuvre]     # the commanded motion (Manoeuvre fields), from the world origin
    R = 2.0
    [torques.model]         # the controller's model: parameter overrides of the robot's
    m4 = 6.804
    Iz4 = 0.1848

The commanded path is the manoeuvre from the world origin (unlike ``feedforward``, which
starts it at the robot's initial pose): an initial offset is an error the controller removes.
The integrator uses the actual time between calls (the communication step).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

from ..core.control_law import ControlError, Gains, TrackingController
from ..core.params import ParameterError, Params, params_from_mapping
from ..numerics.manoeuvre import Manoeuvre
from ..numerics.tracking import reference_for
from .torque_sources import (
    Config,
    ScenarioError,
    SourceContext,
    TorqueSource,
    manoeuvre_from_config,
    register_source,
)


class ControllerSource(TorqueSource):
    """Feedback torques from :class:`maggibot.core.control_law.TrackingController`."""

    def __init__(self, controller: TrackingController) -> None:
        self.controller = controller
        self._t_prev: float | None = None

    def start(self, params: object, x0: Sequence[float], t0: float) -> None:
        self.controller.reset()
        self._t_prev = None

    def torques(self, t: float, outputs: Mapping[str, float]) -> tuple[float, float]:
        ctl = self.controller
        if self._t_prev is not None and t > self._t_prev:
            ctl.Ts = t - self._t_prev
        self._t_prev = t
        try:
            return ctl.step(
                t, outputs["xA"], outputs["yA"], outputs["beta"], outputs["alpha1_dot"], outputs["alpha2_dot"]
            )
        except ControlError as exc:
            from .run import RunError

            raise RunError(f"torque source 'controller' at t={t} s: {exc}") from None

    def commanded_path(self) -> list[tuple[float, float]]:
        ref = self.controller.ref
        return [(x, y) for x, y in zip(ref.xA[::10], ref.yA[::10], strict=True)]

    def default_stop_time(self) -> float:
        return self.controller.ref.duration

    def followed_manoeuvre(self) -> Manoeuvre | None:
        fields = self.controller.ref.info.get("manoeuvre")
        return Manoeuvre(**fields) if fields else None

    def describe(self) -> dict[str, str]:
        out = {"type": self.type_name}
        out.update(
            {
                f"gain.{f.name}": repr(getattr(self.controller.gains, f.name))
                for f in dataclasses.fields(Gains)
            }
        )
        out.update({f"model.{k}": repr(v) for k, v in self.controller.p.as_dict().items()})
        man = self.controller.ref.info.get("manoeuvre", {})
        out.update({f"manoeuvre.{k}": repr(v) for k, v in man.items()})
        return out


def gains_from_config(cfg: Config) -> Gains:
    """The controller's gains from a torque table (each >= 0; missing ones keep their defaults)."""
    defaults = Gains()
    return Gains(
        **{f.name: cfg.number(f.name, getattr(defaults, f.name), "nonneg") for f in dataclasses.fields(Gains)}
    )


def model_from_config(cfg: Config, ctx: SourceContext) -> Params:
    """The controller's model of the robot: the scenario's robot with ``[torques.model]`` applied."""
    mcfg = cfg.table("model")
    values: dict[str, float | str] = {}
    for name in list(mcfg.data):
        values[name] = mcfg.string(name) if name == "rolling_model" else mcfg.number(name)
    try:
        model_params = params_from_mapping(values, base=ctx.params)
    except ParameterError as exc:
        raise ScenarioError(f"{mcfg.prefix}: {exc}") from None
    mcfg.done()
    return model_params


def _build(cfg: Config, ctx: SourceContext) -> ControllerSource:
    gains = gains_from_config(cfg)
    man = manoeuvre_from_config(cfg.table("manoeuvre"))
    model_params = model_from_config(cfg, ctx)
    return ControllerSource(TrackingController(model_params, gains=gains, reference=reference_for(man)))


register_source(
    "controller",
    _build,
    "tracking controller: feed-forward + feedback ([torques.manoeuvre], [torques.model])",
)
