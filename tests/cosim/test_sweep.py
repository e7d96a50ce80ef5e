"""Sweeps: a small sweep on a local dask cluster equals the same runs done serially."""

from __future__ import annotations

from pathlib import Path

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


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("sweep") / "spec.toml"
    path.write_text(SPEC)
    return path


def test_dask_equals_serial_and_batched_agrees(spec_file: Path, robot_fmu: Path) -> None:
    spec = sweep.Spec.from_toml(spec_file)
    serial = sweep.run_sweep(spec, "fmu", workers=0, fmu_path=robot_fmu, progress=False)
    on_dask = sweep.run_sweep(spec, "fmu", workers=2, fmu_path=robot_fmu, progress=False)
    assert on_dask == serial  # bit-identical, whatever the number of workers
    assert [r["run"] for r in serial] == [0, 1, 2, 3]
    assert {r["manoeuvre.vA"] for r in serial} <= {0.25, 0.3}
    fast = sweep.run_sweep(spec, "batched", workers=0, progress=False)
    for a, b in zip(serial, fast, strict=True):
        assert a.keys() == b.keys()
        for k in sweep.FIGURES:
            assert b[k] == pytest.approx(a[k], rel=1e-9, abs=1e-12), k
    for r in serial:  # the controller holds the path in every run
        assert r["e_max"] < 0.055 and r["e_final"] < 0.002
        assert 0.3 < r["M1_peak"] < 1.0 and r["energy"] > 0
        assert 0.0 < r["mu_req_peak"] < 0.4  # these speeds and radii stay below mu = 0.4


def test_cli_parquet_and_csv(
    spec_file: Path, robot_fmu: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import csv

    import pyarrow.parquet as pq

    out = tmp_path / "s.parquet"
    argv = ["sweep", str(spec_file), "--fast", "--workers", "0", "--no-progress", "--out", str(out)]
    assert main([*argv, "--check", "2", "--fmu", str(robot_fmu)]) == 0
    checked = capsys.readouterr().out
    assert "checked 2 run(s) against the FMU loop" in checked
    assert float(checked.split("difference ")[1].split()[0]) < 1e-9
    table = pq.read_table(out).to_pylist()
    assert len(table) == 4 and set(sweep.FIGURES) <= set(table[0])
    out_csv = tmp_path / "s.csv"
    argv = ["sweep", str(spec_file), "--fmu", str(robot_fmu), "--workers", "0", "--no-progress"]
    assert main([*argv, "--out", str(out_csv)]) == 0
    rows = list(csv.DictReader(out_csv.open()))
    for a, b in zip(table, rows, strict=True):
        assert float(b["e_max"]) == pytest.approx(a["e_max"], rel=1e-9)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("runs = 0", "runs=0"),
        ("[vary]\nm5 = { dist = 'uniform', low = 1, high = 2 }", "vary.m5"),
        ("[vary]\nm4 = { dist = 'uniform', low = 2, high = 1 }", "high must be >= low"),
        ("[vary]\nm4 = { dist = 'normal', mean = -5.0, std = 0.1 }", "run 0"),
        ("[controller]\nk_q = 1.0", "controller.k_q"),
        ("[manoeuvre]\nspeed = 1.0", "manoeuvre.speed"),
        ("runs = [", "not valid TOML"),
    ],
)
def test_bad_specs_are_named(
    tmp_path: Path, text: str, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["sweep", str(path), "--workers", "0", "--fast", "--out", str(tmp_path / "x.csv")]) == 2
    assert message in capsys.readouterr().err


def test_existing_cluster_via_scheduler_address(spec_file: Path, robot_fmu: Path) -> None:
    """--scheduler: the runs go to an already running dask cluster (the FMU is shipped to it)."""
    from dask.distributed import LocalCluster

    spec = sweep.Spec.from_toml(spec_file)
    serial = sweep.run_sweep(spec, "fmu", workers=0, fmu_path=robot_fmu, progress=False)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = sweep.run_sweep(
            spec, "fmu", scheduler=cluster.scheduler_address, fmu_path=robot_fmu, progress=False
        )
    assert remote == serial
