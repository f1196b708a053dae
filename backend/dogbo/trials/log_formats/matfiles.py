"""MATLAB ``.mat`` logs (what Simulink Real-Time rigs such as ATRIAS' write): v5 through ``scipy.io``, v7.3
(an HDF5 file behind a 512-byte MATLAB header) through ``h5py``; the columns as named arrays or fields of a
struct (``atrias.com_x``), a vector each or a column of a matrix. v7.3 stores arrays column-major, so a
matrix comes out of HDF5 transposed and is turned back to MATLAB's rows by samples.

Only the mapped variables are loaded (a v5 file's top-level variables by name; a v7.3 file's datasets
one by one), and the file is capped at ``robot_logs.MAX_BYTES``.
"""

from __future__ import annotations

import io
from typing import Any, BinaryIO

import numpy as np
from dogbo_sim.gait import GaitLog

from dogbo.core.errors import invalid
from dogbo.trials.log_formats.mapping import DEFAULT_MAPPING, Channel, LogMapping
from dogbo.trials.log_formats.series import Extracted, Series
from dogbo.trials.robot_logs import CONTACTS, REQUIRED

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
_MAX_LISTED = 40


def extract(upload: BinaryIO, version: str, mapping: LogMapping) -> Extracted:
    """The mapped variables, each on the time variable ``t`` (s)."""
    found = Extracted(format=version)
    channels = mapping.channels()
    upload.seek(0)
    try:
        if version == "mat5":
            _read_v5(upload, channels, found)
        else:
            _read_v73(upload, channels, found)
    except Exception as exc:  # scipy and h5py raise many kinds for a damaged file
        if getattr(exc, "http_status", None):
            raise
        raise invalid(f"the .mat file ({version}) cannot be read ({type(exc).__name__}: {exc}); is it truncated? "
                      "Save it again from MATLAB and upload the whole file") from None
    return found


def _read_v5(upload: BinaryIO, channels: dict[str, Channel], found: Extracted) -> None:
    import scipy.io

    top = {str(ch.variable).split(".")[0] for ch in channels.values() if ch.variable}
    names = [name for name, _, _ in scipy.io.whosmat(upload)]
    upload.seek(0)
    data = scipy.io.loadmat(upload, variable_names=sorted(top & set(names)), simplify_cells=True)
    found.available = _listing({n: data.get(n) for n in names})

    def get(path: str) -> Any:
        value: Any = data
        for part in path.split("."):
            if not isinstance(value, dict) or part not in value:
                return None
            value = value[part]
        return value

    _columns(channels, found, get, transposed=False)


def _read_v73(upload: BinaryIO, channels: dict[str, Channel], found: Extracted) -> None:
    import h5py

    with h5py.File(upload, "r") as f:
        listed: list[str] = []
        f.visititems(lambda name, obj: listed.append(name.replace("/", ".")) if isinstance(obj, h5py.Dataset)
                     and not name.startswith("#") else None)
        found.available = listed[:_MAX_LISTED]

        def get(path: str) -> Any:
            key = path.replace(".", "/")
            obj = f.get(key)
            return obj[()] if isinstance(obj, h5py.Dataset) else None

        _columns(channels, found, get, transposed=True)


def _columns(channels: dict[str, Channel], found: Extracted, get: Any, transposed: bool) -> None:
    arrays: dict[str, np.ndarray] = {}
    for column, ch in channels.items():
        if ch.variable is None:
            found.missing[column] = f"the log mapping gives {column} no MATLAB variable (map its variable)"
            continue
        raw = get(ch.variable)
        if raw is None:
            found.missing[column] = (f"the .mat file has no variable {ch.variable} (mapped for {column}); its "
                                     f"variables: {', '.join(found.available) or 'none'}")
            continue
        try:
            arrays[column] = _vector(np.asarray(raw), ch, transposed)
        except ValueError as exc:
            found.missing[column] = f"{ch.variable} (mapped for {column}): {exc}"
    if "t" not in arrays:
        if "t" not in found.missing:
            found.missing["t"] = "a .mat log needs its time variable: map t in the study's log mapping"
        for column in (c for c in (*REQUIRED, *CONTACTS) if c in arrays and c != "t"):
            found.missing.setdefault(column, found.missing["t"])
        return
    raw_t = arrays.pop("t")
    t = raw_t * channels["t"].factor
    found.series["t"] = Series(t, raw_t, str(channels["t"].variable), f"time {channels['t'].variable}")  # reported
    for column, values in arrays.items():
        if len(values) != len(t):
            found.missing[column] = (f"{channels[column].variable} (mapped for {column}) has {len(values)} samples, "
                                     f"its time {channels['t'].variable} has {len(t)}")
            continue
        found.series[column] = Series(t, values, str(channels[column].variable), f"time {channels['t'].variable}")


def _vector(a: np.ndarray, ch: Channel, transposed: bool) -> np.ndarray:
    if a.dtype.kind not in "biuf":
        raise ValueError(f"is not numeric (a {a.dtype} array)")
    a = a.astype(np.float64)
    if a.ndim == 2 and transposed:
        a = a.T
    if ch.column is not None:
        if a.ndim != 2 or ch.column >= a.shape[1]:
            raise ValueError(f"has no column {ch.column} (its shape: {a.shape})")
        return a[:, ch.column]
    if a.ndim == 2 and min(a.shape) > 1:
        raise ValueError(f"is a {a.shape[0]}x{a.shape[1]} matrix: give the mapping its column")
    return a.ravel()


def _listing(tree: dict[str, Any], prefix: str = "") -> list[str]:
    out: list[str] = []
    for name, value in tree.items():
        if isinstance(value, dict):
            out += _listing(value, f"{prefix}{name}.")
        else:
            out.append(f"{prefix}{name}")
    return out[:_MAX_LISTED]


def _fields(log: GaitLog) -> dict[str, np.ndarray]:
    cols = {"t": log.t, "com_x": log.com_x, "com_z": log.com_z, "pitch": log.pitch,
            "foot_z_left": log.foot_z[0], "foot_z_right": log.foot_z[1]}
    if log.contact is not None:
        cols |= {"contact_left": log.contact[0], "contact_right": log.contact[1]}
    return {k: np.asarray(v, dtype=np.float64) for k, v in cols.items()}


def write_mat(log: GaitLog, version: str) -> bytes:
    """A simulated run as a struct ``atrias`` of column vectors (``DEFAULT_MAPPING``), v5 or v7.3."""
    struct = DEFAULT_MAPPING.com_x.variable.split(".")[0]  # type: ignore[union-attr]
    fields = _fields(log)
    out = io.BytesIO()
    if version == "mat5":
        import scipy.io

        scipy.io.savemat(out, {struct: {k: v.reshape(-1, 1) for k, v in fields.items()}}, do_compression=False)
        return out.getvalue()
    import h5py

    with h5py.File(out, "w", userblock_size=512) as f:
        group = f.create_group(struct)
        group.attrs["MATLAB_class"] = np.bytes_("struct")
        for name, values in fields.items():
            ds = group.create_dataset(name, data=values.reshape(1, -1))  # MATLAB's N-by-1, column-major
            ds.attrs["MATLAB_class"] = np.bytes_("double")
    data = bytearray(out.getvalue())
    text = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created by: dogbo sim. HDF5 schema 1.00 ."
    data[:128] = text.ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02" + b"IM"
    return bytes(data)
