"""Controller FMU + robot FMU with fmpy: the path is held under the 20 % model mismatch."""

from __future__ import annotations

import math
import zipfile
from pathlib import Path

import numpy as np
import pytest

from maggibot.core import control_law as control
from maggibot.core.params import Params
from maggibot.cosim import closed_loop as cosim
from maggibot.cosim import ssp
from maggibot.numerics import tracking

P = Params()
X0 = [0.0, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0]
#: the bound (README): at most 5 mm beyond the initial 5 cm offset, within 5 mm after 6 s
E_MAX, E_SETTLED = 0.055, 0.005


def test_cosim_holds_the_path_and_logs_both_paths(
    robot_fmu: Path, controller_fmu: Path, tmp_path: Path
) -> None:
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    log = tmp_path / "tracking.mcap"
    res = cosim.cosimulate(robot_fmu, controller_fmu, P, control.mismatched(P), x0=X0, mcap=log)
    s = res.summary()
    e = np.hypot(res.x[:, 0] - res.ref[:, 0], res.x[:, 1] - res.ref[:, 1])
    assert s["e_max"] <= E_MAX and e[res.t > 6.0].max() <= E_SETTLED and s["e_final"] < 0.002
    assert max(s["M1_peak"], s["M2_peak"]) < 1.5
    # the same loop with the Python controller and the reference solver
    ref = tracking.track_reference(P, tracking.controller_for(control.mismatched(P)), x0=X0)
    assert np.abs(ref.x - res.x).max() < 1e-6
    assert np.abs(ref.M[:-1] - res.M).max() < 1e-6
    # the log: every message decodes; driven and commanded path are both there
    counts: dict[str, int] = {}
    last_path = None
    with log.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/robot/path":
                last_path = decoded
    n = len(res.t) - 1
    # a sample at every communication point, the end included, as `maggibot simulate` logs
    assert counts["/robot/pose"] == counts["/robot/torques"] == counts["/robot/state"] == n + 1
    assert counts["/robot/contact_forces"] == counts["/robot/energy"] == n + 1
    assert last_path is not None
    ids = {e.id: e for e in last_path.entities}
    assert {"driven_path", "commanded_path"} <= set(ids)
    end = ids["commanded_path"].lines[0].points[-1]
    assert (end.x, end.y) == pytest.approx(tuple(res.ref[-1, :2]), abs=0.05)


def test_ssp_runs_with_fmpy(controller_fmu: Path, tmp_path: Path) -> None:
    """The SSP package (native robot FMU where it builds) under fmpy's SSP master."""
    try:
        from maggibot.fmus.native import build_native_fmu

        robot = build_native_fmu(tmp_path / "native")
    except Exception as exc:  # no C compiler: the test cannot stand for the native FMU
        pytest.skip(f"native FMU not buildable here: {exc}")
    pkg = ssp.build_ssp(tmp_path / "tracking.ssp", robot, controller_fmu, P, control.mismatched(P), x0=X0)
    with zipfile.ZipFile(pkg) as z:
        names = set(z.namelist())
    assert {"SystemStructure.ssd", *ssp.SSV_NAMES.values(), "resources/MaggiController.fmu"} <= names
    assert ssp.validate(pkg) == []
    res = ssp.simulate(pkg)
    s = ssp.summary(res)
    t = np.asarray(res["time"])
    e = np.asarray(res["controller.e_pos"])
    # fmpy's master is Jacobi-type: the torques reach the robot one step later; still held
    assert s["e_max"] <= E_MAX and e[t > 6.0].max() <= E_SETTLED and s["e_final"] < 0.002
    assert t[-1] > 21.4  # the whole manoeuvre (21.47 s)


def test_cli_builds_the_controller_fmu(tmp_path: Path) -> None:
    from fmpy import read_model_description

    from maggibot.cli import main

    assert main(["build", "--controller", "--out", str(tmp_path)]) == 0
    md = read_model_description(str(tmp_path / "MaggiController.fmu"))
    causality = {v.name: v.causality for v in md.modelVariables}
    assert all(causality[n] == "input" for n in cosim.WIRED)
    assert all(causality[n] == "output" for n in cosim.CONTROLLER_OUTPUTS)
    assert causality["m4"] == causality["k_p"] == causality["rolling_model"] == "parameter"


@pytest.mark.parametrize(("name", "value"), [("m4", -1.0), ("k_p", -1.0), ("rolling_model", 7)])
def test_controller_fmu_refuses_bad_parameters(
    controller_fmu: Path, name: str, value: float, capsys: pytest.CaptureFixture[str]
) -> None:
    """A bad parameter is refused with a message naming it, and so is every step (no NaN torques).

    Driven through FMU2Slave and freed: an fmpy simulate_fmu with a custom logger that fails
    leaves a pythonfmu instance unfreed, and the next pythonfmu FMU's log message can then
    crash the process."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(controller_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(controller_fmu)),
        modelIdentifier=md.coSimulation.modelIdentifier,
    )
    s.instantiate(loggingOn=True)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    if name == "rolling_model":
        s.setInteger([vr[name]], [int(value)])
    else:
        s.setReal([vr[name]], [value])
    s.exitInitializationMode()
    with pytest.raises(FMICallException, match="fmi2DoStep"):
        s.doStep(0.0, 0.01)
    out = capsys.readouterr().out
    assert f"{name}=" in out and "MaggiController refused" in out, out
    assert all(math.isfinite(v) for v in s.getReal([vr["M1"], vr["M2"]]))
    s.terminate()
    s.freeInstance()


def test_examples_run(tmp_path: Path) -> None:
    """The two example scripts run as a user runs them."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[2]
    out = subprocess.run(
        [sys.executable, str(root / "examples" / "cosim_tracking.py"), "--out", str(tmp_path / "c")],
        capture_output=True, text=True, timeout=300, check=True,
    ).stdout  # fmt: skip
    assert "max position error" in out and (tmp_path / "c" / "tracking.mcap").is_file()
    out = subprocess.run(
        [sys.executable, str(root / "examples" / "build_tracking_ssp.py"), "--out", str(tmp_path / "t.ssp")],
        capture_output=True, text=True, timeout=300, check=True,
    ).stdout  # fmt: skip
    assert "fmpy SSP master: max error" in out and (tmp_path / "t.ssp").is_file()


@pytest.mark.parametrize("x0", [[0.0] * 6, [0.0, math.nan, 0.0, 0.0, 0.0, 0.0, 0.0]])
def test_a_bad_initial_state_is_named_before_any_fmu_is_opened(x0: list[float], tmp_path: Path) -> None:
    from maggibot.core.errors import MaggibotError

    missing = tmp_path / "missing.fmu"
    with pytest.raises(MaggibotError, match="x0 must be 7 finite numbers: xA, yA, beta"):
        cosim.cosimulate(missing, missing, x0=x0)
    with pytest.raises(MaggibotError, match="x0 must be 7 finite numbers"):
        ssp.build_ssp(tmp_path / "t.ssp", missing, missing, x0=x0)
