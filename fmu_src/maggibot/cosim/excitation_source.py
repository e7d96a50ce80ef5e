"""An exciting motion for identification as a torque source: ``[torques] type = "excitation"``.

The tracking controller follows speed and yaw rate given as sums of sines
(:class:`maggibot.numerics.excitation.Excitation`)::

    [torques]
    type = "excitation"
    duration = 30.0                               # [s]
    vA_mean = 0.6                                 # [m/s]
    vA_sines = [[0.2, 0.11], [0.1, 0.37]]         # [amplitude m/s, frequency Hz]
    beta_dot_sines = [[0.8, 0.13], [0.5, 0.41]]   # [amplitude rad/s, frequency Hz]
    # k_x, k_y, k_b, k_p, k_i and [torques.model] as for type = "controller"

The commanded path starts at the world origin heading along X at speed ``vA_mean``; set the
scenario's initial wheel rates to ``vA_mean / r`` to start on it.
"""

from __future__ import annotations

from typing import Any

from ..core.control_law import ControlError, TrackingController
from ..numerics.excitation import BETA_DOT_SINES, VA_SINES, Excitation, sines
from .controller_source import ControllerSource, gains_from_config, model_from_config
from .torque_sources import Config, ScenarioError, SourceContext, check_number, register_source


def _pairs(
    cfg: Config, name: str, default: tuple[tuple[float, float], ...]
) -> tuple[tuple[float, float], ...]:
    raw: Any = cfg.raw(name, None)
    if raw is None:
        return default
    if not isinstance(raw, list) or not all(isinstance(p, list) and len(p) == 2 for p in raw):
        raise ScenarioError(f"{cfg.key(name)}: must be an array of [amplitude, frequency] pairs")
    for i, (a, f) in enumerate(raw):
        check_number(f"{cfg.key(name)}[{i}][0]", a)
        check_number(f"{cfg.key(name)}[{i}][1]", f, "positive")
    return sines(raw)


class ExcitationSource(ControllerSource):
    """The tracking controller on an :class:`Excitation`."""

    def describe(self) -> dict[str, str]:
        out = super().describe()
        out.update({f"excitation.{k}": v for k, v in self.controller.ref.info.get("excitation", {}).items()})
        return out


def _build(cfg: Config, ctx: SourceContext) -> ExcitationSource:
    d = Excitation()
    gains = gains_from_config(cfg)
    try:
        ex = Excitation(
            cfg.number("duration", d.duration, "positive"),
            cfg.number("vA_mean", d.vA_mean),
            _pairs(cfg, "vA_sines", VA_SINES),
            _pairs(cfg, "beta_dot_sines", BETA_DOT_SINES),
        )
    except ControlError as exc:
        raise ScenarioError(f"{cfg.prefix}: {exc}") from None
    model_params = model_from_config(cfg, ctx)
    return ExcitationSource(TrackingController(model_params, ex.reference(), gains))


register_source(
    "excitation", _build, "identification: controller tracking sums of sines in speed and yaw rate"
)
