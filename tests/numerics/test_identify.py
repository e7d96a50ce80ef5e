"""Identification from closed-loop runs of the reference solver with noisy wheel rates."""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from maggibot.core.control_law import TrackingController
from maggibot.core.params import Params
from maggibot.numerics import identify as idf
from maggibot.numerics.excitation import Excitation
from maggibot.numerics.tracking import track_reference

#: the issue's bounds on the relative error
TOLERANCE = {"m4": 0.04, "l2": 0.08, "Iz4": 0.06, "f1": 0.03, "f2": 0.03}
SIGMA = 0.005  # [rad/s]
CASES = {
    "A": Params(rolling_model="paper", m4=6.3, l2=0.09, Iz4=0.18, f1=0.012, f2=0.009),
    "B": Params(rolling_model="smooth", rolling_eps=2.0, m4=5.0, l2=0.04, Iz4=0.13, f1=0.008, f2=0.011),
}


@cache
def run(case: str) -> tuple[Params, idf.Measurement]:
    """30 s of the excitation at 100 Hz, the controller believing the paper's values; noisy rates."""
    excitation = Excitation(duration=30.0)
    true = CASES[case]
    known = Params(rolling_model=true.rolling_model, rolling_eps=true.rolling_eps)
    ctl = TrackingController(known, excitation.reference(), Ts=0.01)
    w1, w2 = excitation.initial_wheel_rates(true.r, true.l1)
    res = track_reference(true, ctl, x0=[0, 0, 0, 0, 0, w1, w2])
    rng = np.random.default_rng(sorted(CASES).index(case) + 1)
    noisy = res.x[:, 5:7] + SIGMA * rng.standard_normal((res.t.size, 2))
    return true, idf.Measurement(
        res.t, res.M[:, 0], res.M[:, 1], noisy[:, 0], noisy[:, 1], source=f"case {case}"
    )


def known_for(true: Params) -> Params:
    return Params(rolling_model=true.rolling_model, rolling_eps=true.rolling_eps)


@pytest.mark.parametrize("case", sorted(CASES))
def test_recovers_hidden_parameters(case: str) -> None:
    true, meas = run(case)
    out = idf.identify(meas, known_for(true))
    for name, tol in TOLERANCE.items():
        e = out.params[name]
        assert abs(e.value / getattr(true, name) - 1) < tol, name
        assert all(math.isfinite(v) for v in e.ci95) and e.ci95[0] < e.value < e.ci95[1], name
    theta = idf.nominal_base(true)
    for j, name in enumerate(idf.BASE_NAMES):
        lo, hi = out.base[name].ci95
        assert math.isfinite(lo) and math.isfinite(hi) and lo < hi
        assert abs(out.base[name].value - theta[j]) < 0.05 * abs(theta[j]) + 1e-4, name
    assert out.rms_residual < 0.01 and math.isfinite(out.condition)
    d = out.as_dict()
    assert set(d) == {"base", "params", "fit"} and d["fit"]["samples"] == meas.t.size


def test_csv_input_gives_the_same_fit(tmp_path: Path) -> None:
    true, meas = run("A")
    path = tmp_path / "run.csv"
    with path.open("w") as f:
        f.write("# logger v1\nt,M1,M2,alpha1_dot,alpha2_dot,battery\n")
        for row in zip(meas.t, meas.M1, meas.M2, meas.alpha1_dot, meas.alpha2_dot, strict=True):
            f.write(",".join(repr(float(v)) for v in row) + ",12.1\n")
    a = idf.identify(idf.read_measurement(path), idf.known_params(idf.read_csv(path)))
    b = idf.identify(meas, known_for(true))
    assert a.theta == pytest.approx(b.theta, rel=1e-12)


def test_straight_run_is_refused_naming_the_yaw_terms() -> None:
    true = CASES["A"]
    ex = Excitation(duration=20.0, beta_dot_sines=())
    ctl = TrackingController(known_for(true), ex.reference(), Ts=0.01)
    w1, w2 = ex.initial_wheel_rates(true.r, true.l1)
    res = track_reference(true, ctl, x0=[0, 0, 0, 0, 0, w1, w2], t_end=20.0)
    rng = np.random.default_rng(3)
    noisy = res.x[:, 5:7] + SIGMA * rng.standard_normal((res.t.size, 2))
    meas = idf.Measurement(res.t, res.M[:, 0], res.M[:, 1], noisy[:, 0], noisy[:, 1], source="straight")
    with pytest.raises(idf.IdentificationError, match=r"cannot identify M11, M12, M22, m4_l2: .*yaw"):
        idf.identify(meas, known_for(true))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t,M1,M2,alpha1_dot\n0,1,1,1\n", "header lacks column.*alpha2_dot"),
        ("", "empty"),
        ("t,M1,M2,alpha1_dot,alpha2_dot\n0,1,1,1,x\n", "row 1, column alpha2_dot: 'x' is not a number"),
        ("t,M1,M2,alpha1_dot,alpha2_dot\n0,1,1,1,nan\n", "alpha2_dot is not finite"),
        ("t,M1,M2,alpha1_dot,alpha2_dot\n0,1,1,1,1\n0.2,1,1,1,1\n0.1,1,1,1,1\n", "not strictly increasing"),
        (
            "t,M1,M2,alpha1_dot,alpha2_dot\n" + "".join(f"{k / 100},1,1,2,2\n" for k in range(50)),
            "too few samples",
        ),
        (
            "t,M1,M2,alpha1_dot,alpha2_dot\n" + "".join(f"{k / 100},0,0,0,0\n" for k in range(500)),
            "do not turn",
        ),
    ],
)
def test_malformed_csv_is_refused(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(idf.IdentificationError, match=message):
        meas = idf.read_measurement(path)
        idf.identify(meas, idf.known_params(meas))


def test_binary_file_and_damaged_log_are_refused(tmp_path: Path) -> None:
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"\xff\xfe\x00\x01" * 10)
    with pytest.raises(idf.IdentificationError, match="neither an MCAP log nor a text CSV"):
        idf.read_measurement(junk)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 20)
    with pytest.raises(
        idf.IdentificationError, match=r"cut\.mcap: cannot read|cut\.mcap: not a readable MCAP"
    ):
        idf.read_measurement(cut)


def test_cli_refuses_bad_input_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from maggibot.cli import main

    _, meas = run("A")
    path = tmp_path / "run.csv"
    rows = zip(meas.t, meas.M1, meas.M2, meas.alpha1_dot, meas.alpha2_dot, strict=True)
    path.write_text(
        "t,M1,M2,alpha1_dot,alpha2_dot\n" + "".join(",".join(repr(float(v)) for v in r) + "\n" for r in rows)
    )
    for argv, message in (
        ([str(tmp_path / "missing.csv")], "no such file"),
        ([str(path), "--known", "m9=1"], "unknown parameter(s): m9"),
        ([str(path), "--known", "N1=0"], "parameter N1=0.0 N: must be > 0"),
    ):
        assert main(["identify", *argv]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, err
    assert main(["identify", str(path), "--json", str(tmp_path / "r.json")]) == 0
    assert "m4" in capsys.readouterr().out


def test_start_from_rest_with_the_smooth_model_leaves_out_the_unresolved_window() -> None:
    """A wheel passing through zero rate: tanh(alpha_dot / 0.1) jumps between 50 Hz samples."""
    from maggibot.numerics.reference import simulate

    true = Params(rolling_model="smooth", rolling_eps=0.1, m4=6.0, Iz4=0.17)
    t = np.linspace(0.0, 8.0, 401)
    tr = simulate(true, lambda _t: (0.33, 0.325), 8.0, t_eval=t)
    meas = idf.Measurement(t, tr["M1"], tr["M2"], tr["alpha1_dot"], tr["alpha2_dot"], source="rest")
    out = idf.identify(meas, known_for(true))
    assert out.regression.dropped >= 1 and out.as_dict()["fit"]["windows_left_out"] == out.regression.dropped
    for name in ("m4", "Iz4", "f1", "f2"):
        assert out.params[name].value == pytest.approx(getattr(true, name), rel=0.01), name
