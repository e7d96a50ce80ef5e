"""The command line: defaults in every help, choices, old flags as aliases, one-line errors."""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest

from maggibot.cli import COMMAND_MODULES, build_parser, main

ROOT = Path(__file__).resolve().parents[2]
COMMANDS = [m.rsplit(".", 1)[1] for m in COMMAND_MODULES]


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


@pytest.mark.parametrize("command", COMMANDS)
def test_every_help_shows_the_defaults(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([command, "--help"]) == 0
    text = capsys.readouterr().out
    sub = _subparsers(build_parser())[command]
    for action in sub._actions:
        if action.option_strings and action.default not in (None, False, [], argparse.SUPPRESS):
            assert f"(default: {action.default})" in " ".join(text.split()), (command, action.dest)


def _parse(*argv: str) -> argparse.Namespace:
    return build_parser().parse_args(list(argv))


def test_old_flags_are_aliases_of_the_new_names() -> None:
    new = _parse("torques", "--speed", "0.4", "--radius", "1.5")
    old = _parse("torques", "--v", "0.4", "--R", "1.5")
    assert (new.speed, new.radius) == (old.speed, old.radius) == (0.4, 1.5)
    assert _parse("validate", "x.fmu", "--step", "0.02").dt == _parse("validate", "x.fmu", "--dt", "0.02").dt
    assert _parse("sweep", "s.toml", "--no-progress").quiet and _parse("sweep", "s.toml", "--quiet").quiet
    assert not _parse("sweep", "s.toml").quiet


def test_validate_lists_every_runner() -> None:
    from maggibot.cli.validate import INTERFACES
    from maggibot.fmus.validation import RUNNERS

    assert tuple(RUNNERS) == INTERFACES
    action = next(a for a in _subparsers(build_parser())["validate"]._actions if a.dest == "interface")
    assert tuple(action.choices) == INTERFACES  # type: ignore[arg-type]


def test_help_defaults_are_the_manoeuvres() -> None:
    from maggibot.cli.options import MANOEUVRE_DEFAULTS
    from maggibot.numerics.manoeuvre import Manoeuvre

    d = dataclasses.asdict(Manoeuvre())
    assert {k: d[k] for k in MANOEUVRE_DEFAULTS} == MANOEUVRE_DEFAULTS


BAD = [
    ["torques", "--dt", "0"],
    ["paper", "--dt", "0"],
    ["size", "--dt", "-1"],
    ["torques", "--dt", "nan"],
    ["torques", "--dt", "inf"],
    ["paper", "--dt", "inf"],
    ["torques", "--dt", "1e-300"],
    ["torques", "--dt", "abc"],
    ["torques", "--param", "l2=1e200"],
    ["torques", "--param", "nosuch=1"],
    ["torques", "--param", "m4=abc"],
    ["torques", "--param", "m4"],
    ["torques", "--param", "m4=inf"],
    ["torques", "--param", "rolling_model=fast"],
    ["torques", "--rolling", "fast"],
    ["torques", "--speed", "0"],
    ["torques", "--v", "-1"],
    ["torques", "--R", "nan"],
    ["torques", "--turn-deg", "-5"],
    ["torques", "--turn-deg", "1e300"],
    ["torques", "--direction", "up"],
    ["validate", "x.fmu", "--interface", "xyz"],
    ["validate", "x.fmu", "--step", "0"],
    ["validate", "x.fmu", "--random", "-1"],
    ["sweep", "s.toml", "--workers", "-1"],
    ["sweep", "s.toml", "--check", "x"],
    ["sweep", "s.toml", "--check", "2"],  # without --fast: refused before any run
    ["torques", "--param", "N1=1e308", "--param", "f1=1e308"],
    ["simulate", "--flush-every", "0"],
    ["build", "--native", "--controller"],
]


@pytest.mark.parametrize("argv", BAD, ids=[" ".join(a) for a in BAD])
def test_bad_option_value_is_one_line_and_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith(f"maggibot {argv[0]}: error: ") and "Traceback" not in err


def test_bad_value_from_the_shell_prints_no_traceback() -> None:
    run = subprocess.run(
        [sys.executable, "-m", "maggibot", "torques", "--dt", "inf"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 2
    assert run.stderr.count("\n") == 1 and "--dt" in run.stderr and run.stdout == ""


def test_help_imports_no_numerics() -> None:
    code = (
        "import sys\n"
        "from maggibot.cli import main\n"
        "main(['--help']); [main([c, '--help']) for c in sys.argv[1:]]\n"
        "heavy = [m for m in ('numpy', 'scipy', 'sympy', 'matplotlib', 'fmpy', 'mcap') if m in sys.modules]\n"
        "print('HEAVY', heavy, file=sys.stderr)\n"
    )
    run = subprocess.run([sys.executable, "-c", code, *COMMANDS], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert "HEAVY []" in run.stderr


def test_demo_stages_live_in_the_demo_module() -> None:
    import importlib

    from maggibot.cli import demo

    assert all(stage.__module__ == demo.__name__ for _, stage in demo.STAGES)
    for name in COMMAND_MODULES:
        if name != demo.__name__:
            assert not [a for a in vars(importlib.import_module(name)) if a.startswith("stage_")], name


def test_size_takes_the_manoeuvre_a_scenario_follows() -> None:
    from maggibot.cli.size import from_scenario
    from maggibot.core.errors import UserError
    from maggibot.core.params import Params
    from maggibot.numerics.manoeuvre import Manoeuvre

    p, man = from_scenario(ROOT / "examples" / "paper.toml")
    assert man == Manoeuvre() and p == Params()
    _, man = from_scenario(ROOT / "examples" / "controller.toml")
    assert isinstance(man, Manoeuvre)
    with pytest.raises(UserError, match="follows no manoeuvre"):
        from_scenario(ROOT / "examples" / "constant_torque.toml")


def test_sweep_design_choices_are_the_library_s() -> None:
    """cli/sweep.py writes the design names out (no numerics at --help); they must not drift."""
    from maggibot.cli import sweep as cli_sweep
    from maggibot.cosim import sweep

    assert cli_sweep.DESIGNS == sweep.DESIGNS


def test_demo_paper_stage_reproduces_the_paper_with_its_rolling_model(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The demo's first stage is `maggibot paper`: the paper's constant N*f, its key numbers."""
    from maggibot.cli.demo import stage_paper

    stage_paper(tmp_path)
    out = capsys.readouterr().out
    assert "rolling model 'paper'" in out, out
    assert "braking minimum torque                       0.188051  N.m" in out, out
