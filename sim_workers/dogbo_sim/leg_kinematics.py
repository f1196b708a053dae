"""Kinematics of one serial 0.5 m + 0.5 m leg in the world's x-z plane, relative to the hip.

Angles here are absolute (measured from the downward vertical, positive forward): the thigh at
``a = q_hip - pitch`` and the shin at ``b = a + q_knee``. Plain ``math`` on floats: these run every
millisecond and numpy's per-call overhead would dominate.
"""

from __future__ import annotations

import math

from dogbo_sim.robot_model import LEG_LENGTH_MAX, LEG_LENGTH_MIN, SEGMENT_LENGTH

L = SEGMENT_LENGTH


def foot_position(a: float, b: float) -> tuple[float, float]:
    """Foot relative to the hip, (x, z)."""
    return L * (math.sin(a) + math.sin(b)), -L * (math.cos(a) + math.cos(b))


def jacobian(a: float, b: float) -> tuple[float, float, float, float]:
    """d(foot)/d(a, b) as (dx/da, dx/db, dz/da, dz/db)."""
    return L * math.cos(a), L * math.cos(b), L * math.sin(a), L * math.sin(b)


def inverse(px: float, pz: float) -> tuple[float, float]:
    """Absolute thigh and shin angles that put the foot at (px, pz) relative to the hip, with the leg
    length clamped to its limits."""
    length = math.hypot(px, pz)
    length = min(max(length, LEG_LENGTH_MIN), LEG_LENGTH_MAX)
    leg_angle = math.atan2(px, -pz)
    half_knee = math.acos(length / (2 * L))
    return leg_angle - half_knee, leg_angle + half_knee


def angle_rates(a: float, b: float, vx: float, vz: float) -> tuple[float, float]:
    """Absolute angle rates that move the foot at (vx, vz) relative to the hip (J^-1 v)."""
    j11, j12, j21, j22 = jacobian(a, b)
    det = j11 * j22 - j12 * j21
    if abs(det) < 1e-6:
        return 0.0, 0.0
    return (j22 * vx - j12 * vz) / det, (-j21 * vx + j11 * vz) / det
