"""``maggibot``: a thin command line over the library.

Each command lives in its own module under :mod:`maggibot.cli` and exposes
``register(subparsers)``; the functions they call are the library's, tested directly.  Every
help shows the defaults; a bad option value is one line on stderr and exit code 2.  Command
modules import the heavy libraries (numpy, scipy, fmpy ...) only when they run, so that
``maggibot --help`` stays quick.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from .. import __version__
from ..core.errors import MaggibotError
from ..core.errors import UserError as UserError  # re-exported for command modules' users

#: Command modules, in the order ``maggibot --help`` lists them.
COMMAND_MODULES = (
    "maggibot.cli.demo",
    "maggibot.cli.paper",
    "maggibot.cli.torques",
    "maggibot.cli.build",
    "maggibot.cli.validate",
    "maggibot.cli.size",
    "maggibot.cli.sweep",
    "maggibot.cli.simulate",
    "maggibot.cli.inspect",
    "maggibot.cli.identify",
)


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Defaults in every help; options without a meaningful default (None, False) show none."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default in (None, False) or action.default == []:
            return action.help
        return super()._get_help_string(action)


class Parser(argparse.ArgumentParser):
    """argparse with the defaults shown and errors as one line: ``maggibot CMD: error: ...``."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="maggibot",
        description="The Giergiel & Zylski two-wheeled robot: derivation, FMUs, validation, logs.",
    )
    parser.add_argument("--version", action="version", version=f"maggibot {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a bad option already reported in one line
        return exc.code if isinstance(exc.code, int) else 2
    try:
        return int(args.func(args) or 0)
    except MaggibotError as exc:
        print(f"maggibot {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"maggibot {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (`maggibot torques | head`): stop quietly, as a
        # shell tool killed by SIGPIPE does; stdout goes to /dev/null so the exit's flush is quiet too
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 128 + signal.SIGPIPE


if __name__ == "__main__":
    raise SystemExit(main())
