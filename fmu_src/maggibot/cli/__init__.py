"""``maggibot``: a thin command line over the library.

Each command lives in its own module under :mod:`maggibot.cli` and exposes
``register(subparsers)``; the functions they call are the library's, tested directly.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="maggibot",
        description="The Giergiel & Zylski two-wheeled robot: derivation, FMUs, validation, logs.",
    )
    parser.add_argument("--version", action="version", version=f"maggibot {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except MaggibotError as exc:
        print(f"maggibot {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"maggibot {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
