"""The one error base of maggibot.

Every error the library raises for something the user can fix derives from
:class:`MaggibotError`; the command line catches that base and prints the message as one line
(exit code 2).  Standard library only: the FMUs bundle this module.
"""

from __future__ import annotations


class MaggibotError(Exception):
    """Anything the user can fix; the message names the problem."""


class UserError(MaggibotError):
    """An error in what the user asked for on the command line."""
