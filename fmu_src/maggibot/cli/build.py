"""``maggibot build``: write MaggiRobot.fmu (pythonfmu, Co-Simulation), with --native the C FMU,
with --controller MaggiController.fmu, with --ssp the tracking example as ``DIR/tracking.ssp``."""

from __future__ import annotations

import argparse
from pathlib import Path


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
    which.add_argument(
        "--ssp",
        action="store_true",
        help="build DIR/tracking.ssp: controller + robot FMU (native where a C compiler is) + parameters",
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
    if args.ssp:
        from ..cosim.ssp import build_tracking_ssp

        path, robot = build_tracking_ssp(args.out)
        print(f"wrote {path} (robot: {robot})")
        return 0
    if args.controller:
        from ..fmus.controller import build_controller_fmu

        path = build_controller_fmu(args.out)
    else:
        path = build(args.out, args.native)
    print(f"wrote {path}")
    if not args.native:
        from ..fmus.bundle import c_host_environment

        env = c_host_environment()
        if env is None:
            print("C hosts: this Python has no shared libpython; use the native FMU (--native) there")
        else:
            print(f"C hosts (OMSimulator, fmusim, libcosim) need, for this machine's Python:\n  {env}")
    return 0
