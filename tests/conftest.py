"""Shared fixtures. Session-scoped builds go into a tmp path per xdist worker."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def robot_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A freshly built MaggiRobot.fmu (pythonfmu, FMI 2.0 Co-Simulation), once per session and worker."""
    from maggibot.fmu import build_fmu

    return build_fmu(tmp_path_factory.mktemp("robot_fmu"))


@pytest.fixture(scope="session")
def native_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A freshly built MaggiRobotNative.fmu (C, FMI 2.0 ME + CS), once per session and worker."""
    from maggibot.native import build_native_fmu

    return build_native_fmu(tmp_path_factory.mktemp("native_fmu"))


@pytest.fixture(scope="session")
def controller_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A freshly built MaggiController.fmu (pythonfmu, the paper's manoeuvre), once per session and worker."""
    from maggibot.control_fmu import build_controller_fmu

    return build_controller_fmu(tmp_path_factory.mktemp("controller_fmu"))
