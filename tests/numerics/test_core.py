"""Parameters, reference solver, manoeuvre, converse problem and their CLI."""

from __future__ import annotations

import csv
import itertools
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from maggibot.cli import main
from maggibot.core import model
from maggibot.core.params import PAPER, ParameterError
from maggibot.numerics import reference
from maggibot.numerics.manoeuvre import Manoeuvre, ManoeuvreError
from maggibot.paper import key_numbers

P = PAPER  # the paper's robot, constant N*f rolling, explicitly
MAN = Manoeuvre()


@pytest.mark.parametrize(
    ("name", "value", "rule"),
    [
        ("m1", 0.0, "> 0"),
        ("m4", -1.0, "> 0"),
        ("r", 0.0, "> 0"),
        ("l1", -0.1, "> 0"),
        ("Iz1", -1e-3, ">= 0"),
        ("Ix2", -1e-3, ">= 0"),
        ("Iz4", -0.1, ">= 0"),
        ("N1", 0.0, "> 0"),
        ("mu", -0.1, ">= 0"),
        ("f2", -0.01, ">= 0"),
        ("rolling_eps", 0.0, "> 0"),
        ("l2", math.nan, "finite"),
        ("m2", math.inf, "finite"),
    ],
)
def test_non_physical_parameter_is_named(name: str, value: float, rule: str) -> None:
    with pytest.raises(ParameterError) as exc:
        P.replace(**{name: value})
    assert name in str(exc.value) and rule in str(exc.value)


def test_bad_rolling_model_and_mass_matrix() -> None:
    with pytest.raises(ParameterError, match="rolling_model"):
        P.replace(rolling_model="viscous")
    with pytest.raises(ParameterError, match="positive definite"):
        P.replace(m1=1e-320, m2=1e-320, m4=1e-320, Iz1=0, Iz2=0, Ix1=0, Ix2=0, Iz4=0)


def test_round_trip_inverse_then_forward_recovers_the_manoeuvre() -> None:
    """Feed the inverse-dynamics torques to the reference: the commanded path comes back."""
    for rolling in ("paper", "smooth"):
        p = P.replace(rolling_model=rolling)
        s = MAN.sample(p, dt=0.05)
        tr = reference.simulate(
            p, MAN.torque_function(p), MAN.duration, t_eval=s["t"], breakpoints=MAN.breakpoints
        )
        err = np.max(np.hypot(tr["xA"] - s["xA"], tr["yA"] - s["yA"]))
        assert err < 1e-9, (rolling, err)
        assert np.max(np.abs(tr["beta"] - s["beta"])) < 1e-9
        assert np.max(np.abs(tr["alpha1_dot"] - s["alpha1_dot"])) < 1e-8


def test_work_energy_balance_along_the_manoeuvre() -> None:
    """Motor work minus rolling loss equals the change of kinetic energy, at every phase end."""
    f = MAN.torque_function(P)

    def net_power(t: float) -> float:
        v, _vd, w, _wd = MAN.profile(t)
        a1, a2 = model.wheel_rates(P, v, w)
        M1, M2 = f(t)
        return model.input_power(M1, M2, a1, a2) - model.rolling_loss_power(P, a1, a2)

    def energy(t: float) -> float:
        v, _, w, _ = MAN.profile(t)
        return model.kinetic_energy(P, *model.wheel_rates(P, v, w))

    edges = [0.0, *MAN.breakpoints, MAN.duration]
    work = 0.0
    for a, b in itertools.pairwise(edges):
        work += quad(net_power, a, b, epsabs=1e-14, epsrel=1e-13, limit=200)[0]
        assert abs(work - (energy(b) - energy(0.0))) < 1e-11
    assert energy(MAN.duration) == pytest.approx(0.0, abs=1e-20)


def test_work_energy_balance_forward_with_random_torques() -> None:
    """Forward dynamics (asymmetric robot, smooth rolling, piecewise torques): the work integral
    carried as an extra ODE state equals the change of kinetic energy."""
    rng = np.random.default_rng(7)
    p = P.replace(m2=2.2, Iz2=0.01, Ix1=0.005, rolling_model="smooth")
    dyn = model.Dynamics(p)
    x = [0.0, 0.0, 0.3, 0.0, 0.0, 1.0, -0.5]
    E0 = model.kinetic_energy(p, x[5], x[6])
    work = 0.0
    for _ in range(8):
        M1, M2 = rng.uniform(-1, 1, 2)

        def f(t: float, y: np.ndarray, M1: float = M1, M2: float = M2) -> list[float]:
            d = dyn.rhs(y[:7], M1, M2)
            return [*d, model.input_power(M1, M2, y[5], y[6]) - model.rolling_loss_power(p, y[5], y[6])]

        sol = solve_ivp(f, (0, 0.5), [*x, work], method="DOP853", rtol=1e-12, atol=1e-12)
        x, work = list(sol.y[:7, -1]), float(sol.y[7, -1])
    dE = model.kinetic_energy(p, x[5], x[6]) - E0
    assert abs(work - dE) < 1e-10 * max(1.0, abs(dE))
    assert abs(dE) > 0.01


def test_manoeuvre_is_c2_smooth_and_turns_as_asked() -> None:
    s = MAN.sample(P, dt=0.001)
    for name in ("vA", "vA_dot", "beta_dot", "beta_ddot"):
        jumps = np.max(np.abs(np.diff(s[name])))
        assert jumps < 2e-3, name  # continuous: no jump bigger than a 1 ms change
    assert s["beta"][-1] == pytest.approx(math.pi / 2, abs=1e-9)
    assert s["vA"][0] == 0 and s["vA"][-1] == pytest.approx(0, abs=1e-12)
    right = Manoeuvre(direction="right", turn_deg=45).sample(P, dt=0.01)
    assert right["beta"][-1] == pytest.approx(-math.pi / 4, abs=1e-9)
    torques = np.array([MAN.torque_function(P)(float(t)) for t in s["t"]])
    assert np.max(np.abs(np.diff(torques, axis=0))) < 1e-3  # torques continuous


@pytest.mark.parametrize(
    ("kw", "name"),
    [({"vA": 0}, "vA"), ({"R": -1}, "R"), ({"turn_deg": 1}, "turn_deg"), ({"direction": "up"}, "direction")],
)
def test_bad_manoeuvre_is_named(kw: dict[str, object], name: str) -> None:
    with pytest.raises(ManoeuvreError, match=name):
        Manoeuvre(**kw)  # type: ignore[arg-type]


def test_smooth_rolling_opposes_spin_and_is_zero_at_rest() -> None:
    p = P.replace(rolling_model="smooth")
    assert model.rolling_torques(p, 0.0, 0.0) == (0.0, 0.0)
    R1, R2 = model.rolling_torques(p, 3.6, -3.6)
    assert R1 == pytest.approx(P.N1 * P.f1, rel=1e-12) and R2 == pytest.approx(-P.N2 * P.f2, rel=1e-12)
    # from rest with zero torque the smooth model stays at rest; the paper model drives backward
    tr = reference.simulate(p, lambda t: (0.0, 0.0), 2.0, t_eval=[2.0])
    assert tr["alpha1_dot"][-1] == 0.0
    tr = reference.simulate(P, lambda t: (0.0, 0.0), 2.0, t_eval=[2.0])
    assert tr["alpha1_dot"][-1] < -1.0


def test_key_numbers_follow_from_the_inverse_dynamics() -> None:
    k = key_numbers.key_numbers(P, MAN)
    assert k.straight_M == pytest.approx(P.N1 * P.f1, rel=1e-12)  # steady straight: rolling only
    v, w = MAN.vA, MAN.vA / MAN.R
    c1, c2 = model.velocity_terms(P, *model.wheel_rates(P, v, w))
    assert k.arc_M1 == pytest.approx(P.N1 * P.f1 + c1, rel=1e-12)
    assert k.arc_M2 == pytest.approx(P.N2 * P.f2 + c2, rel=1e-12)
    assert k.startup_max_M > k.straight_M > k.braking_min_M


def test_cli_torques_csv(tmp_path: Path) -> None:
    out = tmp_path / "t.csv"
    assert (
        main(
            ["torques", "--csv", str(out), "--v", "0.4", "--R", "1.5", "--turn-deg", "60", "--param", "m4=6"]
        )
        == 0
    )
    rows = list(csv.DictReader(out.open()))
    for col in ("t", "M1", "M2", "vA", "beta_dot", "alpha1_dot", "alpha2_dot", "T_P", "T_10", "T_20"):
        assert col in rows[0]
    p = P.replace(m4=6.0)
    man = Manoeuvre(vA=0.4, R=1.5, turn_deg=60)
    k = len(rows) // 2
    t = float(rows[k]["t"])
    M1, M2 = man.torque_function(p)(t)
    assert float(rows[k]["M1"]) == pytest.approx(M1, rel=1e-10)
    assert float(rows[k]["M2"]) == pytest.approx(M2, rel=1e-10)


def test_cli_bad_input_is_one_line(tmp_path: Path) -> None:
    r = subprocess.run(
        [sys.executable, "-m", "maggibot", "torques", "--param", "m1=-2"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert r.returncode == 2
    assert "m1" in r.stderr and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = subprocess.run(
        [sys.executable, "-m", "maggibot", "torques", "--param", "mass=2"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert r.returncode == 2 and "unknown parameter" in r.stderr


def test_cli_paper_writes_figures_and_csv(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["paper", "--out", str(tmp_path), "--dt", "0.05"]) == 0
    for name in ("fig3a_wheels.png", "fig3b_frame.png", "fig4_torques.png", "manoeuvre.csv"):
        f = tmp_path / name
        assert f.stat().st_size > 1000
    assert (tmp_path / "fig4_torques.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = capsys.readouterr().out
    assert "steady straight torque" in text and "0.312500" in text


def test_a_turn_too_small_for_its_ramps_names_speed_radius_and_ramp() -> None:
    named = r"turn_deg=90.0: too small .* vA=1e\+308 m/s, R=2.0 m, t_ramp=1.0 s"
    with pytest.raises(ManoeuvreError, match=named):
        Manoeuvre(vA=1e308)
