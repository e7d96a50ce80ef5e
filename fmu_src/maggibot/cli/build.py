"""``maggibot build``: write MaggiRobot.fmu (pythonfmu, Co-Simulation) or, with --native, the C FMU."""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path

from ..core.errors import UserError
from ..core.files import check_replaceable, output_lock


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("build", help="build MaggiRobot.fmu (FMI 2.0) into build/ or --out DIR")
    p.add_argument("--out", type=Path, default=Path("build"), help="output folder (default build)")
    p.add_argument("--native", action="store_true", help="build the native C FMU (ME + CS) instead")
    p.add_argument(
        "--controller",
        action="store_true",
        help="build MaggiController.fmu (the tracking controller, paper's manoeuvre) instead",
    )
    p.set_defaults(func=run)


def build(out: Path, native: bool = False) -> Path:
    """Build the pythonfmu FMU (or the native one) into ``out``; return the FMU's path."""
    if native:
        try:
            native_mod = importlib.import_module("maggibot.fmus.native")
        except ImportError as exc:
            raise UserError(f"the native FMU builder is not available in this installation ({exc})") from None
        builder = getattr(native_mod, "build_native_fmu", None)
        if builder is None:
            raise UserError(
                "the native FMU builder is not available: maggibot.fmus.native has no build_native_fmu"
            )
        return Path(builder(out))
    from ..fmus import build_fmu

    return build_fmu(out)


def run(args: argparse.Namespace) -> int:
    if args.controller and args.native:
        raise UserError("--controller and --native: choose one")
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
