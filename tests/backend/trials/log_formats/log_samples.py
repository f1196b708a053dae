"""Sample logs for the tests of the robot's own logs: another robot's bag, a .mat file lacking a variable, a
bag of one Float64MultiArray topic, and the trial and database helpers the server tests share."""

from __future__ import annotations

import io
import sqlite3
import tempfile
from pathlib import Path

import numpy as np

TABLES = ("studies", "trials", "audit_log")


def running_trial(server, study_id: int):
    with server.client() as api:
        t = api.add_manual_trial(study_id, [0.5, 0.3, 0.0, -1000, -150])
        return api.start(t.id, api.approve(t.id, t.version).version)


def snapshot(server) -> dict:
    with sqlite3.connect(f"file:{server.data_dir / 'dogbo.sqlite'}?mode=ro", uri=True) as db:
        return {t: db.execute(f"SELECT count(*), coalesce(max(id), 0) FROM {t}").fetchone() for t in TABLES} | {
            "versions": db.execute("SELECT coalesce(sum(version), 0) FROM trials").fetchone(),
            "logs": sorted(p.name for p in (server.data_dir / "robot_logs").glob("*")),
        }


def joint_bag(storage: str) -> bytes:
    """Another robot's bag: its joint states only."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with tempfile.TemporaryDirectory() as tmp:
        with Writer(Path(tmp) / "b", version=9, storage_plugin=plugin) as w:
            conn = w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=store)
            for i in range(500):
                ns = 10**18 + i * 10**6
                msg = T["sensor_msgs/msg/JointState"](
                    header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9,
                                                                                           nanosec=ns % 10**9),
                                                    frame_id=""),
                    name=["l_hip_yaw", "l_knee", "r_hip_yaw", "r_knee"], position=np.zeros(4), velocity=np.zeros(4),
                    effort=np.zeros(4))
                w.write(conn, ns, store.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
        return next((Path(tmp) / "b").glob("*.mcap" if storage == "mcap" else "*.db3")).read_bytes()


def mat_without(run, version: str, drop: str) -> bytes:
    """A .mat file of the run lacking one mapped variable."""
    cols = {"t": run.log.t, "com_x": run.log.com_x, "com_z": run.log.com_z, "pitch": run.log.pitch,
            "foot_z_left": run.log.foot_z[0], "foot_z_right": run.log.foot_z[1]}
    cols.pop(drop)
    if version == "mat5":
        import scipy.io

        out = io.BytesIO()
        scipy.io.savemat(out, {"atrias": {k: np.asarray(v) for k, v in cols.items()}})
        return out.getvalue()
    return mat73(cols)


def mat73(cols: dict, struct: str | None = "atrias") -> bytes:

    import h5py

    out = io.BytesIO()
    with h5py.File(out, "w", userblock_size=512) as f:
        group = f.create_group(struct) if struct else f
        for k, v in cols.items():
            a = np.asarray(v, dtype=float)
            group.create_dataset(k, data=a.reshape(1, -1) if a.ndim == 1 else a)  # HDF5: MATLAB's transpose
    data = bytearray(out.getvalue())
    data[:128] = b"MATLAB 7.3 MAT-file, test".ljust(116) + b"\x00" * 8 + b"\x00\x02IM"
    return bytes(data)


STATE_MAPPING = {f: {"topic": "/atrias/state", "field": f"data[{i}]", "unit": "rad" if f == "pitch" else "m"}
                 for i, f in enumerate(("com_x", "com_z", "pitch", "foot_z_left", "foot_z_right"))}


def state_bag(run, storage: str, pitch_scale: float = 1.0) -> bytes:
    """A robot that logs its state as one std_msgs/Float64MultiArray (no header: the bag's time):
    [com_x, com_z, pitch, foot_z_left, foot_z_right]."""

    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    log = run.log
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    layout = T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    with tempfile.TemporaryDirectory() as tmp:
        with Writer(Path(tmp) / "b", version=9, storage_plugin=plugin) as w:
            conn = w.add_connection("/atrias/state", "std_msgs/msg/Float64MultiArray", typestore=store)
            for i, t in enumerate(log.t):
                row = np.array([log.com_x[i], log.com_z[i], log.pitch[i] * pitch_scale, log.foot_z[0][i],
                                log.foot_z[1][i]])
                w.write(conn, 10**18 + round(t * 1e9), store.serialize_cdr(
                    T["std_msgs/msg/Float64MultiArray"](layout=layout, data=row), "std_msgs/msg/Float64MultiArray"))
        return next((Path(tmp) / "b").glob("*.mcap" if storage == "mcap" else "*.db3")).read_bytes()
