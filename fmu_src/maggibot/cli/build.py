"""``maggibot build``: write MaggiRobot.fmu (pythonfmu, Co-Simulation), with --native the C FMU,
with --controller MaggiController.fmu, with --ssp the tracking example as ``DIR/tracking.ssp``."""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path

from ..core.errors import UserError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("build", help="build MaggiRobot.fmu (FMI 2.0) into build/ or --out DIR")
    p.add_argument("--out", type=Path, default=Path("build"), help="output folder (default build)")
    p.add_argument("--native", action="store_true", help="build the native C FMU (ME + CS) instead")
    p.add_argument(
        "--controller",
        action="store_true",
        help="build MaggiController.fmu (the tracking controller, paper's manoeuvre) instead",
    )
    p.add_argument(
        "--ssp",
        action="store_true",
        help="build DIR/tracking.ssp: controller + robot FMU (native where a C compiler is) + parameters",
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
    if sum((args.controller, args.native, args.ssp)) > 1:
        raise UserError("--controller, --native and --ssp: choose one")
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
