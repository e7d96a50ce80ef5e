"""``maggibot inspect FILE.mcap``: a log's summary; ``--salvage OUT`` recovers an unfinished one."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..core.errors import UserError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "inspect", help="summary of an MCAP log (topics, counts, duration, metadata); --salvage"
    )
    p.add_argument("file", type=Path, help="the .mcap file")
    p.add_argument(
        "--salvage",
        type=Path,
        default=None,
        metavar="OUT",
        help="copy every complete chunk of an unfinished file into a valid file OUT",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..logs.writer import LogError, salvage, summarize

    if not args.file.is_file():
        raise UserError(f"{args.file}: no such file")
    try:
        if args.salvage is not None:
            before = summarize(args.file)
            after = salvage(args.file, args.salvage)
            print(
                f"salvaged {after.message_count} messages of {args.file} into {args.salvage}"
                f" (source {'was complete' if before.complete else 'unfinished: ' + before.problem})"
            )
            print(after.format())
            return 0
        print(summarize(args.file).format())
    except LogError as exc:
        raise UserError(str(exc)) from None
    return 0
