"""``maggibot size``: figures equal those recomputed from the inverse dynamics, JSON parses."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from maggibot.cli import main
from maggibot.core import model
from maggibot.core.params import Params
from maggibot.numerics import inverse as converse
from maggibot.numerics import sizing
from maggibot.numerics.manoeuvre import Manoeuvre


def _direct(p: Params, man: Manoeuvre, dt: float) -> dict[str, dict[str, float]]:
    n = int(np.ceil(man.duration / dt - 1e-9))
    t = np.linspace(0.0, man.duration, n + 1)
    d = converse.solve(p, man, t=t)
    T = man.duration
    out = {}
    for k in (1, 2):
        M, ad = d[f"M{k}"], d[f"alpha{k}_dot"]
        R = np.array(
            [
                model.rolling_torques(p, a, b)[k - 1]
                for a, b in zip(d["alpha1_dot"], d["alpha2_dot"], strict=True)
            ]
        )
        P = M * ad
        out[f"wheel{k}"] = {
            "M_peak": np.max(np.abs(M)),
            "M_rms": np.sqrt(np.trapezoid(M**2, t) / T),
            "speed_peak": np.max(np.abs(ad)),
            "P_peak": P.max(),
            "P_min": P.min(),
            "P_mean": np.trapezoid(P, t) / T,
            "energy": np.trapezoid(P, t),
            "rolling_loss": np.trapezoid(R * ad, t),
        }
    return out


@pytest.mark.parametrize("rolling", ["paper", "smooth"])
def test_cli_json_equals_inverse_dynamics(
    tmp_path: Path, rolling: str, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "size.json"
    png = tmp_path / "ts.png"
    argv = ["size", "--json", str(out), "--plot", str(png), "--rolling", rolling, "--param", "m4=6.5"]
    argv += ["--R", "1.5", "--direction", "right", "--dt", "0.02"]
    assert main(argv) == 0
    table = capsys.readouterr().out
    assert "M_peak" in table and "rolling_loss" in table
    data = json.loads(out.read_text())
    p = Params(m4=6.5, rolling_model=rolling)
    want = _direct(p, Manoeuvre(R=1.5, direction="right"), 0.02)
    for wheel in ("wheel1", "wheel2"):
        assert set(data[wheel]) == set(sizing.FIGURES)
        for name, value in want[wheel].items():
            assert data[wheel][name] == pytest.approx(float(value), rel=1e-12, abs=1e-12), (wheel, name)
    assert data["units"]["M_peak"] == "N.m" and data["units"]["energy"] == "J"
    assert data["params"]["m4"] == 6.5 and data["manoeuvre"]["R"] == 1.5
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # right turn: the left wheel (2) is the outer, faster one
    assert data["wheel2"]["speed_peak"] > data["wheel1"]["speed_peak"]


def test_energy_balance() -> None:
    """At rest at both ends the drives' net energy equals the rolling losses."""
    res = sizing.size(Params(), Manoeuvre(), dt=0.005)
    drive = res["wheel1"]["energy"] + res["wheel2"]["energy"]
    loss = res["wheel1"]["rolling_loss"] + res["wheel2"]["rolling_loss"]
    assert drive == pytest.approx(loss, rel=1e-5)


def test_bad_dt_is_a_user_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["size", "--dt", "-1"]) == 2
    assert "--dt" in capsys.readouterr().err


def test_scenario_gives_robot_and_manoeuvre(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sc = tmp_path / "sc.toml"
    sc.write_text(
        '[parameters]\nm4 = 6.0\n[torques]\ntype = "feedforward"\n'
        "[torques.manoeuvre]\nR = 1.5\nturn_deg = 60.0\n"
    )
    out = tmp_path / "s.json"
    assert main(["size", "--scenario", str(sc), "--json", str(out), "--plot", str(tmp_path / "p.png")]) == 0
    want = sizing.size(Params(m4=6.0), Manoeuvre(R=1.5, turn_deg=60.0))
    got = json.loads(out.read_text())
    assert got["wheel1"]["M_rms"] == pytest.approx(want["wheel1"]["M_rms"], rel=1e-12)
    bad = tmp_path / "const.toml"
    bad.write_text('[simulation]\nstop_time = 1.0\n[torques]\ntype = "constant"\nM1 = 0.1\nM2 = 0.1\n')
    capsys.readouterr()
    assert main(["size", "--scenario", str(bad)]) == 2
    assert "follows no manoeuvre" in capsys.readouterr().err


def test_json_reports_the_friction_each_wheel_needs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """wheel1.mu_req_peak, wheel2.mu_req_peak = the peaks of the torques CSV's mu_req columns."""
    out = tmp_path / "size.json"
    argv = ["size", "--json", str(out), "--plot", str(tmp_path / "ts.png"), "--param", "mu=0.03"]
    argv += ["--dt", "0.01", "--direction", "right"]
    assert main(argv) == 0
    table = capsys.readouterr().out
    data = json.loads(out.read_text())
    man = Manoeuvre(direction="right")
    t = np.linspace(0.0, man.duration, int(np.ceil(man.duration / 0.01 - 1e-9)) + 1)  # size's grid
    d = converse.solve(Params(mu=0.03), man, t=t)
    for k in (1, 2):
        mu = d[f"mu_req{k}"]
        w = data[f"wheel{k}"]
        assert w["mu_req_peak"] == pytest.approx(float(mu.max()), rel=1e-12)
        assert w["mu_req_peak_t"] == pytest.approx(float(d["t"][np.argmax(mu)]), abs=1e-12)
    assert data["mu_needed"] == max(data["wheel1"]["mu_req_peak"], data["wheel2"]["mu_req_peak"])
    assert data["units"]["mu_req_peak"] == "1" and data["mu"] == 0.03
    # the paper's robot needs about 0.039 (start-up and braking): a 0.03 floor is too slippery
    assert 0.03 < data["mu_needed"] < 0.05 and "SLIPS" in table


@pytest.mark.parametrize("dt", [0.0, -0.01, float("inf"), float("nan")])
def test_a_bad_sampling_interval_is_named(dt: float) -> None:
    from maggibot.core.errors import MaggibotError

    with pytest.raises(MaggibotError, match=r"dt=.*sampling interval must be finite and > 0"):
        sizing.size(Params(), Manoeuvre(), dt)
