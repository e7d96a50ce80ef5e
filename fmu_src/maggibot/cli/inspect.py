"""``maggibot inspect FILE.mcap``: a log's summary; ``--salvage OUT`` recovers an unfinished one."""

from __future__ import annotations

import argparse
import sys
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
    from ..logs.writer import LogError, describe_damage, salvage, summarize

    if not args.file.is_file():
        raise UserError(f"{args.file}: no such file")
    try:
        if args.salvage is not None:
            before = summarize(args.file)
            after = salvage(args.file, args.salvage)
            source = "was complete" if before.complete and not before.is_damaged else before.status()
            print(
                f"salvaged {after.message_count} messages of {args.file} into {args.salvage} "
                f"(source {source})"
            )
            if before.damaged:
                print(f"maggibot inspect: warning: {describe_damage(before.damaged)}", file=sys.stderr)
            print(after.format())
            return 0
        summary = summarize(args.file)
        print(summary.format())
    except LogError as exc:
        raise UserError(str(exc)) from None
    return 1 if summary.is_damaged else 0
