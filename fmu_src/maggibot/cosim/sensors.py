"""What a real robot's sensors would report: the ``[sensors]`` table of a scenario.

::

    [sensors]
    encoder_counts = 4096    # counts per wheel revolution: logged alpha1, alpha2 quantised (0: exact)
    rate_noise = 0.005       # [rad/s] standard deviation of white noise on alpha1_dot, alpha2_dot
    seed = 1                 # of the noise (same seed, same log)

Only the log sees the measurement: the FMU and a feedback torque source read the exact
outputs.  Without the table the log holds the exact outputs.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from .torque_sources import Config, ScenarioError

#: The outputs a sensor changes.
ANGLES = ("alpha1", "alpha2")
RATES = ("alpha1_dot", "alpha2_dot")


@dataclass(frozen=True)
class Sensors:
    """Wheel encoders (counts per revolution, 0: exact) and rate noise sigma [rad/s]."""

    encoder_counts: int = 0
    rate_noise: float = 0.0
    seed: int = 0

    @property
    def ideal(self) -> bool:
        return self.encoder_counts == 0 and self.rate_noise == 0.0

    def measurer(self, names: Sequence[str]) -> Callable[[Sequence[float]], Sequence[float]]:
        """A function from output values (in ``names`` order) to measured values (own noise stream)."""
        if self.ideal:
            return lambda values: values
        angles = [names.index(n) for n in ANGLES]
        rates = [names.index(n) for n in RATES]
        gauss = random.Random(self.seed).gauss
        q = 2.0 * math.pi / self.encoder_counts if self.encoder_counts else 0.0
        sigma = self.rate_noise

        def measure(values: Sequence[float]) -> list[float]:
            out = list(values)
            if q:
                for i in angles:
                    out[i] = math.floor(out[i] / q) * q
            if sigma:
                for i in rates:
                    out[i] += gauss(0.0, sigma)
            return out

        return measure

    def describe(self) -> dict[str, str]:
        return {
            "encoder_counts": str(self.encoder_counts),
            "rate_noise": repr(self.rate_noise),
            "seed": str(self.seed),
            "applies_to": "logged alpha1, alpha2 (quantised) and alpha1_dot, alpha2_dot (noise) only",
        }


def parse_sensors(cfg: Config) -> Sensors:
    """The ``[sensors]`` table (empty: ideal sensors)."""

    def whole(name: str) -> int:
        v = cfg.number(name, 0.0, "nonneg")
        if v != int(v):
            raise ScenarioError(f"{cfg.key(name)}={v}: must be a whole number")
        return int(v)

    out = Sensors(whole("encoder_counts"), cfg.number("rate_noise", 0.0, "nonneg"), whole("seed"))
    cfg.done()
    return out
