"""The friction each wheel needs, in every target: the CLI's mu_req equals the friction use of
the contact forces of the same state (library, pythonfmu FMU, native FMU); past the floor's
friction both FMUs warn once per crossing, keep their outputs and go on."""

from __future__ import annotations

import csv
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import sympy as sp
from fmpy import read_model_description, simulate_fmu
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from maggibot.cli import main
from maggibot.core import model
from maggibot.core.params import Params
from maggibot.symbolic import derivation as d

REL = 1e-9
#: times of the paper manoeuvre [s]: start-up, arc entry, arc, arc exit, braking
TIMES = (1.0, 5.5, 10.0, 15.9, 20.47)


def _friction_function() -> Any:
    fu = d.friction_use()
    return sp.lambdify([d.T_P, d.T_10, d.T_20, d.N1, d.N2], [fu.mu_req1, fu.mu_req2])


@pytest.fixture(scope="module")
def cli_rows(tmp_path_factory: pytest.TempPathFactory) -> list[dict[str, float]]:
    out = tmp_path_factory.mktemp("torques") / "paper.csv"
    assert main(["torques", "--csv", str(out), "--dt", "0.01"]) == 0
    with out.open() as fh:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    return [r for r in rows if any(abs(r["t"] - t) < 1e-9 for t in TIMES)]


def _rel(a: float, b: float) -> float:
    return abs(a - b) / max(abs(a), abs(b))


def test_cli_mu_req_is_the_friction_use_of_its_contact_forces(cli_rows: list[dict[str, float]]) -> None:
    """CLI == derivation(CLI's T_P, T_10, T_20) == library outputs at the same state."""
    f = _friction_function()
    p = Params()
    dyn = model.Dynamics(p)
    assert len(cli_rows) == len(TIMES)
    for r in cli_rows:
        want = f(r["T_P"], r["T_10"], r["T_20"], p.N1, p.N2)
        x = [r["xA"], r["yA"], r["beta"], 0.0, 0.0, r["alpha1_dot"], r["alpha2_dot"]]
        lib = dyn.outputs(x, r["M1"], r["M2"])
        for k in (1, 2):
            assert r[f"mu_req{k}"] > 1e-3, r["t"]  # a real friction need at each of these times
            assert _rel(r[f"mu_req{k}"], want[k - 1]) < REL, (r["t"], k)
            assert _rel(lib[f"mu_req{k}"], r[f"mu_req{k}"]) < REL, (r["t"], k)


@pytest.mark.parametrize("which", ["robot", "native_cs", "native_me"])
def test_fmu_mu_req_equals_cli_at_the_same_state(
    which: str, cli_rows: list[dict[str, float]], request: pytest.FixtureRequest
) -> None:
    """Both FMUs at the CLI's state and torques: mu_req = the CLI's and = derivation(own T)."""
    fmu = request.getfixturevalue("robot_fmu" if which == "robot" else "native_fmu")
    fmi_type = "ModelExchange" if which == "native_me" else "CoSimulation"
    f = _friction_function()
    p = Params()
    names = ["T_P", "T_10", "T_20", "mu_req1", "mu_req2", "slip_margin1", "slip_margin2"]
    for r in cli_rows:
        start = {"beta_0": r["beta"], "alpha1_dot_0": r["alpha1_dot"], "alpha2_dot_0": r["alpha2_dot"]}
        start.update({"M1": r["M1"], "M2": r["M2"]})
        res = simulate_fmu(
            str(fmu),
            fmi_type=fmi_type,
            start_values=start,
            stop_time=0.01,
            output_interval=0.01,
            output=names,
        )
        y = {n: float(res[n][0]) for n in names}
        own = f(y["T_P"], y["T_10"], y["T_20"], p.N1, p.N2)
        for k in (1, 2):
            assert _rel(y[f"mu_req{k}"], r[f"mu_req{k}"]) < REL, (which, r["t"], k)
            assert _rel(y[f"mu_req{k}"], own[k - 1]) < 1e-12, (which, r["t"], k)
            assert y[f"slip_margin{k}"] == pytest.approx(1.0 - y[f"mu_req{k}"] / p.mu, rel=1e-12)


@pytest.mark.parametrize("fixture", ["robot_fmu", "native_fmu"])
def test_friction_outputs_declare_their_feedthrough(fixture: str, request: pytest.FixtureRequest) -> None:
    """mu_req and slip_margin depend on the torques (through the accelerations and forces)."""
    md = read_model_description(str(request.getfixturevalue(fixture)))
    deps = {u.variable.name: {v.name for v in u.dependencies} for u in md.outputs}
    for name in ("mu_req1", "mu_req2", "slip_margin1", "slip_margin2"):
        assert {"M1", "M2"} <= deps[name], (fixture, name, deps[name])
        assert deps[name] == deps["T_P"] | deps["T_10"] | deps["T_20"], (fixture, name)


# --- past the friction limit --------------------------------------------------------------------
SLIP = """
name = "slip"
[simulation]
step = 0.01
log_rate = 100.0
[parameters]
mu = 0.2
[torques]
type = "feedforward"
[torques.manoeuvre]
vA = 1.0
R = 0.5
turn_deg = 180.0
"""


def _read(path: Path, topic: str) -> list[tuple[int, Any]]:
    with path.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        return [(m.log_time, dec) for _, _, m, dec in reader.iter_decoded_messages(topics=[topic])]


@pytest.mark.parametrize("fixture", ["robot_fmu", "native_fmu"])
def test_tight_fast_turn_on_a_slippery_floor_warns_once_per_crossing(
    fixture: str, tmp_path: Path, request: pytest.FixtureRequest, capsys: pytest.CaptureFixture[str]
) -> None:
    fmu = request.getfixturevalue(fixture)
    scenario = tmp_path / "slip.toml"
    scenario.write_text(SLIP)
    out = tmp_path / "slip.mcap"
    assert main(["simulate", str(scenario), "--out", str(out), "--fmu", str(fmu)]) == 0
    err = capsys.readouterr().err
    assert "finished" not in err  # the summary goes to stdout; stderr has the warnings only
    forces = _read(out, "/robot/contact_forces")
    t = np.array([ns for ns, _ in forces]) / 1e9
    margin = {k: np.array([getattr(m, f"slip_margin{k}") for _, m in forces]) for k in (1, 2)}
    logs = _read(out, "/log")
    for k in (1, 2):
        neg = margin[k] < 0
        assert neg.any() and not neg[0] and not neg[-1]
        entries = np.flatnonzero(neg[1:] & ~neg[:-1]) + 1  # samples where the margin goes negative
        assert len(entries) == 1  # one crossing per wheel in this manoeuvre (arc entry)
        slips = [(ns, m) for ns, m in logs if f"wheel {k} slips at" in m.message]
        assert len(slips) == 1, slips  # once per crossing, not every step
        ns, msg = slips[0]
        assert msg.level == msg.WARNING and msg.name == "fmu"
        assert ns == forces[entries[0]][0]  # logged at the crossing's time ...
        stated = float(re.search(r"slips at t=([0-9.eE+-]+) s", msg.message).group(1))  # type: ignore[union-attr]
        assert stated == pytest.approx(t[entries[0]], abs=1e-9)  # ... which the text states
        assert f"wheel {k} slips at t=" in err
        # the outputs keep their values past the limit: mu_req goes well above mu = 0.2
        assert max(getattr(m, f"mu_req{k}") for _, m in forces) > 0.28
        regrip = [ns2 for ns2, m in logs if f"wheel {k} grips again" in m.message]
        assert len(regrip) == 1 and regrip[0] > ns
    # the model does not stop: the run reaches the end and its last outputs are the model's
    states = _read(out, "/robot/state")
    assert abs(states[-1][0] / 1e9 - t[-1]) < 1e-9 and t[-1] > 12.5
    x = [getattr(states[-1][1], n) for n in model.STATE_NAMES]
    torques = _read(out, "/robot/torques")[-1][1]
    want = model.Dynamics(Params(mu=0.2)).outputs(x, torques.M1, torques.M2)
    assert forces[-1][1].mu_req1 == pytest.approx(want["mu_req1"], rel=1e-9, abs=1e-12)


def test_native_model_exchange_warns_once(native_fmu: Path) -> None:
    """ME: a steady tight fast turn (vA = 1 m/s, R = 0.5 m) on mu = 0.2 slips from the start:
    one warning per wheel at t = 0, none at the later communication points and steps."""
    from maggibot.fmus.session import FmuSession
    from maggibot.fmus.validation import run_me

    p = Params(mu=0.2)
    a1d, a2d = model.wheel_rates(p, 1.0, 2.0)
    M1, M2 = model.inverse_v(p, 1.0, 2.0, 0.0, 0.0)
    t = np.linspace(0.0, 0.5, 6)
    start = {"mu": 0.2, "alpha1_dot_0": a1d, "alpha2_dot_0": a2d}
    with FmuSession.open(native_fmu, fmi_type="ModelExchange", logging_on=True) as session:
        out = run_me(session, start, t, np.full(6, M1), np.full(6, M2))
        text = "\n".join(m for _, _, m in session.messages)
    assert text.count("wheel 1 slips at t=0 s") == 1 and text.count("wheel 2 slips at t=0 s") == 1
    assert text.count("slips at") == 2  # once per crossing, not at every point
    want = model.Dynamics(p).outputs([0.0, 0.0, 0.0, 0.0, 0.0, a1d, a2d], M1, M2)
    assert out["mu_req2"][0] == pytest.approx(want["mu_req2"], rel=1e-12) and want["mu_req2"] > 0.25
    assert np.all(out["slip_margin1"] < 0) and np.all(np.isfinite(out["mu_req1"]))  # values kept
