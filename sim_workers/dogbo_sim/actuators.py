"""ATRIAS' four series-elastic actuators (motors a0, b0, a1, b1), modelled per leg phase.

Every motor's torque is limited by the torque limit and by its torque-speed line (torque that would
drive the output faster fades to zero at the speed limit).

Stance leg: the SEA itself. Each rotor (3.75 kg m^2 reflected) sits behind the 3500 N m/rad spring
(damping 0.075 sqrt(k 0.5 0.25^2), about 0.8 N m s/rad) and the output torque is the spring's. The rotor
is driven by the authors' SEA torque loop (set_control_params_raibert_id.m): motor torque =
0.75 tau_des + 10 (tau_des - tau_spring) - kd d(tau_spring)/dt, kd = 0.9 * 2 sqrt(10 J / k) (about 16 Hz,
damping 0.86). So the realized torque falls 2% short at DC, lags, and is loaded by the leg's own motion:
the rotor must follow the leg's sweep and compression (J q_ddot / 11 of torque error), and the torque-speed
line applies at the rotor's speed. (The previous model, a first-order 11 ms lag on the command, ignored
the leg's motion; ``torque_time_constant`` is kept for reference.)

Swing leg: the rotor drives the leg. A swinging leg (2.3 kg) is light next to its motors' reflected
rotor inertia (3.75 kg m^2 each at the output), so the rotors set how fast it can move: we integrate
each rotor, J_eff * accel = motor torque, and make the leg follow it with pybullet's position motor
(an implicit constraint, stable at 1 kHz where adding 3.75 kg m^2 as explicit torque would not be).
The trunk feels only the leg's own reaction, as on the robot, where the gearbox passes the rotor's
reflected inertia to the output and not to the stator.

Why not springs in swing too: a light swinging leg behind a 3500 N m/rad spring rings near 40 Hz, which
1 ms explicit steps integrate poorly; an earlier attempt with springs on all four motors and a weaker
inner loop let the forces ring and the walking speed drift. In stance the spring works against the loaded
leg and the authors' well-damped loop, and integrates cleanly.

Compiled by Cython with ``actuators.pxd`` (C doubles); it runs the same uncompiled.
"""

from __future__ import annotations

from dogbo_sim.robot_model import REFLECTED_ROTOR_INERTIA, RobotParams

SWING_LEG_INERTIA = 0.3  # the leg's own share about the hip, added to the rotor's, kg m^2
# The authors' SEA torque loop (stance): feed-forward, proportional and spring-rate gains.
SEA_K_FF = 0.75
SEA_KP = 10.0
SEA_KD = 0.9 * 2 * (SEA_KP / 3500 * REFLECTED_ROTOR_INERTIA) ** 0.5  # s
ROTOR_INERTIA = REFLECTED_ROTOR_INERTIA  # a C double in the compiled build


class Actuators:
    def __init__(self, params: RobotParams, dt: float) -> None:
        self.limit = params.torque_limit
        self.speed_limit = params.motor_speed_limit
        self.dt = dt
        self.k = params.sea_stiffness
        self.b = 0.075 * (params.sea_stiffness * 0.5 * 0.25**2) ** 0.5  # authors' spring damping
        self.inertia = REFLECTED_ROTOR_INERTIA + SWING_LEG_INERTIA
        self.torque = [0.0, 0.0, 0.0, 0.0]  # motor output torques this tick
        self.rotor = [0.0, 0.0, 0.0, 0.0]  # swing-leg rotor angles (motor space)
        self.rotor_rate = [0.0, 0.0, 0.0, 0.0]
        # Torque control on both legs (the VNMC): every motor runs the SEA torque loop, swing or stance.
        self.all_torque = False

    def _saturate(self, u: float, w: float) -> float:
        limit, wmax = self.limit, self.speed_limit
        hi = limit * min(1.0, max(0.0, 1.0 - w / wmax)) if w > 0 else limit
        lo = -limit * min(1.0, max(0.0, 1.0 + w / wmax)) if w < 0 else -limit
        return hi if u > hi else (lo if u < lo else u)

    def start_swing(self, leg: int, motor_angles: list[float], motor_rates: list[float]) -> None:
        """The leg has just lifted off: its rotors start where the leg is."""
        for i in (2 * leg, 2 * leg + 1):
            self.rotor[i] = motor_angles[i]
            self.rotor_rate[i] = motor_rates[i]

    def start_stance(self, leg: int, motor_angles: list[float], motor_rates: list[float]) -> None:
        """The leg has just touched down: its rotors sit where the spring's present torque puts them."""
        for i in (2 * leg, 2 * leg + 1):
            self.rotor[i] = motor_angles[i] + self.torque[i] / self.k
            self.rotor_rate[i] = motor_rates[i]

    def step(self, cmd: list[float], stance: int, motor_angles: list[float], motor_rates: list[float]) -> None:
        """Advance one tick: stance motors through the torque loop, swing rotors by their dynamics."""
        for i in range(4):
            if i // 2 == stance or self.all_torque:
                w = self.rotor_rate[i]
                defl_rate = w - motor_rates[i]
                tau_s = self.k * (self.rotor[i] - motor_angles[i]) + self.b * defl_rate
                u = SEA_K_FF * cmd[i] + SEA_KP * (cmd[i] - tau_s) - SEA_KD * self.k * defl_rate
                u = self._saturate(u, w)
                w += self.dt * (u - tau_s) / ROTOR_INERTIA
                self.rotor_rate[i] = w
                self.rotor[i] += self.dt * w
                self.torque[i] = tau_s
            else:
                w = self.rotor_rate[i]
                u = self._saturate(cmd[i], w)
                self.torque[i] = u
                w += self.dt * u / self.inertia
                self.rotor_rate[i] = w
                self.rotor[i] += self.dt * w
