"""``maggibot demo``: the whole product on the paper's manoeuvre, end to end, into build/.

Each stage is a function ``(out: Path) -> None`` in STAGES; later features add theirs.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

from ..fmus.native import demo_stage as stage_native
from .paper import run_paper
from .simulate import stage_mcap
from .sweep import stage_control
from .validate import stage_fmu


def stage_paper(out: Path) -> None:
    """The converse problem on the paper's manoeuvre: figures, CSV, key numbers."""
    defaults = argparse.Namespace(
        param=[], rolling=None, v=0.3, R=2.0, turn_deg=90.0, direction="left", dt=0.01
    )
    for path in run_paper(out / "paper", defaults):
        print(f"   wrote {path}")


#: (title, stage) in the order the demo runs them.
STAGES: list[tuple[str, Callable[[Path], None]]] = [
    ("The paper's manoeuvre: converse problem (torques from the desired motion)", stage_paper),
    ("MaggiRobot.fmu: build, validate against the reference solver (fmpy)", stage_fmu),
    ("The paper's manoeuvre through MaggiRobot.fmu, logged to MCAP for Foxglove", stage_mcap),
    ("MaggiRobotNative.fmu (C, ME + CS): build when a C compiler is present, validate", stage_native),
    ("Control: motor sizing, controller FMU + robot FMU under a 20 % wrong model, a sweep", stage_control),
]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("demo", help="run the paper's manoeuvre end to end into build/")
    p.add_argument("--out", type=Path, default=Path("build"), help="output folder (default build)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    for k, (title, stage) in enumerate(STAGES, 1):
        print(f"== {k}. {title}")
        stage(args.out)
    print("== demo finished")
    return 0
