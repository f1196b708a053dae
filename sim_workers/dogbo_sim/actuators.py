"""ATRIAS' four series-elastic actuators (motors a0, b0, a1, b1), modelled per leg phase.

Every motor's torque is limited by the torque limit and by its torque-speed line (torque that would
drive the output faster fades to zero at the speed limit).

Stance leg: a torque loop. The commanded output torque passes through a first-order lag whose time
constant comes from the SEA (``RobotParams.torque_time_constant``: 3x faster than the spring-rotor
resonance sqrt(k / J_reflected), about 11 ms at 3500 N m/rad), and pybullet applies it as joint torque.

Swing leg: the rotor drives the leg. A swinging leg (2.3 kg) is light next to its motors' reflected
rotor inertia (3.75 kg m^2 each at the output), so the rotors set how fast it can move: we integrate
each rotor, J_eff * accel = motor torque, and make the leg follow it with pybullet's position motor
(an implicit constraint, stable at 1 kHz where adding 3.75 kg m^2 as explicit torque would not be).
The trunk feels only the leg's own reaction, as on the robot, where the gearbox passes the rotor's
reflected inertia to the output and not to the stator.

Why not explicit springs everywhere: we tried four rotor states behind 3500 N m/rad springs; with the
paper's open-loop Jacobian-transpose stance forces, the 5 Hz spring-rotor mode let the forces ring and
the walking speed drifted by +-0.5 m/s over a few steps.
"""

from __future__ import annotations

from dogbo_sim.robot_model import REFLECTED_ROTOR_INERTIA, RobotParams

SWING_LEG_INERTIA = 0.3  # the leg's own share about the hip, added to the rotor's, kg m^2


class Actuators:
    def __init__(self, params: RobotParams, dt: float) -> None:
        self.limit = params.torque_limit
        self.speed_limit = params.motor_speed_limit
        self.alpha = dt / (params.torque_time_constant + dt)
        self.dt = dt
        self.inertia = REFLECTED_ROTOR_INERTIA + SWING_LEG_INERTIA
        self.torque = [0.0, 0.0, 0.0, 0.0]  # motor output torques this tick
        self.rotor = [0.0, 0.0, 0.0, 0.0]  # swing-leg rotor angles (motor space)
        self.rotor_rate = [0.0, 0.0, 0.0, 0.0]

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

    def step(self, cmd: list[float], stance: int, motor_rates: list[float]) -> None:
        """Advance one tick: stance motors through the torque loop, swing rotors by their dynamics."""
        for i in range(4):
            if i // 2 == stance:
                u = self._saturate(cmd[i], motor_rates[i])
                self.torque[i] += self.alpha * (u - self.torque[i])
            else:
                w = self.rotor_rate[i]
                u = self._saturate(cmd[i], w)
                self.torque[i] = u
                w += self.dt * u / self.inertia
                self.rotor_rate[i] = w
                self.rotor[i] += self.dt * w
