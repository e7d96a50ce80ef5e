"""The README's two commands are what CI and users run: keep them true."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text.split("## The two commands", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```sh\n(.+?)\n```", section)


def test_readme_has_the_two_commands() -> None:
    main_cmd, test_cmd = _commands()
    assert main_cmd.endswith("maggibot demo")
    assert "pip install -e '.[dev]'" in test_cmd and test_cmd.endswith("python -m pytest -n 2")


def test_ci_runs_the_readme_test_command() -> None:
    ci = (ROOT / ".ci" / "run").read_text()
    _, test_cmd = _commands()
    # the venv part is CI's own (build/ci-venv); every other step must appear verbatim
    for step in test_cmd.split(" && ")[2:]:
        step = step.replace("pip install", "python -m pip install -q")
        assert step in ci, step


def test_examples_named_in_readme_exist() -> None:
    text = (ROOT / "README.md").read_text()
    for name in set(re.findall(r"examples/[\w./-]+\.(?:toml|py|json|csv)", text)):
        assert (ROOT / name).exists(), name
