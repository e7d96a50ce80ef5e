"""Shared fixtures. Session-scoped builds go into a tmp path per xdist worker."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def robot_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A freshly built MaggiRobot.fmu (pythonfmu, FMI 2.0 Co-Simulation), once per session and worker."""
    from maggibot.fmus import build_fmu

    return build_fmu(tmp_path_factory.mktemp("robot_fmu"))


@pytest.fixture(scope="session")
def native_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A freshly built MaggiRobotNative.fmu (C, FMI 2.0 ME + CS), once per session and worker."""
    from maggibot.fmus.native import build_native_fmu

    return build_native_fmu(tmp_path_factory.mktemp("native_fmu"))


@pytest.fixture(scope="session")
def controller_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A freshly built MaggiController.fmu (pythonfmu, the paper's manoeuvre), once per session and worker."""
    from maggibot.fmus.controller import build_controller_fmu

    return build_controller_fmu(tmp_path_factory.mktemp("controller_fmu"))


#: Fixtures that build an FMU: a test that uses one is marked ``fmu``.
_FMU_FIXTURES = frozenset({"robot_fmu", "native_fmu", "controller_fmu"})
#: Test folders whose every test builds or drives an FMU.
_FMU_FOLDERS = frozenset({"fmus", "cosim", "logs"})


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark the FMU-building tests, so that ``pytest -m "not fmu"`` runs the fast rest."""
    for item in items:
        folder = Path(str(item.fspath)).parent.name
        if folder in _FMU_FOLDERS or _FMU_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.fmu)
