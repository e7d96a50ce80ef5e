"""``maggibot build``: write MaggiRobot.fmu (pythonfmu, Co-Simulation), the native C FMU or the controller."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..core.files import check_replaceable, output_lock


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("build", help="build MaggiRobot.fmu (FMI 2.0) into build/ or --out DIR")
    p.add_argument("--out", type=Path, default=Path("build"), metavar="DIR", help="output folder")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--native", action="store_true", help="build the native C FMU (ME + CS) instead")
    which.add_argument(
        "--controller",
        action="store_true",
        help="build MaggiController.fmu (the tracking controller, paper's manoeuvre) instead",
    )
    p.set_defaults(func=run)


def build(out: Path, native: bool = False) -> Path:
    """Build the pythonfmu FMU (or the native one) into ``out``; return the FMU's path."""
    if native:
        from ..fmus.native import build_native_fmu

        return build_native_fmu(out)
    from ..fmus import build_fmu

    return build_fmu(out)


def run(args: argparse.Namespace) -> int:
    name = "MaggiController" if args.controller else "MaggiRobotNative" if args.native else "MaggiRobot"
    target = args.out / f"{name}.fmu"
    check_replaceable(target, "FMU")
    with output_lock(target, "FMU"):
        if args.controller:
            from ..fmus.controller import build_controller_fmu

            path = build_controller_fmu(args.out)
        else:
            path = build(args.out, args.native)
    print(f"wrote {path}")
    return 0
