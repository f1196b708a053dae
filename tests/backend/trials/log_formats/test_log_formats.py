"""The robot's own logs: ROS 2 bags (MCAP, SQLite3) and MATLAB files (v5, v7.3) score as the CSV does.

Tolerance: a bag or ``.mat`` file carries the simulator's float64 values, the CSV rounds them to 5 decimals,
so phi_hw agrees with the CSV's within 0.05 and the cost within 1e-3 (``test_robot_logs`` holds the CSV to
the simulation with the same tolerance); the formats other than the CSV agree with each other within 1e-9.
"""

from __future__ import annotations

import math

import httpx
import numpy as np
import pytest
from dogbo.core.errors import ServiceError
from dogbo.trials.log_formats import FORMATS, detect_format, parse_log, write_log
from dogbo.trials.log_formats.mapping import LogMapping
from dogbo_sim.contract import JobSpec, evaluate, score_log

from tests.backend.trials.log_formats.log_samples import (
    STATE_MAPPING,
    joint_bag,
    mat73,
    mat_without,
    running_trial,
    snapshot,
    state_bag,
)

PHI_TOL, COST_TOL = 0.05, 1e-3


@pytest.fixture(scope="module")
def run():
    return evaluate(JobSpec(space="raibert5d", profile="0.4x10", seconds=6, keep_log=True))


@pytest.fixture(scope="module")
def logs(run) -> dict[str, bytes]:
    return {fmt: write_log(run.log, fmt) for fmt in FORMATS}


@pytest.fixture(scope="module")
def study(server, ready_study) -> int:
    """A hardware study of its own (its mapping is changed here), on the shared study's grid."""
    with server.client() as api:
        return api.create_study({"name": "robot's own logs", "space": "raibert5d", "profile": "0.4x10",
                                 "seconds": 6, "grid_id": ready_study["grid_id"], "trial_budget": 200,
                                 "neighbourhood": 0}).id


def upload(server, trial, data: bytes, name: str = "run.bin") -> httpx.Response:
    return httpx.post(f"{server.url}/api/v1/trials/{trial.id}/result/log", data={"version": str(trial.version)},
                      files={"file": (name, data, "application/octet-stream")},
                      headers={"Authorization": f"Bearer {server.token}"}, timeout=120)


def test_the_format_comes_from_the_content(logs):
    assert {fmt: detect_format(data[:520]) for fmt, data in logs.items()} == {f: f for f in FORMATS}
    assert logs["mcap"][:5] == b"\x89MCAP" and logs["sqlite3"][:16] == b"SQLite format 3\x00"
    assert logs["mat5"][:10] == b"MATLAB 5.0" and logs["mat73"][512:516] == b"\x89HDF"


def test_every_format_reads_the_same_columns(run, logs):
    """Bags and .mat files carry the run's float64 values unchanged (bags through the 1 kHz base)."""
    ref = run.log
    for fmt in ("mcap", "sqlite3", "mat5", "mat73"):
        got, log = parse_log(logs[fmt])
        assert got == fmt and len(log.t) == len(ref.t)
        assert np.allclose(log.t, np.asarray(ref.t) - ref.t[0], atol=1e-9)
        for name in ("com_x", "com_z", "pitch"):
            assert np.allclose(getattr(log, name), getattr(ref, name), atol=1e-12), (fmt, name)
        assert log.contact == ref.contact and np.allclose(log.foot_z, ref.foot_z, atol=1e-12)


def test_round_trip_through_the_server_scores_every_format_like_the_csv(server, study, logs):
    scored = {}
    for fmt in FORMATS:
        t = running_trial(server, study)
        with server.client() as api:
            done = api.post_log(t.id, t.version, logs[fmt], filename=f"run.{fmt}")
        assert done.status == "completed" and done.result_source == "log", fmt
        scored[fmt] = (done.phi_hw, done.cost, done.fell)
        assert (server.data_dir / "robot_logs" / f"trial_{t.id}_v{t.version}{_suffix(fmt)}").read_bytes() == logs[fmt]
    phi_csv, cost_csv, fell_csv = scored["csv"]
    assert fell_csv is False and phi_csv > 0
    for fmt, (phi, cost, fell) in scored.items():
        assert fell is fell_csv
        assert phi == pytest.approx(phi_csv, abs=PHI_TOL), fmt
        assert cost == pytest.approx(cost_csv, abs=COST_TOL), fmt
    for fmt in ("sqlite3", "mat5", "mat73"):  # the same float64 values: the same score, to rounding
        assert scored[fmt][:2] == pytest.approx(scored["mcap"][:2], abs=1e-9), fmt


def _suffix(fmt: str) -> str:
    return {"csv": ".csv", "mcap": ".mcap", "sqlite3": ".db3", "mat5": ".mat", "mat73": ".mat"}[fmt]


def _degrees(run, fmt: str) -> bytes:
    """The run with its pitch logged in degrees (the mapping says rad)."""
    log = run.log.model_copy(update={"pitch": [math.degrees(p) for p in run.log.pitch]})
    return write_log(log, fmt)


BAD = [
    ("mcap", "truncated", lambda run, logs: logs["mcap"][: len(logs["mcap"]) // 2], "is it truncated?"),
    ("sqlite3", "truncated", lambda run, logs: logs["sqlite3"][: len(logs["sqlite3"]) // 2], "is it truncated?"),
    ("mat5", "truncated", lambda run, logs: logs["mat5"][:4000], "is it truncated?"),
    ("mat73", "truncated", lambda run, logs: logs["mat73"][:3000], "is it truncated?"),
    ("mcap", "another robot's joints", lambda run, logs: joint_bag("mcap"),
     "the bag has no topic /atrias/odom (mapped for com_x); its topics: /joint_states (sensor_msgs/msg/JointState)"),
    ("sqlite3", "another robot's joints", lambda run, logs: joint_bag("sqlite3"),
     "the bag has no topic /atrias/odom (mapped for com_x)"),
    ("mat5", "no mapped variable", lambda run, logs: mat_without(run, "mat5", "pitch"),
     "the .mat file has no variable atrias.pitch (mapped for pitch); its variables: atrias.t, atrias.com_x"),
    ("mat73", "no mapped variable", lambda run, logs: mat_without(run, "mat73", "com_z"),
     "the .mat file has no variable atrias.com_z (mapped for com_z)"),
    ("mat73", "no time", lambda run, logs: mat_without(run, "mat73", "t"), "the .mat file has no variable atrias.t"),
    ("mat5", "degrees", lambda run, logs: _degrees(run, "mat5"),
     "read in rad; is it logged in degrees? then set its unit to deg"),
    ("csv", "too short", lambda run, logs: b"t,com_x,com_z,pitch,foot_z_left,foot_z_right\n0,0,1,0,0,0\n",
     "robot log has 1 samples; it needs at least 2"),
]


@pytest.mark.parametrize(("fmt", "case", "make", "message"), BAD, ids=[f"{b[0]}-{b[1]}" for b in BAD])
def test_bad_files_are_refused_and_change_nothing(server, study, run, logs, fmt, case, make, message):
    t = running_trial(server, study)
    data = make(run, logs)
    before = snapshot(server)
    r = upload(server, t, data)
    assert r.status_code == 422, r.text
    assert message in r.json()["error"], r.json()["error"]
    assert snapshot(server) == before
    with server.client() as api:
        assert api.trial(t.id).status == "running"


def test_degrees_mapped_as_radians_name_the_unit(run):
    """Pitch logged in degrees where rad was mapped: its values are beyond a trunk's range once converted."""
    mapping = LogMapping.model_validate(STATE_MAPPING)
    with pytest.raises(ServiceError, match=r"column pitch: 6\.\d+ is outside its physical range -6\.28319 to "
                                           r"6\.28319 \(/atrias/state data\[2\] read in rad; is it "
                                           r"logged in degrees\? then set its unit to deg\)"):
        parse_log(state_bag(run, "sqlite3", math.degrees(1)), mapping)
    degrees = mapping.model_copy(update={"pitch": mapping.pitch.model_copy(update={"unit": "deg"})})
    _, log = parse_log(state_bag(run, "sqlite3", math.degrees(1)), degrees)  # mapped in degrees, it reads
    assert np.allclose(log.pitch, run.log.pitch, atol=1e-12) and log.contact is None


def test_a_bag_at_the_wrong_rate_is_refused_as_the_csv_is(run):
    slow = run.log.model_copy(update={k: getattr(run.log, k)[::10] for k in ("t", "com_x", "com_z", "pitch")} | {
        "foot_z": tuple(f[::10] for f in run.log.foot_z), "contact": tuple(c[::10] for c in run.log.contact)})
    with pytest.raises(ServiceError, match="robot log topic /atrias/odom is sampled at 100 Hz; 200 to 2000 Hz is "
                                           r"needed \(resample it\)"):
        parse_log(write_log(slow, "mcap"))
    with pytest.raises(ServiceError, match=r"robot log time atrias\.t is sampled at 100 Hz"):
        parse_log(write_log(slow, "mat5"))


def test_named_arrays_units_signs_and_matrix_columns_in_a_mat_file(run):
    """A rig's own .mat layout: top-level arrays, time in ms, heights in mm, pitch with backward lean positive,
    and the feet as two columns of one matrix."""
    import io

    import scipy.io

    log = run.log
    arrays = {"time_ms": np.asarray(log.t) * 1000, "x": log.com_x, "height_mm": np.asarray(log.com_z) * 1000,
              "trunk": -np.asarray(log.pitch), "feet": np.column_stack(log.foot_z) * 1000}
    out = io.BytesIO()
    scipy.io.savemat(out, arrays)
    mapping = LogMapping.model_validate({
        "t": {"variable": "time_ms", "unit": "ms"}, "com_x": {"variable": "x", "unit": "m"},
        "com_z": {"variable": "height_mm", "unit": "mm"}, "pitch": {"variable": "trunk", "unit": "rad", "sign": -1},
        "foot_z_left": {"variable": "feet", "column": 0, "unit": "mm"},
        "foot_z_right": {"variable": "feet", "column": 1, "unit": "mm"}})
    _, parsed = parse_log(out.getvalue(), mapping)
    assert np.allclose(parsed.pitch, log.pitch, atol=1e-12) and np.allclose(parsed.com_z, log.com_z, atol=1e-12)
    assert np.allclose(parsed.foot_z[1], log.foot_z[1], atol=1e-12) and parsed.contact is None
    _, hdf5 = parse_log(mat73({k: v for k, v in arrays.items() if k != "feet"} | {
        "feet": np.column_stack(log.foot_z).T * 1000}, struct=None), mapping)  # HDF5 holds MATLAB's transpose
    assert np.allclose(hdf5.foot_z[0], log.foot_z[0], atol=1e-12)
    no_contacts = log.model_copy(update={"contact": None})  # touch-downs from the foot heights, as in the CSV
    assert score_log(parsed, run.spec)[1].phi == pytest.approx(score_log(no_contacts, run.spec)[1].phi, abs=1e-9)


def test_pose_joint_states_and_force_contacts_from_a_bag(run):
    """Another layout: the body as geometry_msgs/PoseStamped at 500 Hz, foot heights as entries of a
    sensor_msgs/JointState by name at 1 kHz, contacts as geometry_msgs/WrenchStamped forces at 1 kHz: the
    topics are resampled onto one 1 kHz base and score like the simulation."""
    import tempfile
    from pathlib import Path

    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    log = run.log

    def header(ns: int):
        return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                                        frame_id="")

    def vec(z: float):
        return T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=z)

    with tempfile.TemporaryDirectory() as tmp:
        with Writer(Path(tmp) / "b", version=9, storage_plugin=StoragePlugin.MCAP) as w:
            pose = w.add_connection("/body", "geometry_msgs/msg/PoseStamped", typestore=store)
            joints = w.add_connection("/joints", "sensor_msgs/msg/JointState", typestore=store)
            forces = [w.add_connection(f"/force/{s}", "geometry_msgs/msg/WrenchStamped", typestore=store)
                      for s in ("l", "r")]
            for i, t in enumerate(log.t):
                ns = 1_800_000_000 * 10**9 + round(t * 1e9)
                if i % 2 == 0 or i == len(log.t) - 1:  # 500 Hz, and the last sample
                    p = T["geometry_msgs/msg/Pose"](
                        position=T["geometry_msgs/msg/Point"](x=log.com_x[i], y=0.0, z=log.com_z[i]),
                        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=math.sin(log.pitch[i] / 2), z=0.0,
                                                                      w=math.cos(log.pitch[i] / 2)))
                    w.write(pose, ns, store.serialize_cdr(T["geometry_msgs/msg/PoseStamped"](header=header(ns), pose=p),
                                                          "geometry_msgs/msg/PoseStamped"))
                js = T["sensor_msgs/msg/JointState"](header=header(ns), name=["knee_r", "foot_r", "foot_l"],
                                                     position=np.array([0.0, log.foot_z[1][i], log.foot_z[0][i]]),
                                                     velocity=np.zeros(3), effort=np.zeros(3))
                w.write(joints, ns, store.serialize_cdr(js, "sensor_msgs/msg/JointState"))
                for side, conn in enumerate(forces):
                    wrench = T["geometry_msgs/msg/Wrench"](force=vec(600.0 * log.contact[side][i]), torque=vec(0.0))
                    w.write(conn, ns, store.serialize_cdr(T["geometry_msgs/msg/WrenchStamped"](
                        header=header(ns), wrench=wrench), "geometry_msgs/msg/WrenchStamped"))
        data = next((Path(tmp) / "b").glob("*.mcap")).read_bytes()
    mapping = LogMapping.model_validate({
        "com_x": {"topic": "/body", "field": "pose.position.x", "unit": "m"},
        "com_z": {"topic": "/body", "field": "pose.position.z", "unit": "m"},
        "pitch": {"topic": "/body", "field": "pose.orientation", "unit": "rad"},
        "foot_z_left": {"topic": "/joints", "field": "position[foot_l]", "unit": "m"},
        "foot_z_right": {"topic": "/joints", "field": "position[foot_r]", "unit": "m"},
        "contact_left": {"topic": "/force/l", "field": "wrench.force.z", "unit": "N", "threshold": 50},
        "contact_right": {"topic": "/force/r", "field": "wrench.force.z", "unit": "N", "threshold": 50}})
    fmt, parsed = parse_log(data, mapping)
    assert fmt == "mcap" and parsed.contact == tuple(c[: len(parsed.t)] for c in log.contact)
    assert np.allclose(parsed.com_x, log.com_x[: len(parsed.t)], atol=1e-4)  # interpolated between 500 Hz poses
    _, dog, costs = score_log(parsed, run.spec)
    assert dog.phi == pytest.approx(run.dog.phi, abs=PHI_TOL) and costs.hardware == pytest.approx(
        run.costs.hardware, abs=COST_TOL)
    wrong = mapping.model_copy(update={"foot_z_left": mapping.foot_z_left.model_copy(update={"field":
                                                                                              "position[left_foot]"})})
    with pytest.raises(ServiceError, match=r"sensor_msgs/msg/JointState on /joints: no joint 'left_foot' \(its "
                                           r"joints: knee_r, foot_r, foot_l\); is it another robot's log\?"):
        parse_log(data, wrong)


def test_dogbo_sim_writes_a_sample_log_in_each_format(run, tmp_path):
    from dogbo.cli.main import app
    from typer.testing import CliRunner

    runner = CliRunner()
    args = ["sim", "--profile", "0.4x10", "--seconds", "6"]
    for name, fmt in (("run.mcap", None), ("run.db3", None), ("run.mat", None), ("run73.mat", "mat73"),
                      ("run.csv", None)):
        out = runner.invoke(app, [*args, "--log", str(tmp_path / name), *(["--format", fmt] if fmt else [])])
        assert out.exit_code == 0, out.output
        got, log = parse_log((tmp_path / name).read_bytes())
        assert got == (fmt or {"mcap": "mcap", "db3": "sqlite3", "mat": "mat5", "csv": "csv"}[name.split(".")[1]])
        assert len(log.t) == len(run.log.t)
    refused = runner.invoke(app, [*args, "--log", str(tmp_path / "run.bag")])
    assert refused.exit_code == 2 and "cannot tell the log format from" in refused.stderr
    assert not (tmp_path / "run.bag").exists()
