"""``maggibot simulate`` / ``inspect``: real runs of MaggiRobot.fmu through fmpy into MCAP, read back."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import time
import zipfile
from collections import defaultdict
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from maggibot.cli import main
from maggibot.core.model import STATE_NAMES, Dynamics, input_power, rolling_loss_power
from maggibot.core.variables import OUTPUTS, PARAMETERS, ROLLING_CODES
from maggibot.cosim.run import RunError, run_scenario
from maggibot.cosim.scenario import PAPER_SCENARIO, load_scenario
from maggibot.cosim.torque_sources import (
    Config,
    ScenarioError,
    SourceContext,
    TorqueSource,
    register_source,
)
from maggibot.logs import schema as logschema
from maggibot.logs.writer import SAMPLE_TOPICS, TOPICS, LogError, salvage, summarize
from maggibot_cli import spawn_simulate

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

SHORT_PAPER = """\
name = "short"
[simulation]
step = 0.005
log_rate = 40.0
[parameters]
m4 = 6.0
rolling_model = "paper"
[initial]
xA = 0.5
yA = -0.25
beta = 0.3
[torques]
type = "feedforward"
[torques.manoeuvre]
vA = 0.3
R = 1.5
turn_deg = 60.0
t_straight1 = 1.0
t_straight2 = 1.0
"""


def read_all(path: Path) -> list[tuple[Any, Any, Any, Any]]:
    """(schema, channel, message, decoded) of every message, in file order."""
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return list(reader.iter_decoded_messages(log_time_order=False))


@pytest.fixture(scope="module")
def short_log(robot_fmu: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("short_log")
    scen = d / "short.toml"
    scen.write_text(SHORT_PAPER)
    out = d / "short.mcap"
    assert main(["simulate", str(scen), "--out", str(out), "--fmu", str(robot_fmu), "--quiet"]) == 0
    return out, scen


def test_every_message_decodes_with_foxglove_and_own_schemas(short_log: tuple[Path, Path]) -> None:
    path, _ = short_log
    msgs = read_all(path)
    assert msgs
    seen: dict[str, str] = {}
    for schema, channel, _message, decoded in msgs:
        assert schema.encoding == "protobuf" and channel.message_encoding == "protobuf"
        assert decoded.DESCRIPTOR.full_name == schema.name
        seen[channel.topic] = schema.name
    assert seen == {t: cls.DESCRIPTOR.full_name for t, cls in TOPICS.items()}
    assert seen["/tf"] == "foxglove.FrameTransforms"
    assert seen["/robot/scene"] == seen["/robot/path"] == "foxglove.SceneUpdate"
    assert seen["/robot/pose"] == "foxglove.PoseInFrame" and seen["/log"] == "foxglove.Log"
    assert seen["/robot/state"] == "maggibot.RobotState"


def _stamp_ns(decoded: Any) -> list[int]:
    """Every timestamp a message carries (its own and its parts')."""
    if hasattr(decoded, "transforms"):
        return [tf.timestamp.ToNanoseconds() for tf in decoded.transforms]
    if hasattr(decoded, "entities"):
        return [e.timestamp.ToNanoseconds() for e in decoded.entities]
    return [decoded.timestamp.ToNanoseconds()]


def test_timestamps_are_simulation_time(short_log: tuple[Path, Path]) -> None:
    path, scen = short_log
    sc = load_scenario(scen)
    times: dict[str, list[int]] = defaultdict(list)
    last = -1
    for _, channel, message, decoded in read_all(path):
        assert message.log_time == message.publish_time
        assert all(ts == message.log_time for ts in _stamp_ns(decoded)), channel.topic
        assert message.log_time >= last  # written in time order
        last = message.log_time
        times[channel.topic].append(message.log_time)
    period = sc.log_every * sc.step
    n_full = math.floor((sc.stop_time - sc.start_time) / period + 1e-9)
    expected = [round((sc.start_time + k * period) * 1e9) for k in range(n_full + 1)]
    if expected[-1] != round(sc.stop_time * 1e9):
        expected.append(round(sc.stop_time * 1e9))
    for topic in SAMPLE_TOPICS:
        assert times[topic] == expected, topic
    assert times["/robot/scene"][0] == 0 and len(times["/robot/scene"]) >= math.floor(sc.stop_time)


def test_time_origin_wall_shifts_every_timestamp(
    short_log: tuple[Path, Path], robot_fmu: Path, tmp_path: Path
) -> None:
    """--time-origin wall: the same messages, every time plus one wall-clock offset (ns)."""
    path, scen = short_log
    before = time.time_ns()
    out = tmp_path / "wall.mcap"
    run_scenario(load_scenario(scen, fmu=robot_fmu), out, handle_signals=False, time_origin="wall")
    sim = [(c.topic, m.log_time, _stamp_ns(d)) for _, c, m, d in read_all(path)]
    wall = [(c.topic, m.log_time, _stamp_ns(d)) for _, c, m, d in read_all(out)]
    assert [t for t, _, _ in wall] == [t for t, _, _ in sim]
    offset = wall[0][1] - sim[0][1]
    assert before <= offset <= time.time_ns()
    for (_, t_sim, st_sim), (_, t_wall, st_wall) in zip(sim, wall, strict=True):
        assert t_wall == t_sim + offset and st_wall == [s + offset for s in st_sim]
    assert str(offset) in summarize(out).metadata["run"]["time"]
    with pytest.raises(ScenarioError, match="time-origin"):
        run_scenario(load_scenario(scen, fmu=robot_fmu), out, time_origin="utc")
    with pytest.raises(ScenarioError, match="realtime"):
        run_scenario(load_scenario(scen, fmu=robot_fmu), out, realtime=-1.0)


def test_quaternions_are_unit_and_frames_follow_the_state(short_log: tuple[Path, Path]) -> None:
    path, scen = short_log
    p = load_scenario(scen).params
    state_by_t = {m.log_time: d for _, c, m, d in read_all(path) if c.topic == "/robot/state"}
    n = 0
    for _, channel, message, decoded in read_all(path):
        if channel.topic != "/tf":
            continue
        st = state_by_t[message.log_time]
        frames = {tf.child_frame_id: tf for tf in decoded.transforms}
        assert set(frames) == {"base_link", "wheel_1", "wheel_2"}
        for tf in decoded.transforms:
            q = tf.rotation
            assert math.isclose(q.x**2 + q.y**2 + q.z**2 + q.w**2, 1.0, abs_tol=1e-12)
        b = frames["base_link"]
        assert (b.parent_frame_id, b.translation.x, b.translation.y, b.translation.z) == (
            "world",
            st.xA,
            st.yA,
            p.r,
        )
        assert math.isclose(2 * math.atan2(b.rotation.z, b.rotation.w), math.remainder(st.beta, 2 * math.tau))
        w1, w2 = frames["wheel_1"], frames["wheel_2"]
        assert (w1.translation.y, w2.translation.y) == (-p.l1, p.l1)  # wheel 1 is the right wheel
        assert math.isclose(math.cos(st.alpha1 / 2), w1.rotation.w, abs_tol=1e-12)
        n += 1
    assert n > 10


def _independent_run(fmu_path: Path, sc: Any) -> dict[int, dict[str, float]]:
    """The same scenario through a bare fmpy FMU2Slave loop: outputs at every step start."""
    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(str(fmu_path))
    fmu = FMU2Slave(
        guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="t"
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=sc.start_time)
    fmu.enterInitializationMode()
    for name in ("m4",):
        fmu.setReal([vr[name]], [getattr(sc.params, name)])
    fmu.setInteger([vr["rolling_model"]], [ROLLING_CODES[sc.params.rolling_model]])
    for i, s in enumerate(STATE_NAMES):
        fmu.setReal([vr[f"{s}_0"]], [sc.x0[i]])
    fmu.exitInitializationMode()
    src = load_scenario_source(sc)
    names = [v.name for v in OUTPUTS]
    out: dict[int, dict[str, float]] = {}
    for k in range(sc.n_steps):
        t = sc.start_time + k * sc.step
        M1, M2 = src.torques(t, {})
        fmu.setReal([vr["M1"], vr["M2"]], [M1, M2])
        row = dict(zip(names, fmu.getReal([vr[n] for n in names]), strict=True))
        row.update(M1=M1, M2=M2)
        out[round(t * 1e9)] = row
        fmu.doStep(t, sc.step if k < sc.n_steps - 1 else sc.stop_time - t)
    fmu.terminate()
    fmu.freeInstance()
    return out


def load_scenario_source(sc: Any) -> TorqueSource:
    src: TorqueSource = sc.source
    src.start(sc.params, sc.x0, sc.start_time)
    return src


def test_numeric_series_equal_the_fmu_outputs(short_log: tuple[Path, Path], robot_fmu: Path) -> None:
    path, scen = short_log
    sc = load_scenario(scen)
    ref = _independent_run(robot_fmu, load_scenario(scen))
    dyn = Dynamics(sc.params)
    rows: dict[int, dict[str, float]] = defaultdict(dict)
    for _, channel, message, decoded in read_all(path):
        if channel.topic in ("/robot/state", "/robot/torques", "/robot/contact_forces", "/robot/energy"):
            for f in decoded.DESCRIPTOR.fields:
                if f.name != "timestamp":
                    rows[message.log_time][f.name] = getattr(decoded, f.name)
    compared = 0
    for t_ns, row in rows.items():
        if t_ns not in ref:
            continue  # the final sample at stop_time
        r = ref[t_ns]
        for name, value in row.items():
            if name in r:
                assert value == r[name], (t_ns, name)  # same FMU, same inputs: identical bits
        x = [row[s] if s in row else r[s] for s in STATE_NAMES]
        derived = dyn.outputs(x, row["M1"], row["M2"])
        for name in ("T_P", "T_10", "T_20", "lambda1", "lambda2", "E", "alpha1_ddot"):
            assert math.isclose(row[name], derived[name], rel_tol=1e-12, abs_tol=1e-12), name
        assert row["input_power"] == input_power(row["M1"], row["M2"], row["alpha1_dot"], row["alpha2_dot"])
        assert row["rolling_loss_power"] == rolling_loss_power(
            sc.params, row["alpha1_dot"], row["alpha2_dot"]
        )
        compared += 1
    assert compared == len(rows) - 1 > 20
    # the motion really happened: the robot drove the manoeuvre's distance from its start pose
    last = rows[max(rows)]
    assert math.hypot(last["xA"] - 0.5, last["yA"] + 0.25) > 1.5


def test_metadata_and_attachments(short_log: tuple[Path, Path], robot_fmu: Path) -> None:
    path, scen = short_log
    with open(path, "rb") as f:
        reader = make_reader(f)
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        att = {a.name: a for a in reader.iter_attachments()}
    run = meta["run"]
    md = read_model_description(str(robot_fmu))
    assert run["fmu_guid"] == md.guid and run["fmu_name"] == "MaggiRobot"
    assert run["fmu_generation_tool"] == md.generationTool
    assert "LEFT" in run["left_wheel"] and "wheel 2" in run["left_wheel"]
    assert float(run["communication_step"]) == 0.005 and float(run["start_time"]) == 0.0
    for key in ("maggibot_version", "solver", "stop_time", "wall_clock_start", "torques.type"):
        assert run[key], key
    params = meta["parameters"]
    assert float(params["m4"]) == 6.0 and float(params["xA_0"]) == 0.5 and params["rolling_model"] == "paper"
    assert set(params) == {v.name for v in PARAMETERS}
    assert meta["result"]["status"] == "finished"
    with zipfile.ZipFile(robot_fmu) as z:
        assert att["modelDescription.xml"].data == z.read("modelDescription.xml")
    assert att["short.toml"].data == scen.read_bytes()


def test_scene_and_paths(short_log: tuple[Path, Path]) -> None:
    path, scen = short_log
    p = load_scenario(scen).params
    scenes = [d for _, c, _, d in read_all(path) if c.topic == "/robot/scene"]
    ids = {e.id for e in scenes[0].entities}
    assert {"body", "wheel_1", "wheel_2"} <= ids
    wheel = next(e for e in scenes[0].entities if e.id == "wheel_1")
    assert wheel.frame_id == "wheel_1" and wheel.cylinders[0].size.x == 2 * p.r and wheel.cubes  # the spoke
    for e in scenes[0].entities:
        for prim in [*e.cubes, *e.cylinders, *e.spheres]:
            assert prim.color.a == 1.0
    paths = [d for _, c, _, d in read_all(path) if c.topic == "/robot/path"]
    last = {e.id: e for e in paths[-1].entities}
    assert set(last) == {"driven_path", "commanded_path"}
    pts = last["commanded_path"].lines[0].points
    assert (pts[0].x, pts[0].y) == pytest.approx((0.5, -0.25))  # starts at the initial pose
    assert len(last["driven_path"].lines[0].points) > 50
    # the driven path a clear 6 mm above the (narrower) commanded one: no flicker; the points carry no z
    driven, commanded = last["driven_path"].lines[0], last["commanded_path"].lines[0]
    assert driven.pose.position.z - commanded.pose.position.z >= 0.005
    assert driven.thickness > commanded.thickness  # the driven band shows whichever is drawn on top
    assert all(pt.z == 0.0 for pt in [*driven.points, *commanded.points])
    # the wheel labels stand outside the wheels (clear of each other and of the frame label at A)
    labels = [e.texts[0] for e in scenes[0].entities if e.id.endswith("_label")]
    assert len(labels) == 2 and all(abs(t.pose.position.y) > p.l1 + 0.03 for t in labels)


def _scenario(tmp_path: Path, text: str, name: str = "bad") -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


BAD = [
    ("colour = 1\n" + PAPER_SCENARIO, "colour"),
    (PAPER_SCENARIO + "[parameters]\nm4 = -1.0\n", "m4"),
    (PAPER_SCENARIO + "[parameters]\nmass = 3\n", "parameters.mass"),
    (PAPER_SCENARIO + "[initial]\nzA = 3\n", "initial.zA"),
    (PAPER_SCENARIO.replace("step = 0.001", "step = 0"), "simulation.step"),
    (PAPER_SCENARIO.replace("log_rate = 100.0", "log_rate = 33.0"), "simulation.log_rate"),
    (PAPER_SCENARIO.replace('type = "feedforward"', 'type = "rocket"'), "torques.type"),
    (PAPER_SCENARIO.replace("vA = 0.3", 'vA = "fast"'), "torques.manoeuvre.vA"),
    (PAPER_SCENARIO.replace("vA = 0.3", "vA = -0.3"), "vA"),
    (PAPER_SCENARIO.replace("R = 2.0", "radius = 2.0"), "torques.manoeuvre.radius"),
    ('[torques]\ntype = "constant"\nM1 = 0.3\nM2 = 0.3\n', "simulation.stop_time"),
    ('[simulation]\nstop_time = 1.0\n[torques]\ntype = "constant"\nM1 = 0.3\n', "torques.M2"),
    ('[simulation]\nstop_time = 1.0\n[torques]\ntype = "csv"\nfile = "nope.csv"\n', "torques.file"),
    ('[torques]\ntype = "piecewise"\nt = [0.0, 1.0]\nM1 = [0.1, nan]\nM2 = [0, 0]\n', "torques.M1[1]"),
    ('[torques]\ntype = "piecewise"\nt = [1.0, 0.5]\nM1 = [0.1, 0.2]\nM2 = [0, 0]\n', "increasing"),
    ('fmu = "missing.fmu"\n' + PAPER_SCENARIO, "fmu"),
    ("[simulation\n", "not valid TOML"),
]


@pytest.mark.parametrize(("text", "key"), BAD)
def test_bad_scenarios_name_the_key_and_leave_no_log(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, key: str
) -> None:
    path = _scenario(tmp_path, text)
    with pytest.raises(ScenarioError, match=None) as err:
        load_scenario(path)
    assert key in str(err.value)
    out = tmp_path / "out" / "bad.mcap"
    assert main(["simulate", str(path), "--out", str(out), "--quiet"]) == 2
    msg = capsys.readouterr().err.strip()
    assert key in msg and msg.count("\n") == 0 and "Traceback" not in msg
    assert not (tmp_path / "out").exists()


class _NaNAfter(TorqueSource):
    """Test source through the extension point: fine torques, then NaN from t_bad on."""

    def __init__(self, t_bad: float) -> None:
        self.t_bad = t_bad

    def torques(self, t: float, outputs: Mapping[str, float]) -> tuple[float, float]:
        assert set(outputs) == {v.name for v in OUTPUTS}  # needs_outputs: the FMU's outputs by name
        return (math.nan, 0.3) if t >= self.t_bad else (0.35, 0.35)


def _nan_factory(cfg: Config, ctx: SourceContext) -> TorqueSource:
    return _NaNAfter(cfg.number("t_bad", rule="positive"))


def test_failed_run_is_not_left_as_a_good_log(tmp_path: Path, robot_fmu: Path) -> None:
    register_source("test_nan", _nan_factory, "test only")
    out = tmp_path / "run.mcap"
    out.write_bytes(b"an old log of a previous run")
    text = '[simulation]\nstop_time = 2.0\nstep = 0.01\n[torques]\ntype = "test_nan"\nt_bad = 0.5\n'
    sc = load_scenario(_scenario(tmp_path, text, "nan"), fmu=robot_fmu)
    with pytest.raises(RunError, match="M1=nan") as err:
        run_scenario(sc, out)
    failed = tmp_path / "run.failed.mcap"
    assert err.value.log_path == failed and failed.is_file()
    assert out.read_bytes() == b"an old log of a previous run"  # a failed rerun keeps the old log
    assert not (tmp_path / "run.mcap.partial").exists()
    s = summarize(failed)
    assert s.complete and s.metadata["result"]["status"] == "failed"
    logs = [d for _, c, _, d in read_all(failed) if c.topic == "/log"]
    assert "M1=nan" in logs[-1].message and logs[-1].level == logs[-1].ERROR
    assert s.end_ns == round(0.5 * 1e9)


def _spawn(scen: Path, out: Path, fmu: Path, *extra: str) -> subprocess.Popen[bytes]:
    return spawn_simulate(scen, out, fmu, *extra)


def _wait_for(path: Path, size: int, proc: subprocess.Popen[bytes], timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if path.exists() and path.stat().st_size >= size:
            return
        if proc.poll() is not None:
            raise AssertionError(f"simulate ended early: {proc.communicate()}")
        time.sleep(0.05)
    proc.kill()
    raise AssertionError(f"{path} did not reach {size} bytes")


def _wait_until_stable(path: Path, quiet: float = 0.5, timeout: float = 30.0) -> None:
    end = time.monotonic() + timeout
    size, since = -1, time.monotonic()
    while time.monotonic() < end:
        now = path.stat().st_size
        if now != size:
            size, since = now, time.monotonic()
        elif time.monotonic() - since >= quiet:
            return
        time.sleep(0.05)
    raise AssertionError(f"{path} kept growing")


LONG = (
    '[simulation]\nstop_time = 600.0\nstep = 0.001\n[parameters]\nrolling_model = "smooth"\n'
    '[torques]\ntype = "constant"\nM1 = 0.33\nM2 = 0.33\n'
)


def _sample_messages(path: Path, t_max_ns: int) -> dict[tuple[str, int], bytes]:
    return {
        (c.topic, m.log_time): m.data
        for _, c, m, _ in read_all(path)
        if c.topic in SAMPLE_TOPICS and m.log_time <= t_max_ns
    }


def test_killed_writer_salvages_every_flushed_message(tmp_path: Path, robot_fmu: Path) -> None:
    scen = _scenario(tmp_path, LONG, "long")
    out = tmp_path / "long.mcap"
    partial = tmp_path / "long.mcap.partial"
    proc = _spawn(scen, out, robot_fmu, "--flush-every", "0.05", "--quiet")
    _wait_for(partial, 150_000, proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    _wait_until_stable(partial)  # the writer process saves what reached it, then exits
    assert not out.exists()
    raw = summarize(partial)
    assert not raw.complete
    fixed = tmp_path / "fixed.mcap"
    assert main(["inspect", str(partial), "--salvage", str(fixed)]) == 0
    s = summarize(fixed)
    assert s.complete and "run" in s.metadata and "parameters" in s.metadata and "salvage" in s.metadata
    assert {a[0] for a in s.attachments} == {"modelDescription.xml", "long.toml"}
    # every sample up to the last one is complete on every topic, with no gap
    by_topic: dict[str, list[int]] = defaultdict(list)
    for _, c, m, _ in read_all(fixed):
        by_topic[c.topic].append(m.log_time)
    t_last = by_topic["/robot/state"][-1]
    period = round(0.01 * 1e9)
    assert t_last > 20 * period
    for topic in SAMPLE_TOPICS:
        assert by_topic[topic] == list(range(0, t_last + 1, period)), topic
    assert s.message_count == raw.message_count  # all the readable (flushed) records were kept
    # the salvaged samples are the very messages a clean run writes up to that time
    clean = tmp_path / "clean.mcap"
    short = LONG.replace("stop_time = 600.0", f"stop_time = {t_last * 1e-9 + 0.05:.2f}")
    sc = load_scenario(_scenario(tmp_path, short, "clean"), fmu=robot_fmu)
    run_scenario(sc, clean)
    assert _sample_messages(fixed, t_last) == _sample_messages(clean, t_last)


def test_sigterm_and_sigint_finish_the_file_cleanly(tmp_path: Path, robot_fmu: Path) -> None:
    scen = _scenario(tmp_path, LONG, "long")
    for sig, code in ((signal.SIGTERM, 143), (signal.SIGINT, 130)):
        out = tmp_path / f"{sig.name}.mcap"
        proc = _spawn(scen, out, robot_fmu, "--flush-every", "0.1", "--quiet")
        _wait_for(out.with_name(out.name + ".partial"), 60_000, proc)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == code, err
        assert b"interrupted by " + sig.name.encode() in err
        s = summarize(out)
        assert s.complete and s.metadata["result"]["status"] == "interrupted"
        logs = [d.message for _, c, _, d in read_all(out) if c.topic == "/log"]
        assert any(f"interrupted by {sig.name}" in m for m in logs) and logs[-1].startswith("finish:")
        t_end = float(s.metadata["result"]["t_end"])
        assert 0 < t_end < 600 and s.end_ns == round(t_end * 1e9)


def test_inspect_prints_summary(short_log: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    path, _ = short_log
    assert main(["inspect", str(path)]) == 0
    text = capsys.readouterr().out
    assert "status:    complete" in text and "/robot/contact_forces" in text and "maggibot.Torques" in text
    assert "metadata parameters:" in text and "modelDescription.xml" in text
    assert main(["inspect", str(path.with_name("nope.mcap"))]) == 2
    garbage = path.with_name("garbage.mcap")
    garbage.write_bytes(b"not an mcap file at all")
    assert main(["inspect", str(garbage)]) == 2  # not MCAP: refused, not "unfinished"
    assert "not an MCAP file" in capsys.readouterr().err
    with pytest.raises(LogError, match="not an MCAP file"):
        salvage(garbage, path.with_name("g2.mcap"))
    assert not path.with_name("g2.mcap").exists()


@pytest.mark.parametrize("name", ["paper", "constant_torque", "piecewise_turn", "csv_torques", "controller"])
def test_examples_run(name: str, tmp_path: Path, robot_fmu: Path) -> None:
    out = tmp_path / f"{name}.mcap"
    assert (
        main(
            [
                "simulate",
                str(EXAMPLES / f"{name}.toml"),
                "--out",
                str(out),
                "--fmu",
                str(robot_fmu),
                "--quiet",
            ]
        )
        == 0
    )
    s = summarize(out)
    assert s.complete and s.metadata["result"]["status"] == "finished"
    assert all(s.topics[t][1] > 10 for t in SAMPLE_TOPICS)
    assert int(s.metadata["result"]["samples"]) == s.topics["/robot/pose"][1]
    paths = [d for _, c, _, d in read_all(out) if c.topic == "/robot/path"]
    assert paths and all(d.entities for d in paths)  # no empty update (at t = 0 without a commanded path)


def test_paper_example_is_the_default_scenario() -> None:
    assert (EXAMPLES / "paper.toml").read_text() == PAPER_SCENARIO


def test_committed_proto_matches_the_runtime_schema() -> None:
    assert logschema.PROTO_PATH.read_text() == logschema.proto_source()
    for name, (_, fields) in logschema.MESSAGES.items():
        desc = getattr(logschema, name).DESCRIPTOR
        assert [f.name for f in desc.fields] == ["timestamp", *(f.name for f in fields)]


def test_contact_forces_fields_keep_their_numbers() -> None:
    """New fields are appended: a log written before mu_req existed still decodes the same."""
    fields = logschema.ContactForces.DESCRIPTOR.fields_by_name
    old = ("timestamp", "T_P", "T_10", "T_20", "lambda1", "lambda2")
    assert [fields[n].number for n in old] == [1, 2, 3, 4, 5, 6]
    new = ("mu_req1", "mu_req2", "slip_margin1", "slip_margin2")
    assert [fields[n].number for n in new] == [7, 8, 9, 10]


def test_layout_plots_address_logged_fields() -> None:
    layout = json.loads((EXAMPLES / "foxglove_layout.json").read_text())
    cfg = layout["configById"]
    three_d = next(v for k, v in cfg.items() if k.startswith("3D!"))
    assert three_d["followTf"] == "base_link"
    plotted = set()
    for key, panel in cfg.items():
        if not key.startswith("Plot!"):
            continue
        for entry in panel["paths"]:
            topic, field = entry["value"].split(".", 1)
            assert topic in TOPICS, entry
            assert field in TOPICS[topic].DESCRIPTOR.fields_by_name, entry
            plotted.add(entry["value"])
    needed_paths = ("/robot/torques.M1", "/robot/state.vA", "/robot/contact_forces.T_P")
    for needed in (*needed_paths, "/robot/contact_forces.mu_req1", "/robot/contact_forces.mu_req2"):
        assert needed in plotted

    def leaves(node: Any) -> list[str]:
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert set(leaves(layout["layout"])) == set(cfg)


def test_layout_panels_carry_titles_and_current_3d_keys() -> None:
    """The panel-title keys the apps read (a "title" in the config is ignored: every plot shows "Plot")."""
    cfg = json.loads((EXAMPLES / "foxglove_layout.json").read_text())["configById"]
    for key, panel in cfg.items():
        assert "title" not in panel, key
        assert panel["foxglovePanelTitle"] == panel["lichtblickPanelTitle"] != "", key
        if key.startswith("Plot!"):
            assert "[" in panel["foxglovePanelTitle"], key  # the unit
    transforms = next(v for k, v in cfg.items() if k.startswith("3D!"))["scene"]["transforms"]
    # Lichtblick reads axisScale, Foxglove axisSize
    assert transforms["axisScale"] == transforms["axisSize"] > 0


def test_no_logging_runs_the_same_loop(robot_fmu: Path, tmp_path: Path) -> None:
    sc = load_scenario(_scenario(tmp_path, SHORT_PAPER, "s"), fmu=robot_fmu)
    a = run_scenario(sc, None)
    b = run_scenario(sc, tmp_path / "s.mcap")
    assert a.path is None and a.steps == b.steps == sc.n_steps
    assert [a.final[s] for s in STATE_NAMES] == [b.final[s] for s in STATE_NAMES]  # logging changes nothing
    assert os.path.getsize(tmp_path / "s.mcap") > 0


def test_fmu_refusal_reaches_the_log_and_the_user(
    tmp_path: Path, robot_fmu: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = (
        '[simulation]\nstop_time = 1.0\nstep = 0.01\n[torques]\ntype = "piecewise"\n'
        "t = [0.0, 0.5]\nM1 = [0.3, 1e305]\nM2 = [0.3, -1e305]\n"
    )
    out = tmp_path / "huge.mcap"
    assert (
        main(["simulate", str(_scenario(tmp_path, text, "huge")), "--out", str(out), "--fmu", str(robot_fmu)])
        == 2
    )
    err = capsys.readouterr().err
    assert "t=0.5 s" in err and "non-finite" in err and "huge.failed.mcap" in err
    assert not out.exists()
    logs = [(m.log_time, d) for _, c, m, d in read_all(tmp_path / "huge.failed.mcap") if c.topic == "/log"]
    # the huge torques first make the wheels slip (a warning), then the state overflows (an error)
    fmu_lines = [d for _, d in logs if d.name == "fmu" and d.level >= d.ERROR]
    assert fmu_lines and "non-finite" in fmu_lines[0].message
    assert logs[-1][0] == round(0.5e9)


def test_writer_process_and_in_process_write_the_same_messages(robot_fmu: Path, tmp_path: Path) -> None:
    sc = load_scenario(_scenario(tmp_path, SHORT_PAPER, "s"), fmu=robot_fmu)
    a = run_scenario(sc, tmp_path / "proc.mcap", log_process=True)
    b = run_scenario(
        load_scenario(_scenario(tmp_path, SHORT_PAPER, "s"), fmu=robot_fmu),
        tmp_path / "inline.mcap",
        log_process=False,
    )
    assert a.counts == b.counts and a.samples == b.samples > 100

    def payload(path: Path) -> list[tuple[str, int, bytes]]:
        return [(c.topic, m.log_time, m.data) for _, c, m, _ in read_all(path) if c.topic != "/log"]

    assert payload(tmp_path / "proc.mcap") == payload(tmp_path / "inline.mcap")
