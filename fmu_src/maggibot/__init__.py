"""maggibot: the Giergiel & Zylski two-wheeled robot, derived, validated and packaged.

The physics (:mod:`maggibot.model`, from :mod:`maggibot.derivation`) knows nothing of FMI,
MCAP or the command line.
"""

from .model import STATE_NAMES, ContactForces, Dynamics
from .params import ParameterError, Params

__version__ = "0.1.0"

__all__ = ["STATE_NAMES", "ContactForces", "Dynamics", "ParameterError", "Params", "__version__"]
