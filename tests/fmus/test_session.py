"""The one fmpy session: extract once, instantiate once, reset between runs, always clean up."""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from maggibot.core.model import STATE_NAMES
from maggibot.core.params import Params
from maggibot.core.variables import start_values
from maggibot.fmus.session import FmuError, FmuSession


@pytest.fixture
def tmpdir_watched(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The process's temporary folder, fresh and empty: what fmpy extracts into."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


def _steps(s: FmuSession, n: int) -> list[float]:
    vr = s.refs(["M1", "M2"])
    for k in range(n):
        s.fmu.setReal(vr, [0.4, 0.3])
        s.fmu.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
    return list(s.fmu.getReal(s.refs(STATE_NAMES)))


def test_reset_runs_again_bit_identically_and_nothing_is_left(robot_fmu: Path, tmpdir_watched: Path) -> None:
    with FmuSession.open(robot_fmu) as s:
        assert Path(s.unzipdir).parent == tmpdir_watched
        s.start(start_values(Params(m4=6.0), [0.0] * 7))
        first = _steps(s, 20)
        s.reset()
        s.start(start_values(Params(m4=6.0), [0.0] * 7))
        assert _steps(s, 20) == first
        s.reset()
        s.start(start_values(Params(m4=4.0), [0.0] * 7))
        assert _steps(s, 20) != first
    assert list(tmpdir_watched.iterdir()) == []


def test_error_inside_cleans_up_and_carries_the_fmu_messages(robot_fmu: Path, tmpdir_watched: Path) -> None:
    with pytest.raises(Exception, match="fmi2DoStep") as info, FmuSession.open(robot_fmu.read_bytes()) as s:
        s.start(start_values(Params(), [0.0] * 7))
        s.fmu.setReal(s.refs(["M1"]), [float("nan")])
        s.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
    assert any("M1" in m for _, _, m in s.messages), s.messages  # captured, not lost
    assert any("FMU messages:" in n for n in info.value.__notes__)
    assert list(tmpdir_watched.iterdir()) == []


def test_not_an_fmu_is_one_error_and_leaves_nothing(tmp_path: Path, tmpdir_watched: Path) -> None:
    bad = tmp_path / "x.fmu"
    bad.write_text("not a zip")
    with pytest.raises(FmuError, match="not a readable FMU"):
        FmuSession.open(bad)
    assert list(tmpdir_watched.iterdir()) == []


def test_wrong_interface_is_refused_and_cleaned_up(robot_fmu: Path, tmpdir_watched: Path) -> None:
    with pytest.raises(FmuError, match="has no ModelExchange interface"):
        FmuSession.open(robot_fmu, fmi_type="ModelExchange")
    with FmuSession.open(robot_fmu) as s, pytest.raises(FmuError, match="lacks variable"):
        s.start({"no_such_parameter": 1.0})
    assert list(tmpdir_watched.iterdir()) == []


def test_fmu_sweep_reuses_one_instance_and_leaves_no_files(robot_fmu: Path, tmpdir_watched: Path) -> None:
    from maggibot.cosim import sweep

    spec = sweep.Spec.from_mapping(
        {"runs": 3, "chunk": 2, "manoeuvre": {"t_straight1": 0.5, "turn_deg": 0.0, "t_straight2": 0.0},
         "vary": {"m4": {"values": [5.0]}}}
    )  # fmt: skip
    rows = sweep.run_sweep(spec, "fmu", workers=0, fmu_path=robot_fmu, progress=False)
    assert rows[0]["e_max"] == rows[1]["e_max"] == rows[2]["e_max"]  # the same run after fmi2Reset
    assert list(tmpdir_watched.iterdir()) == []
    assert sweep._FMUS == {}


def test_runner_table_needs_no_import_side_effect() -> None:
    code = (
        "import sys\n"
        "from maggibot.fmus.validation import RUNNERS\n"
        "print(sorted(RUNNERS), 'maggibot.fmus.native' in sys.modules)\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.stdout.split() == ["['cs',", "'me']", "False"], run.stderr


def test_validate_reports_a_refused_call_as_one_error_with_the_fmu_messages(robot_fmu: Path) -> None:
    from maggibot.fmus.validation import ValidationError, manoeuvre_case, validate

    case = manoeuvre_case(0.5)
    bad = type(case)(case.name, case.params, case.t, case.M1 * float("nan"), case.M2, case.x0)
    with pytest.raises(ValidationError, match=r"case manoeuvre: .*fmi2DoStep.*\[FMU: .*M1"):
        validate(robot_fmu, cases=[bad])
