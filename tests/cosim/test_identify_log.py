"""`maggibot simulate` with sensors into MCAP, then `maggibot identify` on the log."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from maggibot.cli import main
from maggibot.cosim.run import run_scenario
from maggibot.cosim.scenario import load_scenario, parse_scenario
from maggibot.cosim.torque_sources import ScenarioError
from maggibot.numerics import identify as idf

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "identification.toml"
TOLERANCE = {"m4": 0.04, "l2": 0.08, "Iz4": 0.06, "f1": 0.03, "f2": 0.03}


def _simulate(text: str, robot_fmu: Path, tmp_path: Path) -> tuple[Path, dict[str, float]]:
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    sc = load_scenario(path, fmu=robot_fmu)
    out = tmp_path / f"{sc.name}.mcap"
    run_scenario(sc, out, handle_signals=False, log_process=False)
    return out, {k: float(getattr(sc.params, k)) for k in TOLERANCE}


@pytest.mark.parametrize("rolling", ["paper", "smooth"])
def test_identify_recovers_the_scenario_robot_from_its_log(
    robot_fmu: Path, tmp_path: Path, rolling: str, capsys: pytest.CaptureFixture[str]
) -> None:
    text = EXAMPLE.read_text()
    if rolling == "smooth":  # another robot, another seed, the smooth rolling model
        text = text.replace('rolling_model = "paper"', 'rolling_model = "smooth"\nrolling_eps = 2.0')
        text = text.replace("m4 = 6.3\n", "m4 = 5.2\n").replace("l2 = 0.09\n", "l2 = 0.05\n")
        text = text.replace("seed = 11", "seed = 12")
    log, true = _simulate(text, robot_fmu, tmp_path)
    # the logged rates carry the sensor noise: sigma from second differences (signal negligible)
    meas = idf.read_log(log)
    assert meas.known["rolling_model"] == rolling
    d2 = np.diff(meas.alpha1_dot, 2)
    assert np.std(d2) / math.sqrt(6) == pytest.approx(0.005, rel=0.15)
    out_json, png = tmp_path / "id.json", tmp_path / "id.png"
    assert main(["identify", str(log), "--json", str(out_json), "--plot", str(png)]) == 0
    assert "rms residual" in capsys.readouterr().out
    res = json.loads(out_json.read_text())
    assert res["fit"]["samples"] == 3001 and res["fit"]["rolling_model"] == rolling
    for name, tol in TOLERANCE.items():
        est = res["params"][name]
        assert abs(est["value"] / true[name] - 1) < tol, name
        assert est["ci95"][0] < est["value"] < est["ci95"][1]
    assert set(res["base"]) == set(idf.BASE_NAMES)
    assert png.stat().st_size > 1000


def test_sensors_table_is_validated() -> None:
    data = tomllib.loads(EXAMPLE.read_text())
    for bad, message in (
        ({"encoder_counts": 10.5}, r"sensors\.encoder_counts=10\.5: must be a whole number"),
        ({"rate_noise": -1.0}, r"sensors\.rate_noise=-1\.0: must be >= 0"),
        ({"noise": 0.1}, r"unknown key\(s\) sensors\.noise"),
    ):
        data["sensors"] = bad
        with pytest.raises(ScenarioError, match=message):
            parse_scenario(data, "", EXAMPLE.parent, EXAMPLE)
    data.pop("sensors")
    data["torques"]["vA_sines"] = [[0.1]]
    with pytest.raises(
        ScenarioError, match=r"torques\.vA_sines: must be an array of \[amplitude, frequency\]"
    ):
        parse_scenario(data, "", EXAMPLE.parent, EXAMPLE)
    data["torques"]["vA_sines"] = [[0.1, 0.0]]
    with pytest.raises(ScenarioError, match=r"torques\.vA_sines\[0\]\[1\]=0\.0: must be > 0"):
        parse_scenario(data, "", EXAMPLE.parent, EXAMPLE)
