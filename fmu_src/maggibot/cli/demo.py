"""``maggibot demo``: the whole product on the paper's manoeuvre, end to end, into build/.

Every stage is a function ``(out: Path) -> None`` here, listed in STAGES in the order the demo
runs them; each calls the library and prints what it wrote.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

from ..core.errors import UserError


def stage_paper(out: Path) -> None:
    """The converse problem on the paper's manoeuvre: figures, CSV, key numbers."""
    from .options import add_manoeuvre_options, add_model_options
    from .paper import ROLLING, run_paper

    parser = argparse.ArgumentParser()
    add_model_options(parser, default_rolling=ROLLING)
    add_manoeuvre_options(parser)
    for path in run_paper(out / "paper", parser.parse_args([])):  # the options' defaults
        print(f"   wrote {path}")


def _print_report(path: Path) -> None:
    from ..fmus.validation import validate

    report = validate(path, "cs", n_random=2)
    print("\n".join("   " + line for line in report.table().splitlines()))
    if not report.ok:
        raise UserError(f"{path.name} failed its validation (see the table above)")


def stage_fmu(out: Path) -> None:
    """Build MaggiRobot.fmu into ``out``, validate it, print the error table."""
    from ..fmus import build_fmu

    path = build_fmu(out)
    print(f"   wrote {path}")
    _print_report(path)


def stage_mcap(out: Path) -> None:
    """The paper's manoeuvre through the FMU into ``out/paper.mcap``."""
    from ..cosim.run import run_scenario
    from ..cosim.scenario import load_scenario
    from ..logs.writer import summarize

    res = run_scenario(load_scenario(None), out / "paper.mcap", build_dir=out)
    s = summarize(out / "paper.mcap")
    print(f"   wrote {res.path}: {s.message_count} messages on {len(s.topics)} topics, {res.wall_time:.2f} s")
    print("   open it in Foxglove and import the layout examples/foxglove_layout.json")


def stage_native(out: Path) -> None:
    """Build MaggiRobotNative.fmu when a C compiler is present, validate CS and ME."""
    from ..fmus.native import build_native_fmu, c_compiler
    from ..fmus.validation import manoeuvre_zoh, me_manoeuvre_error

    if c_compiler() is None:
        print("   no C compiler found (install gcc or set CC): skipping the native FMU")
        return
    path = build_native_fmu(out)
    print(f"   wrote {path}")
    zoh = manoeuvre_zoh(0.01)
    try:
        _print_report(path)
    finally:
        for rtol in (1e-10, 1e-12):
            err = me_manoeuvre_error(path, rtol, zoh=zoh)
            print(
                f"   Model Exchange, fmpy CVode rtol={rtol:g}: max position error {err:.3g} m "
                "over the manoeuvre"
            )


#: The demo's small sweep: 200 robots, m4 and l2 varied, a 20 % wrong controller model.
DEMO_SWEEP = {
    "seed": 1,
    "runs": 200,
    "chunk": 200,
    "x0": {"yA": 0.05},
    "controller": {"mismatch": 1.2},
    "vary": {
        "m4": {"dist": "uniform", "low": 5.0, "high": 6.5},
        "l2": {"dist": "uniform", "low": 0.0, "high": 0.1},
    },
}


def stage_control(out: Path) -> None:
    """Motor sizing, controller + robot FMU co-simulation (MCAP), a small sweep."""
    from ..core import control_law as control
    from ..core.params import Params
    from ..cosim import closed_loop, sweep
    from ..fmus import build_fmu
    from ..fmus.controller import build_controller_fmu
    from ..numerics import sizing
    from ..numerics.manoeuvre import Manoeuvre

    p = Params()
    res = sizing.size(p, Manoeuvre())
    print(sizing.format_table(res))
    sizing.write_json(out / "size" / "size.json", res)
    sizing.write_plot(out / "size" / "torque_speed.png", res)
    print(f"   wrote {out / 'size' / 'size.json'}, {out / 'size' / 'torque_speed.png'}")
    folder = out / "control"
    robot, ctl = build_fmu(folder), build_controller_fmu(folder)
    log = folder / "tracking.mcap"
    r = closed_loop.cosimulate(robot, ctl, p, control.mismatched(p), x0=[0, 0.05, 0, 0, 0, 0, 0], mcap=log)
    s = r.summary()
    print(
        f"   controller model m4, Iz4 x 1.2, 5 cm offset: max error {s['e_max'] * 1e3:.2f} mm, "
        f"RMS {s['e_rms'] * 1e3:.2f} mm, final {s['e_final'] * 1e3:.3f} mm, "
        f"torque peaks {s['M1_peak']:.3f} / {s['M2_peak']:.3f} N.m"
    )
    print(f"   wrote {log}")
    rows = sweep.run_sweep(sweep.Spec.from_mapping(DEMO_SWEEP), "batched", workers=0, progress=False)
    sweep.write_table(folder / "sweep.csv", rows)
    worst = max(rows, key=lambda row: row["e_final"])
    print(f"   sweep of {len(rows)} robots (batched): worst final error {worst['e_final'] * 1e3:.3f} mm")
    print(f"   wrote {folder / 'sweep.csv'}")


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
    p.add_argument("--out", type=Path, default=Path("build"), metavar="DIR", help="output folder")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    for k, (title, stage) in enumerate(STAGES, 1):
        print(f"== {k}. {title}")
        stage(args.out)
    print("== demo finished")
    return 0
