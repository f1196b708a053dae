"""ROS 2 bags (MCAP or SQLite3 storage) read without a ROS installation.

Why ``rosbags``: one pure-Python package reads and writes both storages (``.mcap`` and ``.db3`` files on their
own, without the bag folder's ``metadata.yaml``) and deserializes the standard message types
(``sensor_msgs/JointState``, ``nav_msgs/Odometry``, ``geometry_msgs/PoseStamped``, ``std_msgs/Float64MultiArray``,
``std_msgs/Bool``, ``geometry_msgs/WrenchStamped``, ...) from its own type store. ``mcap`` with
``mcap-ros2-support`` covers MCAP only, so a SQLite3 bag would need a second reader.

A bag is read message by message from the mapped topics only (an upload is copied to a temporary file, since
the readers take a path): memory grows with the samples kept, eight floats a message, not with the bag.
"""

from __future__ import annotations

import math
import re
import shutil
import tempfile
from array import array
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from dogbo_sim.gait import GaitLog

from dogbo.core.errors import invalid
from dogbo.trials.log_formats.mapping import DEFAULT_MAPPING, LogMapping
from dogbo.trials.log_formats.series import Extracted, Series

SUFFIX = {"mcap": ".mcap", "sqlite3": ".db3"}
_STEP = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[([^\]]+)\])?$")
# The simulated run's bag starts at a fixed wall-clock time, so that the same run writes the same bytes.
SIM_START_NS = 1_700_000_000 * 10**9


def _typestore() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


def extract(upload: BinaryIO, storage: str, mapping: LogMapping) -> Extracted:
    """The mapped topics' fields, each with its messages' times (s from the bag's first message)."""
    from rosbags.rosbag2 import Reader

    found = Extracted(format=storage)
    with tempfile.TemporaryDirectory(prefix="dogbo-bag-") as tmp:
        path = Path(tmp) / f"upload{SUFFIX[storage]}"
        upload.seek(0)
        with path.open("wb") as out:
            shutil.copyfileobj(upload, out)
        try:
            with Reader(path) as reader:
                _read(reader, mapping, found)
        except Exception as exc:  # rosbags raises many kinds for a damaged file (its own, struct, sqlite, ...)
            if getattr(exc, "http_status", None):
                raise
            raise invalid(f"the {storage} bag cannot be read ({type(exc).__name__}: {exc}); is it truncated? "
                          "Upload the whole file once the recording is closed") from None
    return found


def _read(reader: Any, mapping: LogMapping, found: Extracted) -> None:
    store = _typestore()
    topics = {c.topic: c.msgtype for c in reader.connections}
    found.available = [f"{t} ({m})" for t, m in sorted(topics.items())]
    wanted: dict[str, dict[str, str]] = {}  # topic -> column -> field
    for column, ch in mapping.channels().items():
        if column == "t":
            continue
        if ch.topic is None:
            found.missing[column] = f"the log mapping gives {column} no bag topic (map its topic and field)"
        elif ch.topic not in topics:
            found.missing[column] = (f"the bag has no topic {ch.topic} (mapped for {column}); its topics: "
                                     f"{', '.join(found.available) or 'none'}")
        else:
            wanted.setdefault(ch.topic, {})[column] = str(ch.field)
    conns = [c for c in reader.connections if c.topic in wanted]
    values: dict[str, array] = {c: array("d") for fields in wanted.values() for c in fields}
    stamps: dict[str, array] = {t: array("d") for t in wanted}
    broken: set[str] = set()
    origin = reader.start_time
    for conn, bag_ns, raw in reader.messages(connections=conns) if conns else ():  # none: rosbags would read all
        fields = wanted[conn.topic]
        if all(c in broken for c in fields):
            continue
        msg = store.deserialize_cdr(raw, conn.msgtype)
        header = getattr(msg, "header", None)
        ns = header.stamp.sec * 10**9 + header.stamp.nanosec if header is not None else bag_ns
        stamps[conn.topic].append((ns - origin) * 1e-9)
        for column, path in fields.items():
            if column in broken:
                continue
            try:
                values[column].append(field_value(msg, path))
            except LookupError as exc:
                broken.add(column)
                found.missing[column] = f"{conn.msgtype} on {conn.topic}: {exc} (mapped for {column})"
    for topic, fields in wanted.items():
        for column, path in fields.items():
            if column not in broken:
                found.series[column] = Series(np.frombuffer(stamps[topic], dtype=np.float64),
                                              np.frombuffer(values[column], dtype=np.float64),
                                              f"{topic} {path}", f"topic {topic}")


def field_value(msg: Any, path: str) -> float:
    """One number of a message: a dotted path, ``[i]`` an element, ``[name]`` a JointState entry by name;
    a quaternion gives its pitch (rotation about y, forward lean positive)."""
    value = msg
    for part in path.split("."):
        name, index = _STEP.match(part).groups()  # type: ignore[union-attr]  # the mapping checked the path
        if not hasattr(value, name):
            fields = [f for f in getattr(value, "__dataclass_fields__", {}) if f != "__msgtype__"]
            raise LookupError(f"no field {name!r} in {path!r} (there: {', '.join(fields)})")
        value = getattr(value, name)
        if index is not None:
            value = _element(msg, value, name, index)
    if all(hasattr(value, q) for q in ("x", "y", "z", "w")):
        w, x, y, z = value.w, value.x, value.y, value.z
        return math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    try:
        return float(value)
    except (TypeError, ValueError):
        raise LookupError(f"{path!r} is not a number (a {type(value).__name__}); name a number within it") from None


def _element(msg: Any, seq: Any, name: str, index: str) -> Any:
    if index.lstrip("-").isdigit():
        i = int(index)
        if not -len(seq) <= i < len(seq):
            raise LookupError(f"{name} has {len(seq)} elements, no [{i}]")
        return seq[i]
    names = list(getattr(msg, "name", []))  # JointState: position[i] belongs to name[i]
    if index not in names:
        raise LookupError(f"no joint {index!r} (its joints: {', '.join(names) or 'none'}); is it another robot's log?")
    return seq[names.index(index)]


def write_bag(log: GaitLog, storage: str) -> bytes:
    """A simulated run as the robot would record it under ``DEFAULT_MAPPING``: the body on /atrias/odom
    (nav_msgs/Odometry, pitch as the orientation's quaternion), the feet's heights on /atrias/feet
    (std_msgs/Float64MultiArray, [left, right]; no header: the bag's time), the contacts on
    /atrias/contact/left and /right (std_msgs/Bool), each sample at its simulated time."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = _typestore()
    T = store.types
    m = DEFAULT_MAPPING
    plugin = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}[storage]
    layout = T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    covariance = np.zeros(36)
    with tempfile.TemporaryDirectory(prefix="dogbo-bag-") as tmp:
        folder = Path(tmp) / "bag"
        with Writer(folder, version=9, storage_plugin=plugin) as w:
            odom = w.add_connection(str(m.com_x.topic), "nav_msgs/msg/Odometry", typestore=store)
            feet = w.add_connection(str(m.foot_z_left.topic), "std_msgs/msg/Float64MultiArray", typestore=store)
            contacts = [w.add_connection(str(ch.topic), "std_msgs/msg/Bool", typestore=store)
                        for ch in (m.contact_left, m.contact_right) if ch is not None and log.contact is not None]
            for i, t in enumerate(log.t):
                ns = SIM_START_NS + round(t * 1e9)
                stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
                half = log.pitch[i] / 2
                pose = T["geometry_msgs/msg/Pose"](
                    position=T["geometry_msgs/msg/Point"](x=log.com_x[i], y=0.0, z=log.com_z[i]),
                    orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=math.sin(half), z=0.0, w=math.cos(half)))
                twist = T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                                                     angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0))
                msg = T["nav_msgs/msg/Odometry"](
                    header=T["std_msgs/msg/Header"](stamp=stamp, frame_id="odom"), child_frame_id="base_link",
                    pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=covariance),
                    twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=covariance))
                w.write(odom, ns, store.serialize_cdr(msg, "nav_msgs/msg/Odometry"))
                heights = np.array([log.foot_z[0][i], log.foot_z[1][i]])
                w.write(feet, ns, store.serialize_cdr(T["std_msgs/msg/Float64MultiArray"](layout=layout, data=heights),
                                                      "std_msgs/msg/Float64MultiArray"))
                for side, conn in enumerate(contacts):
                    flag = T["std_msgs/msg/Bool"](data=bool(log.contact[side][i]))  # type: ignore[index]
                    w.write(conn, ns, store.serialize_cdr(flag, "std_msgs/msg/Bool"))
        (data_file,) = [p for p in folder.iterdir() if p.suffix == SUFFIX[storage]]
        return data_file.read_bytes()
