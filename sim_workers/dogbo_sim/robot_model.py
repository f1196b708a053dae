"""The planar ATRIAS-on-a-boom model: one parameter set, one generated URDF.

The same URDF is loaded by the simulator and by the 3-D viewer. The chain is
``world -(slider_x)-> carriage -(slider_z)-> boom_mount -(pitch)-> trunk``, then two legs, each a serial
0.5 m thigh + 0.5 m shin (the kinematic equivalent of ATRIAS' 4-bar) ending in a point foot.

Conventions, stated once: x forward along the boom circle, z up. Trunk pitch is a rotation about +y, so a
positive pitch leans the trunk forward. Hip and knee joints turn about -y, so a positive hip angle moves
the foot forward; a positive knee angle bends the knee backward (the shin swings forward of the thigh).
Motor space: motor "a" drives the thigh (angle m_a = q_hip, relative to the trunk) and motor "b" the
shin link (m_b = q_hip + q_knee); leg length is cos((m_b - m_a) / 2) and the absolute leg angle is
(m_a + m_b) / 2 - pitch.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
import stat
import tempfile
from dataclasses import dataclass
from pathlib import Path

from dogbo_sim.variants import ModelVariant

GRAVITY = 9.81
SEGMENT_LENGTH = 0.5  # thigh and shin, m
FOOT_RADIUS = 0.02  # the "point" foot is a small sphere at the shin's end
LEG_LENGTH_MIN = 0.5
LEG_LENGTH_MAX = 0.95
# Knee stops from the leg-length limits: length = cos(q_knee / 2). (The 4-bar's segment-angle limits,
# 25.5-160 deg, allow more; the leg-length stops bind first.)
KNEE_MIN = 2 * math.acos(LEG_LENGTH_MAX)
KNEE_MAX = 2 * math.acos(LEG_LENGTH_MIN)
# Reflected rotor inertia at the output: rotor 1.5e-3 kg m^2 x 50^2.
REFLECTED_ROTOR_INERTIA = 3.75
JOINT_NAMES = ("slider_x", "slider_z", "pitch", "hip_0", "knee_0", "hip_1", "knee_1")
LEG_NAMES = ("left", "right")


@dataclass(frozen=True)
class RobotParams:
    """Physical parameters of the model after a variant is applied."""

    # Mass distribution of the trunk as in the authors' simulator (fn_set_MechParams.m): the torso
    # proper is high (its COM 0.50 m above the hip axis), the two hip motor housings sit at the hip
    # (0.029 m above it), and the boom attaches at the pitch bearing 0.3176 m above the hip. Lumping it
    # all at one COM with the torso's own 2.2 kg m^2 gave the trunk less than half its pitch inertia.
    torso_mass: float = 21.9
    torso_com_height: float = 0.50
    torso_inertia: float = 2.2  # pitch inertia of the torso proper about its own COM, kg m^2
    housing_mass: float = 36.0  # two hip motor housings, rigid with the torso in the sagittal plane
    housing_com_height: float = 0.029
    housing_inertia: float = 0.58  # 2 x 0.29 kg m^2
    boom_mount_height: float = 0.3176  # pitch bearing above the hip axis
    thigh_mass: float = 1.15
    shin_mass: float = 1.19  # 2.34 kg per leg in all
    segment_inertia: float = 0.015
    boom_mass: float = 3.7  # the boom's share that moves with the robot (66.3 - 62.6 kg)
    # The controller's model of the COM: 0.19 m above the hip (paper; the authors' controller uses
    # 0.5 m x m_torso / m_total = 0.193 m). The simulated body's true COM is lower (``true_com_above_hip``).
    com_above_hip: float = 0.19
    sea_stiffness: float = 3500.0
    torque_limit: float = 699.0
    motor_speed_limit: float = 7.88  # rad/s at the output, the torque-speed line's no-load end
    ground_friction: float = 0.85

    @classmethod
    def from_variant(cls, variant: ModelVariant) -> RobotParams:
        base = cls()
        return cls(
            torso_mass=base.torso_mass * variant.torso_mass_scale,
            housing_mass=base.housing_mass * variant.torso_mass_scale,
            torso_inertia=base.torso_inertia * variant.torso_inertia_scale,
            thigh_mass=base.thigh_mass * variant.leg_mass_scale,
            shin_mass=base.shin_mass * variant.leg_mass_scale,
            boom_mass=base.boom_mass * variant.boom_mass_scale,
            sea_stiffness=variant.sea_stiffness,
            torque_limit=variant.torque_limit,
            motor_speed_limit=variant.motor_speed_limit,
            ground_friction=variant.ground_friction,
        )

    @property
    def torque_time_constant(self) -> float:
        """SEA torque-loop time constant: a closed loop 3x faster than sqrt(k / J_reflected)."""
        return 1.0 / (3.0 * math.sqrt(self.sea_stiffness / REFLECTED_ROTOR_INERTIA))

    @property
    def trunk_mass(self) -> float:
        return self.torso_mass + self.housing_mass

    @property
    def leg_mass(self) -> float:
        return self.thigh_mass + self.shin_mass

    @property
    def robot_mass(self) -> float:
        return self.trunk_mass + 2 * self.leg_mass

    @property
    def moving_mass(self) -> float:
        """Everything gravity acts on in the planar model: robot plus the boom's share."""
        return self.robot_mass + self.boom_mass

    @property
    def pitching_mass(self) -> float:
        """Everything that pitches with the trunk link: torso, housings and the boom's share (a point
        mass on the pitch bearing moves exactly as one fixed to the trunk there)."""
        return self.trunk_mass + self.boom_mass

    @property
    def trunk_com_height(self) -> float:
        """COM of the trunk link (torso + housings + boom share) above the hip."""
        moment = (self.torso_mass * self.torso_com_height + self.housing_mass * self.housing_com_height
                  + self.boom_mass * self.boom_mount_height)
        return moment / self.pitching_mass

    @property
    def trunk_inertia(self) -> float:
        """Pitch inertia of the trunk link about its own COM (parallel axis over its three parts)."""
        h = self.trunk_com_height
        return (self.torso_inertia + self.torso_mass * (self.torso_com_height - h) ** 2
                + self.housing_inertia + self.housing_mass * (self.housing_com_height - h) ** 2
                + self.boom_mass * (self.boom_mount_height - h) ** 2)

    @property
    def true_com_above_hip(self) -> float:
        """The simulated body's COM above the hip (boom share included), legs at a nominal 0.75 m
        stance (each leg's COM about 0.37 m below the hip): what the logs report."""
        return (self.pitching_mass * self.trunk_com_height - 2 * self.leg_mass * 0.37) / self.moving_mass


def _inertial(mass: float, z: float, ixx: float, iyy: float, izz: float) -> str:
    return (
        f'<inertial><origin xyz="0 0 {z:.6f}"/><mass value="{mass:.6f}"/>'
        f'<inertia ixx="{ixx:.6f}" iyy="{iyy:.6f}" izz="{izz:.6f}" ixy="0" ixz="0" iyz="0"/></inertial>'
    )


def _cylinder_visual(length: float, radius: float, rgba: str) -> str:
    return (
        f'<visual><origin xyz="0 0 {-length / 2:.4f}"/><geometry><cylinder length="{length}" '
        f'radius="{radius}"/></geometry><material name="m{rgba.replace(" ", "_")}"><color rgba="{rgba}"/>'
        "</material></visual>"
    )


def make_urdf(params: RobotParams) -> str:
    """The URDF text of the model. Self-collision stays off: only the feet and the trunk touch the
    ground (a trunk contact is a fall)."""
    tiny = _inertial(0.01, 0.0, 1e-5, 1e-5, 1e-5)
    h = params.trunk_com_height
    seg_i = params.segment_inertia
    parts = [
        '<?xml version="1.0"?>',
        '<robot name="atrias_planar">',
        f'<link name="world">{tiny}</link>',
        f'<link name="carriage">{tiny}</link>',
        # The boom's moving share rides on the pitch bearing; it is part of the trunk link's mass.
        f'<link name="boom_mount">{tiny}</link>',
        '<link name="trunk">',
        _inertial(params.pitching_mass, h, params.trunk_inertia, params.trunk_inertia, params.trunk_inertia),
        f'<visual><origin xyz="0 0 {h:.4f}"/><geometry><box size="0.22 0.32 0.55"/></geometry>'
        '<material name="trunk"><color rgba="0.25 0.35 0.55 1"/></material></visual>',
        f'<collision><origin xyz="0 0 {h:.4f}"/><geometry><box size="0.22 0.32 0.55"/></geometry></collision>',
        "</link>",
        '<joint name="slider_x" type="prismatic"><parent link="world"/><child link="carriage"/>'
        '<axis xyz="1 0 0"/><limit lower="-1000" upper="1000" effort="0" velocity="100"/></joint>',
        '<joint name="slider_z" type="prismatic"><parent link="carriage"/><child link="boom_mount"/>'
        '<axis xyz="0 0 1"/><limit lower="-1000" upper="1000" effort="0" velocity="100"/></joint>',
        '<joint name="pitch" type="continuous"><parent link="boom_mount"/><child link="trunk"/>'
        '<axis xyz="0 1 0"/></joint>',
    ]
    for leg, side in enumerate((0.09, -0.09)):
        colour = ("0.85 0.45 0.15 1", "0.15 0.65 0.45 1")[leg]
        parts += [
            f'<link name="thigh_{leg}">',
            _inertial(params.thigh_mass, -SEGMENT_LENGTH / 2, seg_i, seg_i, 1e-4),
            _cylinder_visual(SEGMENT_LENGTH, 0.02, colour),
            "</link>",
            f'<link name="shin_{leg}">',
            _inertial(params.shin_mass, -SEGMENT_LENGTH / 2, seg_i, seg_i, 1e-4),
            _cylinder_visual(SEGMENT_LENGTH, 0.015, colour),
            f'<collision><origin xyz="0 0 {-SEGMENT_LENGTH}"/><geometry><sphere radius="{FOOT_RADIUS}"/>'
            "</geometry></collision>",
            "</link>",
            f'<joint name="hip_{leg}" type="continuous"><parent link="trunk"/><child link="thigh_{leg}"/>'
            f'<origin xyz="0 {side} 0"/><axis xyz="0 -1 0"/></joint>',
            f'<joint name="knee_{leg}" type="revolute"><parent link="thigh_{leg}"/><child link="shin_{leg}"/>'
            f'<origin xyz="0 0 {-SEGMENT_LENGTH}"/><axis xyz="0 -1 0"/>'
            f'<limit lower="{KNEE_MIN:.5f}" upper="{KNEE_MAX:.5f}" effort="0" velocity="100"/></joint>',
        ]
    parts.append("</robot>")
    return "\n".join(parts)


class ModelCacheError(RuntimeError):
    """The model cache directory cannot be used safely."""


CACHE_ENV = "DOGBO_MODEL_CACHE"
# Verified model files of this process: (cache dir, params) -> (path, identity of the file when verified).
_verified: dict[tuple[Path, RobotParams], tuple[Path, tuple[int, int, int]]] = {}


def model_cache_dir() -> Path:
    """The private directory of generated URDFs: ``$DOGBO_MODEL_CACHE``, else
    ``$XDG_CACHE_HOME/dogbo/models`` (``~/.cache/dogbo/models``). Created with mode 0o700 and refused if
    another user owns it or others may write to it: pybullet loads whatever file sits there."""
    override = os.environ.get(CACHE_ENV)
    if override:
        path = Path(override).expanduser().absolute()
    else:
        xdg = os.environ.get("XDG_CACHE_HOME", "")
        # The XDG spec says to ignore a relative value.
        base = Path(xdg) if os.path.isabs(xdg) else Path.home() / ".cache"
        path = base / "dogbo" / "models"
    try:
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
    except OSError as exc:
        raise ModelCacheError(f"cannot create the model cache {path}: {exc}; set {CACHE_ENV} to a private "
                              "directory") from exc
    _check_private(path)
    return path


def _check_private(path: Path) -> None:
    st = path.stat()  # follows a symlink: what matters is the directory files land in
    if not stat.S_ISDIR(st.st_mode):
        raise ModelCacheError(f"the model cache {path} is not a directory; set {CACHE_ENV} to a private directory")
    uid = os.getuid() if hasattr(os, "getuid") else None  # no ownership to check on Windows
    if uid is not None and st.st_uid != uid:
        raise ModelCacheError(f"the model cache {path} is owned by uid {st.st_uid}, not by this user (uid {uid}); "
                              f"set {CACHE_ENV} to a directory of your own")
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise ModelCacheError(f"the model cache {path} is writable by others (mode {stat.S_IMODE(st.st_mode):o}); "
                              f"run 'chmod go-w {path}' or set {CACHE_ENV} to a private directory")


def _file_id(st: os.stat_result) -> tuple[int, int, int]:
    return st.st_ino, st.st_size, st.st_mtime_ns


def _verified_id(path: Path, data: bytes) -> tuple[int, int, int] | None:
    """The file's identity if it holds exactly ``data``, else None (missing, truncated, planted)."""
    try:
        with path.open("rb") as f:
            # fstat on the open file: the identity is that of the bytes read, even if the name is replaced.
            if f.read() == data:
                return _file_id(os.fstat(f.fileno()))
    except FileNotFoundError:
        pass
    return None


def _write_atomically(path: Path, data: bytes) -> None:
    """Write under a unique temporary name in the same directory, then rename onto ``path``: a reader
    sees the old file or the whole new one, and racing writers (forked workers) never share a name."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f"{path.stem}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()  # no fsync: a file cut short by a crash fails verification and is rewritten
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def urdf_path(params: RobotParams) -> Path:
    """Write the URDF once per parameter set (pybullet loads from files) and return its path.

    The name carries the text's digest; an existing file is used only if its content is the text, else it
    is rewritten. A file verified by this process is trusted again while its identity is unchanged (one
    stat, no read)."""
    cache_dir = model_cache_dir()
    key = (cache_dir, params)
    known = _verified.get(key)
    if known is not None:
        path, file_id = known
        with contextlib.suppress(FileNotFoundError):
            if _file_id(path.stat()) == file_id:
                return path
    data = make_urdf(params).encode()
    path = cache_dir / f"atrias_{hashlib.sha256(data).hexdigest()[:16]}.urdf"
    file_id = _verified_id(path, data)
    if file_id is None:
        _write_atomically(path, data)
        file_id = _verified_id(path, data)
        if file_id is None:  # replaced in between by a writer of other content: only this user can write here
            raise ModelCacheError(f"{path} changed while it was written; is another program using {cache_dir}?")
    _verified[key] = (path, file_id)
    return path
