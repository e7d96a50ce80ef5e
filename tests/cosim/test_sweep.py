"""Sweeps: serial, local dask and an existing cluster give one table; the compiled core and the
numpy solver equal the FMU loop; every run is a row with a status; the table is written whole or
not at all; designs and Sobol indices."""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path

import numpy as np
import pytest

from maggibot.cli import main
from maggibot.cosim import sweep

SPEC = """
seed = 3
runs = 4
chunk = 1
[robot]
rolling_model = "paper"   # explicitly: the batched engine agrees to 1e-9 with the paper's N*f
[manoeuvre]
turn_deg = 30.0
t_straight1 = 1.0
t_straight2 = 1.0
[x0]
yA = 0.05
[controller]
mismatch = 1.2
[vary]
m4 = { dist = "uniform", low = 5.0, high = 6.5 }
Iz4 = { dist = "normal", mean = 0.154, std = 0.01 }
"manoeuvre.vA" = { values = [0.25, 0.3] }
"""
SHORT = "[manoeuvre]\nturn_deg = 30.0\nt_straight1 = 0.5\nt_straight2 = 0.5\n[x0]\nyA = 0.05\n"


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("sweep") / "spec.toml"
    path.write_text(SPEC)
    return path


@pytest.fixture(scope="module")
def serial_fmu_rows(spec_file: Path, robot_fmu: Path) -> list[dict]:
    return sweep.run_sweep(
        sweep.Spec.from_toml(spec_file), "fmu", workers=0, fmu_path=robot_fmu, progress=False
    )


def test_dask_equals_serial_and_both_batched_cores_equal_the_fmu_loop(
    spec_file: Path, robot_fmu: Path, serial_fmu_rows: list[dict]
) -> None:
    spec = sweep.Spec.from_toml(spec_file)
    serial = serial_fmu_rows
    on_dask = sweep.run_sweep(spec, "fmu", workers=2, fmu_path=robot_fmu, progress=False)
    assert on_dask == serial  # bit-identical, whatever the number of workers
    assert [r["run"] for r in serial] == [0, 1, 2, 3]
    assert {r["status"] for r in serial} == {"ok"} and {r["reason"] for r in serial} == {""}
    assert {r["manoeuvre.vA"] for r in serial} <= {0.25, 0.3}
    for solver in ("compiled", "numpy"):
        fast = sweep.run_sweep(spec, solver, workers=0, progress=False)
        for a, b in zip(serial, fast, strict=True):
            assert a.keys() == b.keys()
            for k in sweep.FIGURES:
                assert b[k] == pytest.approx(a[k], rel=1e-9, abs=0), (solver, k)
    for r in serial:  # the controller holds the path in every run
        assert r["e_max"] < 0.055 and r["e_final"] < 0.002
        assert 0.3 < r["M1_peak"] < 1.0 and r["energy"] > 0
        assert 0.0 < r["mu_req_peak"] < 0.4  # these speeds and radii stay below mu = 0.4


def test_compiled_on_dask_streams_the_serial_table(spec_file: Path) -> None:
    spec = sweep.Spec.from_toml(spec_file)
    assert sweep.run_sweep(spec, "compiled", workers=2, progress=False) == sweep.run_sweep(
        spec, "compiled", workers=0, progress=False
    )


def test_cli_parquet_and_csv(
    spec_file: Path, robot_fmu: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import pyarrow.parquet as pq

    out = tmp_path / "s.parquet"
    argv = ["sweep", str(spec_file), "--fast", "--no-progress", "--out", str(out)]
    assert main([*argv, "--check", "2", "--fmu", str(robot_fmu)]) == 0
    checked = capsys.readouterr().out
    assert "checked 2 run(s) against the FMU loop" in checked
    assert float(checked.split("difference ")[1].split()[0]) < 1e-9
    table = pq.read_table(out).to_pylist()
    assert len(table) == 4 and set(sweep.FIGURES) <= set(table[0])
    assert [r["status"] for r in table] == ["ok"] * 4
    out_csv = tmp_path / "s.csv"
    argv = ["sweep", str(spec_file), "--fmu", str(robot_fmu), "--workers", "0", "--no-progress"]
    assert main([*argv, "--out", str(out_csv)]) == 0
    rows = list(csv.DictReader(out_csv.open()))
    for a, b in zip(table, rows, strict=True):
        assert float(b["e_max"]) == pytest.approx(a["e_max"], rel=1e-9)
    assert not list(tmp_path.glob(".*"))  # no temporary left beside the tables


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("runs = 0", "runs=0"),
        ("[vary]\nm5 = { dist = 'uniform', low = 1, high = 2 }", "vary.m5"),
        ("[vary]\nm4 = { dist = 'uniform', low = 2, high = 1 }", "high must be >= low"),
        ("[controller]\nk_q = 1.0", "controller.k_q"),
        ("[robot]\nm4 = -1.0", "[robot]: parameter m4=-1.0 kg: must be > 0"),
        ("[controller.model]\nm4 = -1.0", "[controller]: parameter m4=-1.0 kg: must be > 0"),
        ("[manoeuvre]\nspeed = 1.0", "manoeuvre.speed"),
        ("runs = [", "not valid TOML"),
        ('[x0]\nyA = "far"', "x0.yA='far'"),
        ("step = 1e6", "step=1000000.0"),
        ('design = "halton"', "design='halton'"),
        ("design = 'grid'\n[vary]\nm4 = { dist = 'uniform', low = 5, high = 6 }", "levels"),
        ("design = 'grid'\nruns = 3\n[vary]\nm4 = { values = [5.0, 6.0] }", "the grid has 2 points"),
    ],
)
def test_bad_specs_are_named_before_any_run(
    tmp_path: Path, text: str, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "x.csv"
    assert main(["sweep", str(path), "--fast", "--no-progress", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_a_second_sweep_on_one_table_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Another run holds the table's lock: this one is refused at once, naming it; nothing written."""
    from maggibot.core.files import output_lock

    spec = tmp_path / "spec.toml"
    spec.write_text(SHORT)
    out = tmp_path / "t.csv"
    with output_lock(out, "table"):
        assert main(["sweep", str(spec), "--fast", "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "another run is writing it" in err and f"pid {os.getpid()}" in err, err
    assert len(err.strip().splitlines()) == 1 and not out.exists()
    assert main(["sweep", str(spec), "--fast", "--quiet", "--out", str(out)]) == 0  # lock released
    assert out.is_file() and not list(tmp_path.glob("*.lock"))


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--scheduler", "notanaddress"], "--scheduler 'notanaddress': not an address"),
        (["--check", "2"], "--check compares"),
        (["--fmu", "SPEC"], "not an FMU"),
        (["--out", "DIR"], "is not a regular file"),
        (["--out", "x.txt"], "must end in .parquet or .csv"),
        (["--out", "SPEC/x.csv"], "exists and is not a directory"),
    ],
)
def test_bad_options_are_named_before_any_run(
    tmp_path: Path, extra: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text(SHORT)
    (tmp_path / "DIR.csv").mkdir()
    argv = ["sweep", str(spec), "--no-progress", "--workers", "0"]
    extra = [a.replace("SPEC", str(spec)).replace("DIR", str(tmp_path / "DIR.csv")) for a in extra]
    if "--out" not in extra:
        extra += ["--out", str(tmp_path / "t.csv")]
    assert main([*argv, *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "t.csv").exists()


@pytest.mark.parametrize("fast", [True, False])
def test_a_bad_run_is_a_row_not_the_end(
    tmp_path: Path, fast: bool, robot_fmu: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text("design = 'grid'\nchunk = 2\n" + SHORT + "[vary]\nm4 = { values = [5.0, -1.0, 6.0] }\n")
    out = tmp_path / "t.csv"
    argv = ["sweep", str(spec), "--no-progress", "--workers", "0", "--out", str(out)]
    assert main([*argv, *(["--fast"] if fast else ["--fmu", str(robot_fmu)])]) == 1
    err = capsys.readouterr().err
    assert "1 of 3 run(s) failed" in err and "m4=-1" in err
    rows = list(csv.DictReader(out.open()))
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"]
    assert "must be > 0" in rows[1]["reason"] and rows[0]["reason"] == ""
    assert math.isnan(float(rows[1]["e_max"])) and float(rows[2]["e_max"]) > 0.04


def test_diverged_run_gets_a_status_from_the_compiled_core() -> None:
    from maggibot.core.params import Params
    from maggibot.numerics import compiled, tracking
    from maggibot.numerics.manoeuvre import Manoeuvre

    ref = tracking.reference_for(Manoeuvre(turn_deg=30.0, t_straight1=0.5, t_straight2=0.5))
    x0 = np.zeros((2, 7))
    x0[1, 5] = 1e308  # a wheel rate that overflows at once
    figs, status = compiled.track([Params(), Params()], Params(), ref, x0=x0)
    assert status[0] == 0 and status[1] == 1
    assert math.isfinite(figs["e_max"][0]) and math.isnan(figs["e_max"][1])


def test_table_is_written_whole_or_kept_as_partial(tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    target = tmp_path / "t.parquet"
    target.write_bytes(b"previous good table")
    sink = sweep.TableSink(target)
    sink.ROW_GROUP = 2  # several row groups
    block = {"run": [0, 1, 2], "e_max": [1.0, 2.0, math.nan], "status": ["ok", "ok", "failed"]}
    sink.write(block)
    sink.write({**block, "run": [3, 4, 5]})
    kept = sink.abort()  # e.g. Ctrl-C after hours: the rows so far are a readable table
    assert target.read_bytes() == b"previous good table"
    assert kept == tmp_path / "t.partial.parquet"
    assert pq.read_table(kept).column("run").to_pylist() == [0, 1, 2, 3, 4, 5]
    sink = sweep.TableSink(target)
    sink.write(block)
    assert sink.commit() == target and pq.read_table(target).num_rows == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.parquet", "t.partial.parquet"]


def test_designs() -> None:
    base = {"runs": 16, "step": 0.01, "vary": {"m4": {"dist": "uniform", "low": 5.0, "high": 6.0}}}
    base["vary"]["Iz4"] = {"dist": "normal", "mean": 0.15, "std": 0.01}
    for design in ("lhs", "sobol", "random"):
        spec = sweep.Spec.from_mapping({**base, "design": design})
        keys, v = sweep.design_matrix(spec)
        assert keys == ("Iz4", "m4") and v.shape == (16, 2)
        assert np.all((v[:, 1] >= 5.0) & (v[:, 1] <= 6.0))
        np.testing.assert_array_equal(v, sweep.design_matrix(spec)[1])  # the seed fixes it
        if design == "lhs":  # one point in each of the 16 strata of every key
            assert sorted(np.floor((v[:, 1] - 5.0) * 16).astype(int)) == list(range(16))
    grid = sweep.Spec.from_mapping(
        {
            "design": "grid",
            "vary": {
                "m4": {"dist": "uniform", "low": 5, "high": 6, "levels": 3},
                "l2": {"values": [0.0, 0.1]},
            },
        }
    )
    keys, v = sweep.design_matrix(grid)
    assert grid.n_runs == 6 and keys == ("l2", "m4")
    assert v.tolist() == [[0.0, 5.0], [0.0, 5.5], [0.0, 6.0], [0.1, 5.0], [0.1, 5.5], [0.1, 6.0]]


def test_sensitivity_of_a_known_case(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """rolling_eps is not used by the paper's rolling model: every figure depends on m4 alone, so
    m4's first-order and total indices are 1 and rolling_eps' are exactly 0."""
    spec = tmp_path / "s.toml"
    spec.write_text(
        "runs = 64\nchunk = 64\n[robot]\nrolling_model = 'paper'\n"
        + SHORT
        + "[controller]\nmismatch = 1.2\n[vary]\n"
        "m4 = { dist = 'uniform', low = 4.0, high = 7.0 }\n"
        "rolling_eps = { dist = 'uniform', low = 0.05, high = 0.2 }\n"
    )
    out = tmp_path / "sens.csv"
    assert main(["sweep", str(spec), "--fast", "--sensitivity", "--no-progress", "--out", str(out)]) == 0
    assert len(list(csv.DictReader(out.open()))) == 64 * 4  # N (D + 2)
    rows = list(csv.DictReader((tmp_path / "sens.sobol.csv").open()))
    assert {r["figure"] for r in rows} == set(sweep.FIGURES)
    for r in rows:
        s1, st = float(r["S1"]), float(r["ST"])
        if r["parameter"] == "rolling_eps":
            assert s1 == 0.0 and st == 0.0, r
        else:
            assert abs(s1 - 1) < 0.1 and abs(st - 1) < 0.1, r
    assert (tmp_path / "sens.sobol.png").stat().st_size > 10_000
    assert "rolling_eps" in capsys.readouterr().out


def test_existing_cluster_via_scheduler_address(
    spec_file: Path, robot_fmu: Path, serial_fmu_rows: list[dict]
) -> None:
    """--scheduler: the runs go to an already running dask cluster (the FMU is shipped to it)."""
    from dask.distributed import LocalCluster

    spec = sweep.Spec.from_toml(spec_file)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = sweep.run_sweep(
            spec, "fmu", scheduler=cluster.scheduler_address, fmu_path=robot_fmu, progress=False
        )
    assert remote == serial_fmu_rows
