"""Kinematics of one serial 0.5 m + 0.5 m leg in the world's x-z plane, relative to the hip.

Angles here are absolute (measured from the downward vertical, positive forward): the thigh at
``a = q_hip - pitch`` and the shin at ``b = a + q_knee``. Scalars on floats: these run every millisecond.

Compiled by Cython with ``leg_kinematics.pxd`` (C doubles, libm's functions, which are CPython's ``math``
ones); it runs the same uncompiled. The leg length takes CPython's ``math.hypot``, whose rounding libm's
``hypot`` does not share, so the compiled and the interpreted module give the same bits.
"""

from __future__ import annotations

import math

from cython.cimports.libc.math import acos, atan2, cos, fabs, sin

from dogbo_sim.robot_model import LEG_LENGTH_MAX, LEG_LENGTH_MIN, SEGMENT_LENGTH

L = SEGMENT_LENGTH
LENGTH_MIN, LENGTH_MAX = LEG_LENGTH_MIN, LEG_LENGTH_MAX


def foot_position(a: float, b: float) -> tuple[float, float]:
    """Foot relative to the hip, (x, z)."""
    return L * (sin(a) + sin(b)), -L * (cos(a) + cos(b))


def jacobian(a: float, b: float) -> tuple[float, float, float, float]:
    """d(foot)/d(a, b) as (dx/da, dx/db, dz/da, dz/db)."""
    return L * cos(a), L * cos(b), L * sin(a), L * sin(b)


def inverse(px: float, pz: float) -> tuple[float, float]:
    """Absolute thigh and shin angles that put the foot at (px, pz) relative to the hip, with the leg
    length clamped to its limits."""
    length = math.hypot(px, pz)
    length = min(max(length, LENGTH_MIN), LENGTH_MAX)
    leg_angle = atan2(px, -pz)
    half_knee = acos(length / (2 * L))
    return leg_angle - half_knee, leg_angle + half_knee


def angle_rates(a: float, b: float, vx: float, vz: float) -> tuple[float, float]:
    """Absolute angle rates that move the foot at (vx, vz) relative to the hip (J^-1 v)."""
    j11, j12, j21, j22 = jacobian(a, b)
    det = j11 * j22 - j12 * j21
    if fabs(det) < 1e-6:
        return 0.0, 0.0
    return (j22 * vx - j12 * vz) / det, (-j21 * vx + j11 * vz) / det
