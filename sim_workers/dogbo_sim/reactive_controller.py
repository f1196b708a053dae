"""The reactive stepping controller of the paper (section IV-B), as the authors implemented it.

Stance: desired ground reaction forces
    F_z = K_pz (z_des - z) - K_dz zdot + m g                    (at least 0.2 m g)
    F_x = K_pt (theta_des - theta) - K_dt thetadot + F_z d / h  (|F_x| <= 0.5 F_z)
mapped to joint torques through the leg's Jacobian transpose (the legs are light, so this is the
leg's inverse dynamics up to a few percent). Swing: a quintic from the lift-off foot state to the
foot placement
    x_p = k (v - v_tgt) + C d + 0.5 v max(T, 0.2)              (clipped to +-0.45 m)
(updated every tick for the first XP_FREEZE_FRACTION = 30% of the swing, then held)
ending at rest relative to the ground (ground-speed matching) and slightly below it, tracked with a
stiff PD in motor space. No double stance: the swing leg becomes the stance leg at touch-down and the
other leg lifts at once. With our sign convention (pitch forward positive) the torso gains are negative,
as in the authors' code.

Compiled by Cython with ``reactive_controller.pxd`` (C doubles and ints, C-level calls into the
kinematics); it runs the same uncompiled.
"""

from __future__ import annotations

from dataclasses import dataclass

from cython.cimports.dogbo_sim import leg_kinematics as kin
from cython.cimports.libc.math import cos, pow, sin

from dogbo_sim.robot_model import GRAVITY, RobotParams

SWING_KP = 2500.0  # motor-space swing PD, N m/rad
SWING_KD = 145.0
SWING_APEX = 0.15  # foot apex above the ground, m
FIRST_STEP_APEX = 0.20
SWING_END_DEPTH = 0.03  # the swing target ends this far below the ground so touch-down happens
FOOT_PLACEMENT_LIMIT = 0.45
MIN_FEEDFORWARD_SWING_TIME = 0.2
VELOCITY_WINDOW_TICKS = 30  # v is averaged over the last 30 ms
TOUCHDOWN_LOAD = 0.3  # body weights
# x_p is recomputed every tick for the first 30% of the swing time, then held: "retarget the landing
# until this fraction of the swing, then commit". A swing leg with 3.75 kg m^2 of reflected rotor
# inertia behind a ~4 Hz position loop cannot follow a target that still moves late in the swing. The
# fraction is our design choice, not a measured constant: the paper does not say when x_p is frozen (the
# authors' offline swing_trajectory_generator.m plans the whole swing once, from the lift-off state).
# It sets how forgiving the controller is. On the 5-D Sobol landscape (5 s at 0.5 m/s, 512 points,
# earlier defaults) about 51% of points walked when held from the apex (0.5), about 30% at 0.3 (paper:
# 27.6%) and about 20% at lift-off (0.0), where no hand-tuned default tracked the 5-D speed profile.
# We picked 0.3 and re-tuned the defaults in spaces.py for it; see BENCHMARKS.md for the current figures.
XP_FREEZE_FRACTION = 0.3


@dataclass(frozen=True)
class RaibertGains:
    k: float
    T: float
    C: float
    K_pt: float
    K_dt: float
    theta_des: float
    z_des: float
    K_pz: float
    K_dz: float


def _quintic(x0: float, v0: float, x1: float, v1: float, duration: float, t: float) -> tuple[float, float]:
    """Position and velocity at time t of the quintic with the given end states and zero end
    accelerations."""
    if t >= duration:
        return x1 + v1 * (t - duration), v1
    T = duration
    dx = x1 - x0
    c3 = (20 * dx - (8 * v1 + 12 * v0) * T) / (2 * pow(T, 3.0))
    c4 = (-30 * dx + (14 * v1 + 16 * v0) * T) / (2 * pow(T, 4.0))
    c5 = (12 * dx - 6 * (v1 + v0) * T) / (2 * pow(T, 5.0))
    # pow, as CPython's float ** does, so the compiled build rounds alike.
    pos = x0 + v0 * t + c3 * pow(t, 3.0) + c4 * pow(t, 4.0) + c5 * pow(t, 5.0)
    vel = v0 + 3 * c3 * pow(t, 2.0) + 4 * c4 * pow(t, 3.0) + 5 * c5 * pow(t, 4.0)
    return pos, vel


def _smoothstep(u: float) -> tuple[float, float]:
    """3u^2 - 2u^3 on [0, 1] and its derivative."""
    u = min(max(u, 0.0), 1.0)
    return u * u * (3 - 2 * u), 6 * u * (1 - u)


class ReactiveController:
    """Holds the stepping state; ``control`` maps one tick's measurements to four motor torques."""

    def __init__(self, gains: RaibertGains, dt: float, initial_stance: int = 1) -> None:
        nominal = RobotParams()
        self.g = gains
        self.k, self.T, self.C = gains.k, gains.T, gains.C  # the gains again, as C doubles when compiled
        self.K_pt, self.K_dt, self.theta_des = gains.K_pt, gains.K_dt, gains.theta_des
        self.z_des, self.K_pz, self.K_dz = gains.z_des, gains.K_pz, gains.K_dz
        self.dt = dt
        self.mass = nominal.moving_mass  # the controller's model is always the nominal robot
        self.com_offset = nominal.com_above_hip
        self.weight = self.mass * GRAVITY
        self.stance = initial_stance
        self.swing_start_time = 0.0
        # swing foot state at lift-off, relative to the hip
        self.swing_start_x = self.swing_start_z = self.swing_start_vx = self.swing_start_vz = 0.0
        # this tick's leg angles (absolute, see leg_kinematics) and their rates, per leg
        self._a, self._b, self._ad, self._bd = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
        self.swing_lifted = False
        self.first_step = True
        self.target_speed = 0.0
        self._x_hist = [0.0] * 30  # VELOCITY_WINDOW_TICKS (a literal: the compiled build holds it in a C array)
        self._hist_i = 0
        self._hist_filled = False
        self._pending_liftoff = True
        self._xp = 0.0  # foot placement, held from XP_FREEZE_FRACTION of the swing on
        self._has_xp = False

    def control(
        self,
        t: float,
        q: list[float],
        qd: list[float],
        foot_loads: tuple[float, float],
        ground_z: float,
    ) -> tuple[list[float], bool]:
        """One control tick.

        ``q`` and ``qd`` are the seven joint positions and rates (x, z, pitch, hip0, knee0, hip1,
        knee1), ``foot_loads`` the measured normal load on each foot (N), ``ground_z`` the foot
        centre's height when standing on the ground. Returns motor torques (a0, b0, a1, b1) and whether
        a touch-down happened on this tick.
        """
        x, z, th = q[0], q[1], q[2]
        xd, zd, thd = qd[0], qd[1], qd[2]
        s_th, c_th = sin(th), cos(th)
        xc = x + self.com_offset * s_th
        zc = z + self.com_offset * c_th
        zcd = zd - self.com_offset * s_th * thd
        v = self._forward_speed(xc, xd, c_th, thd)
        self._read_legs(q, qd, th, thd)

        elapsed = t - self.swing_start_time
        swing_time = self.T * (0.5 if self.first_step else 1.0)
        touchdown = self._switch_at_touchdown(t, foot_loads[1 - self.stance], v, elapsed, swing_time)
        if touchdown:
            elapsed = 0.0
            swing_time = self.T
        sw = 1 - self.stance

        torques = [0.0, 0.0, 0.0, 0.0]
        tau_a, tau_b, d = self._stance_torques(x, z, th, thd, xc, zc, zcd)
        torques[2 * self.stance] = tau_a
        torques[2 * self.stance + 1] = tau_b
        xp = self._foot_placement(v, d, elapsed, swing_time)
        xp += self.com_offset * s_th  # placement is relative to the CoM; the legs hang from the hip
        tau_a, tau_b = self._swing_torques(sw, xp, v, z, zd, elapsed, swing_time, ground_z)
        torques[2 * sw] = tau_a
        torques[2 * sw + 1] = tau_b
        return torques, touchdown

    def _forward_speed(self, xc: float, xd: float, c_th: float, thd: float) -> float:
        """Forward speed, averaged over the last 30 ms of CoM positions (the CoM's own speed until 30 ms are
        in)."""
        i = self._hist_i
        old = self._x_hist[i]
        self._x_hist[i] = xc
        self._hist_i = (i + 1) % VELOCITY_WINDOW_TICKS
        if not self._hist_filled:
            if self._hist_i == 0:
                self._hist_filled = True
            return xd + self.com_offset * c_th * thd
        return (xc - old) / (VELOCITY_WINDOW_TICKS * self.dt)

    def _read_legs(self, q: list[float], qd: list[float], th: float, thd: float) -> None:
        """This tick's absolute leg angles and their rates, per leg (see leg_kinematics)."""
        for leg in range(2):
            a = q[3 + 2 * leg] - th
            self._a[leg] = a
            self._b[leg] = a + q[4 + 2 * leg]
            ad = qd[3 + 2 * leg] - thd
            self._ad[leg] = ad
            self._bd[leg] = ad + qd[4 + 2 * leg]

    def _switch_at_touchdown(self, t: float, swing_load: float, v: float, elapsed: float, swing_time: float) -> bool:
        """The swing leg's lift-off (the first tick's) and touch-down: at a touch-down the legs switch and the
        other leg lifts at once. Returns whether one happened."""
        touchdown = False
        if self._pending_liftoff:
            self._start_swing(t, 1 - self.stance, v)
        elif swing_load <= 0.0:
            self.swing_lifted = True
        if (
            not self._pending_liftoff
            and swing_load > TOUCHDOWN_LOAD * self.weight
            and (self.swing_lifted or elapsed > swing_time)
        ):
            touchdown = True
            self.stance = 1 - self.stance
            self.first_step = False
            self._start_swing(t, 1 - self.stance, v)
        self._pending_liftoff = False
        return touchdown

    def _stance_torques(self, x: float, z: float, th: float, thd: float, xc: float, zc: float,
                        zcd: float) -> tuple[float, float, float]:
        """The stance leg's motor torques (a, b) for the desired ground reaction forces, through the Jacobian
        transpose, and d, the CoM's lead over the stance foot."""
        a, b = self._a[self.stance], self._b[self.stance]
        fx_rel, fz_rel = kin.foot_position(a, b)
        h = zc - (z + fz_rel)
        d = xc - (x + fx_rel)
        fz = self.K_pz * (self.z_des - zc) - self.K_dz * zcd + self.weight
        fz = max(fz, 0.2 * self.weight)
        fx = self.K_pt * (self.theta_des - th) - self.K_dt * thd + fz * d / max(h, 0.2)
        fx = min(max(fx, -0.5 * fz), 0.5 * fz)
        j11, j12, j21, j22 = kin.jacobian(a, b)
        # Joint torques for (a, b); the hip joint moves both absolute angles, the knee only b. In motor space,
        # motor a drives the thigh, motor b the shin link (tau_hip = ta + tb, tau_knee = tb).
        tau_a_abs = -(j11 * fx + j21 * fz)
        tau_b_abs = -(j12 * fx + j22 * fz)
        return tau_a_abs, tau_b_abs, d

    def _foot_placement(self, v: float, d: float, elapsed: float, swing_time: float) -> float:
        """x_p relative to the CoM: recomputed for the first XP_FREEZE_FRACTION of the swing, then held."""
        t_ff = max(self.T, MIN_FEEDFORWARD_SWING_TIME)
        if elapsed <= XP_FREEZE_FRACTION * swing_time or not self._has_xp:
            xp = self.k * (v - self.target_speed) + self.C * d + 0.5 * v * t_ff
            xp = min(max(xp, -FOOT_PLACEMENT_LIMIT), FOOT_PLACEMENT_LIMIT)
            self._xp = xp
            self._has_xp = True
        return self._xp

    def _swing_torques(self, sw: int, xp: float, v: float, z: float, zd: float, elapsed: float, swing_time: float,
                       ground_z: float) -> tuple[float, float]:
        """The swing leg's motor torques (a, b): a spline target relative to the hip (a quintic to ``xp`` in x,
        up to the apex and down below the ground in z), IK, motor-space PD."""
        a, b, ad, bd = self._a[sw], self._b[sw], self._ad[sw], self._bd[sw]
        px, pvx = _quintic(self.swing_start_x, self.swing_start_vx, xp, -v, swing_time, elapsed)
        apex = FIRST_STEP_APEX if self.first_step else SWING_APEX
        half = swing_time / 2
        lift_z = self.swing_start_z + z  # world height of the foot at lift-off
        if elapsed < half:
            u, du = _smoothstep(elapsed / half)
            fz_world = lift_z + (ground_z + apex - lift_z) * u
            fz_rate = (ground_z + apex - lift_z) * du / half
        else:
            u, du = _smoothstep((elapsed - half) / half)
            end = ground_z - SWING_END_DEPTH
            fz_world = ground_z + apex + (end - ground_z - apex) * u
            fz_rate = (end - ground_z - apex) * du / half
        pz = fz_world - z
        pvz = fz_rate - zd
        a_des, b_des = kin.inverse(px, pz)
        ad_des, bd_des = kin.angle_rates(a_des, b_des, pvx, pvz)
        # Motor angles are relative to the trunk: m_a = a + pitch, m_b = b + pitch.
        tau_a = SWING_KP * (a_des - a) + SWING_KD * (ad_des - ad)
        tau_b = SWING_KP * (b_des - b) + SWING_KD * (bd_des - bd)
        return tau_a, tau_b

    def _start_swing(self, t: float, leg: int, v: float) -> None:
        """``leg`` lifts off now: its swing starts from where the foot is, at the foot's velocity."""
        a, b, ad, bd = self._a[leg], self._b[leg], self._ad[leg], self._bd[leg]
        px, pz = kin.foot_position(a, b)
        j11, j12, j21, j22 = kin.jacobian(a, b)
        self.swing_start_time = t
        self.swing_start_x, self.swing_start_z = px, pz
        self.swing_start_vx, self.swing_start_vz = j11 * ad + j12 * bd, j21 * ad + j22 * bd
        self.swing_lifted = False
