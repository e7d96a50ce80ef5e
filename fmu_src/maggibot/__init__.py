"""maggibot: the Giergiel & Zylski two-wheeled robot, derived, validated and packaged.

The physics (:mod:`maggibot.core.model`, from :mod:`maggibot.symbolic.derivation`) knows nothing of FMI,
MCAP or the command line.
"""

from importlib.metadata import PackageNotFoundError, version

from .core.errors import MaggibotError
from .core.model import STATE_NAMES, ContactForces, Dynamics
from .core.params import ParameterError, Params

try:
    __version__ = version("maggibot")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = [
    "STATE_NAMES",
    "ContactForces",
    "Dynamics",
    "MaggibotError",
    "ParameterError",
    "Params",
    "__version__",
]
