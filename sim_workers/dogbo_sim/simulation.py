"""The pybullet simulation of ATRIAS on a boom, 1 kHz physics and control.

Actuation: ``actuators.py`` (series-elastic actuators: a torque loop in stance, rotor-driven swing).

The run ends at a fall (trunk or hip too low, trunk pitched past 1 rad, trunk touching the ground, or
no step for 2 s), when the speed profile's steps are done (the controller stops), or at the time limit.
Steps are counted, and the profile advanced, by the gait module's step rule (``gait.StepCounter``): the
controller switches legs at every touch-down, but chatter is no step.

The virtual neuromuscular controller does not start from rest (paper, section V-D): a run with VNMC gains
walks ``switch_steps`` steps (10) with the reactive controller's hand-tuned gains, then hands over at a
touch-down. From there on both legs are torque-controlled through the SEA loop, the step count and the
speed profile start afresh, and the run lasts ``seconds`` more; ``RunLog.switch_time`` marks the handover
(a run that falls before it has none).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pybullet as pb

from dogbo_sim import leg_kinematics as kin
from dogbo_sim.actuators import Actuators
from dogbo_sim.gait import StepCounter
from dogbo_sim.profiles import SpeedProfile
from dogbo_sim.reactive_controller import RaibertGains, ReactiveController
from dogbo_sim.robot_model import FOOT_RADIUS, GRAVITY, RobotParams, urdf_path
from dogbo_sim.variants import ModelVariant
from dogbo_sim.vnmc_parameters import VnmcGains

if TYPE_CHECKING:
    from dogbo_sim.vnmc_controller import VnmcController

DT = 0.001
TRUNK_LINK = 2
FOOT_LINKS = (4, 6)
FALL_HIP_HEIGHT = 0.45
FALL_PITCH = 1.0
# Compliant ground (authors: vertical stiffness m g / 5 mm); damping about half critical.
GROUND_STIFFNESS = 66.3 * GRAVITY / 0.005
GROUND_DAMPING = 3000.0
SOLVER_ITERATIONS = 20
# pybullet position-motor gains that make a swing leg follow its rotors.
FOLLOW_KP = 0.6
FOLLOW_KD = 1.0
SWITCH_STEPS = 10  # start-up steps before the VNMC takes over
MAX_STARTUP_SECONDS = 10.0  # a start-up that has not reached the switch by then has failed


@dataclass
class RunLog:
    """Per-tick signals at 1 kHz (the same columns a robot log provides), plus run totals."""

    t: list[float] = field(default_factory=list)
    com_x: list[float] = field(default_factory=list)
    com_z: list[float] = field(default_factory=list)
    pitch: list[float] = field(default_factory=list)
    foot_z: tuple[list[float], list[float]] = field(default_factory=lambda: ([], []))
    contact: tuple[list[int], list[int]] = field(default_factory=lambda: ([], []))
    frames: list[list[float]] = field(default_factory=list)  # t, x, z, pitch, hip0, knee0, hip1, knee1
    frames_hz: float | None = None  # the frames' actual rate (a whole number of ticks apart)
    torque_sq_integral: float = 0.0  # sum over motors of the integral of tau^2, N^2 m^2 s
    torque_abs_integral: float = 0.0  # N m s
    fell: bool = False
    fall_reason: str | None = None
    end_reason: str = "time limit"
    duration: float = 0.0
    switch_time: float | None = None  # when the VNMC took over from the start-up controller


@dataclass
class _StartUp:
    """Where a VNMC run stands at the start of the tick after its switch; nothing in it depends on the VNMC's
    gains, so every VNMC run of the same start-up continues from it (``Simulator.run``)."""

    key: tuple
    state_id: int  # pybullet's saved world
    robot: int
    tick: int
    handover: tuple[float, list[float], list[float], int]  # t, q, qd, stance at the switch
    log: RunLog
    act: Actuators
    counter: StepCounter
    pending: list[list[float]]
    rng: np.random.Generator | None
    last_stance: int


def _motor_space(q: list[float], qd: list[float]) -> tuple[list[float], list[float]]:
    """Motor angles and rates: m_a = q_hip, m_b = q_hip + q_knee (relative to the trunk)."""
    return [q[3], q[3] + q[4], q[5], q[5] + q[6]], [qd[3], qd[3] + qd[4], qd[5], qd[5] + qd[6]]


def _vnmc_controller(gains: VnmcGains, handover: tuple[float, list[float], list[float], int]) -> VnmcController:
    """The VNMC, taking over at ``handover`` (t, q, qd, the leg in stance)."""
    # Imported here: the VNMC compiles with numba, which reactive runs never need.
    from dogbo_sim.vnmc_controller import VnmcController

    t, q, qd, stance = handover
    ctrl = VnmcController(gains, DT)
    ctrl.start(t, q, qd, stance=stance)
    return ctrl


class Simulator:
    """One pybullet client, reused across runs (a batch of specs shares it).

    VNMC runs on one client reuse their start-up: the first run of a start-up (model variant, profile,
    start-up gains, frame rate) saves the world and the run's state at the tick after its switch, and
    later runs of the same start-up restore it instead of walking the ten steps again. The world is the
    same bodies in the same state, so the result is the same as a fresh run's (tests/sim_workers/test_vnmc.py);
    any other run rebuilds the world, which forgets the saved start-up."""

    def __init__(self) -> None:
        self.client = pb.connect(pb.DIRECT)
        self._startup: _StartUp | None = None

    def close(self) -> None:
        if pb.isConnected(self.client):
            pb.disconnect(self.client)

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _build(self, params: RobotParams) -> int:
        c = self.client
        if self._startup is not None:
            pb.removeState(self._startup.state_id, physicsClientId=c)
            self._startup = None
        pb.resetSimulation(physicsClientId=c)
        pb.setGravity(0, 0, -GRAVITY, physicsClientId=c)
        pb.setPhysicsEngineParameter(
            fixedTimeStep=DT, numSolverIterations=SOLVER_ITERATIONS, deterministicOverlappingPairs=1,
            physicsClientId=c,
        )
        plane_shape = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
        plane = pb.createMultiBody(0, plane_shape, physicsClientId=c)
        pb.changeDynamics(plane, -1, lateralFriction=params.ground_friction, physicsClientId=c)
        robot = pb.loadURDF(
            str(urdf_path(params)), useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c
        )
        n = pb.getNumJoints(robot, physicsClientId=c)
        for link in range(-1, n):
            pb.changeDynamics(robot, link, linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
        for foot in FOOT_LINKS:
            pb.changeDynamics(
                robot, foot, lateralFriction=params.ground_friction, contactStiffness=GROUND_STIFFNESS,
                contactDamping=GROUND_DAMPING, physicsClientId=c,
            )
        pb.setJointMotorControlArray(robot, list(range(n)), pb.VELOCITY_CONTROL, forces=[0.0] * n, physicsClientId=c)
        self.plane = plane
        return robot

    def raw_step_rate(self, seconds: float = 2.0, variant: ModelVariant | None = None) -> float:
        """Physics steps per wall second for the model standing with no controller (benchmark aid)."""
        import time

        params = RobotParams.from_variant(variant or ModelVariant())
        robot = self._build(params)
        self._reset_state(robot, params, RaibertGains(0.1, 0.3, 0, -600, -120, 0, 0.95, 3000, 300), ModelVariant())
        steps = int(seconds / DT)
        start = time.perf_counter()
        for _ in range(steps):
            pb.stepSimulation(physicsClientId=self.client)
        return steps / (time.perf_counter() - start)

    def _reset_state(self, robot: int, params: RobotParams, gains: RaibertGains, variant: ModelVariant) -> None:
        """Stance leg (right) vertical and loaded, CoM at z_des (reachable), swing leg short."""
        c = self.client
        off = variant.initial
        com_offset = RobotParams().com_above_hip
        stance_len = min(max(gains.z_des - com_offset - FOOT_RADIUS, 0.55), 0.9)
        hip_z = stance_len + FOOT_RADIUS + off.hip_height
        swing_len = max(stance_len - 0.14, 0.52)
        pitch = off.pitch
        state = [0.0, hip_z, pitch]
        for length in (swing_len, stance_len):
            a, b = kin.inverse(0.0, -length)
            state += [a + pitch, b - a]
        for j, value in enumerate(state):
            rate = off.forward_speed if j == 0 else 0.0
            pb.resetJointState(robot, j, value, rate, physicsClientId=c)

    def run(
        self,
        gains: RaibertGains,
        profile: SpeedProfile,
        seconds: float,
        variant: ModelVariant,
        record_frames_hz: float | None = None,
        vnmc: VnmcGains | None = None,
        switch_steps: int = SWITCH_STEPS,
    ) -> RunLog:
        """``gains`` drive the whole run, or with ``vnmc`` the start-up's first ``switch_steps`` steps."""
        c = self.client
        params = RobotParams.from_variant(variant)
        startup_key = (variant.model_dump_json(), repr(profile), gains, switch_steps, record_frames_hz)
        saved = self._startup if vnmc is not None and self._startup and self._startup.key == startup_key else None
        save_at: int | None = None  # the tick at whose start the start-up is saved
        handover_state: tuple[float, list[float], list[float], int] | None = None
        stance_joints = ([3, 4], [5, 6])
        total_steps = profile.total_steps
        joints = list(range(7))
        follow_force = 2 * params.torque_limit
        delay = variant.control_delay_ms
        noise_std = variant.sensor_noise_std
        ground_z = FOOT_RADIUS
        frame_every = round(1.0 / (record_frames_hz * DT)) if record_frames_hz else 0
        first_tick = 0
        if saved is not None:
            robot = saved.robot
            pb.restoreState(saved.state_id, physicsClientId=c)
            for sj in stance_joints:  # both legs torque-controlled, as at the switch
                pb.setJointMotorControlArray(robot, sj, pb.VELOCITY_CONTROL, forces=[0.0, 0.0], physicsClientId=c)
            log, act, counter = copy.deepcopy((saved.log, saved.act, saved.counter))
            pending, rng, last_stance = copy.deepcopy(saved.pending), copy.deepcopy(saved.rng), saved.last_stance
            ctrl = _vnmc_controller(vnmc, saved.handover)  # type: ignore[arg-type]
            ctrl.target_speed = counter.target
            starting = False
            first_tick = saved.tick
            n_ticks = first_tick - 1 + round(seconds / DT)
        else:
            robot = self._build(params)
            self._reset_state(robot, params, gains, variant)
            ctrl = ReactiveController(gains, DT, initial_stance=1)
            starting = vnmc is not None  # still in the start-up
            counter = None
            act = Actuators(params, DT)
            last_stance = -1
            pending = [[0.0] * 4 for _ in range(delay)]
            rng = np.random.default_rng(variant.noise_seed) if variant.sensor_noise_std > 0 else None
            log = RunLog(frames_hz=1.0 / (frame_every * DT) if frame_every else None)
            n_ticks = round(seconds / DT)
            if starting:  # the start-up's time comes on top, up to the switch
                n_ticks += round(MAX_STARTUP_SECONDS / DT)
        get_states = pb.getJointStates
        get_contacts = pb.getContactPoints
        set_motors = pb.setJointMotorControlArray
        step = pb.stepSimulation
        torque_mode = pb.TORQUE_CONTROL
        position_mode = pb.POSITION_CONTROL
        velocity_mode = pb.VELOCITY_CONTROL
        plane = self.plane
        true_com = params.true_com_above_hip
        t = 0.0
        for tick in range(first_tick, n_ticks + 1):
            if tick == save_at:
                self._startup = _StartUp(startup_key, pb.saveState(physicsClientId=c), robot, tick,
                                         handover_state,  # type: ignore[arg-type]
                                         *copy.deepcopy((log, act, counter, pending, rng)), last_stance)
            t = tick * DT
            states = get_states(robot, joints, physicsClientId=c)
            q = [s[0] for s in states]
            qd = [s[1] for s in states]
            loads = [0.0, 0.0]
            trunk_hit = False
            for cp in get_contacts(robot, plane, physicsClientId=c):
                link = cp[3]
                if link == FOOT_LINKS[0]:
                    loads[0] += cp[9]
                elif link == FOOT_LINKS[1]:
                    loads[1] += cp[9]
                elif link == TRUNK_LINK:
                    trunk_hit = True
            # Log the true state; the controller sees the noisy one.
            th = q[2]
            xc = q[0] + true_com * math.sin(th)
            zc = q[1] + true_com * math.cos(th)
            log.t.append(t)
            log.com_x.append(xc)
            log.com_z.append(zc)
            log.pitch.append(th)
            for leg in (0, 1):
                a = q[3 + 2 * leg] - th
                log.foot_z[leg].append(q[1] - 0.5 * (math.cos(a) + math.cos(a + q[4 + 2 * leg])))
                log.contact[leg].append(1 if ctrl.stance == leg else 0)
            if counter is None:
                counter = StepCounter(profile, t, xc)
                ctrl.target_speed = counter.target
            if frame_every and tick % frame_every == 0:
                log.frames.append([t, q[0], q[1], th, q[3], q[4], q[5], q[6]])

            fall = None
            if trunk_hit:
                fall = "trunk touched the ground"
            elif q[1] < FALL_HIP_HEIGHT:
                fall = "hip dropped below 0.45 m"
            elif abs(th) > FALL_PITCH:
                fall = "trunk pitched past 1 rad"
            elif counter.stalled(t):
                fall = "no step for 2 s"
            if fall:
                log.fell, log.fall_reason, log.end_reason = True, fall, "fall"
                break
            if tick == n_ticks or (starting and t >= MAX_STARTUP_SECONDS):
                if starting:
                    log.fell, log.fall_reason, log.end_reason = True, "no switch to the VNMC", "fall"
                break

            q_true = q
            if rng is not None:
                noise = rng.normal(0.0, noise_std, 7)
                q = [qi + float(ni) for qi, ni in zip(q, noise, strict=True)]
            cmd, touchdown = ctrl.control(t, q, qd, (loads[0], loads[1]), ground_z)
            if touchdown:
                # Mark the switch in this tick's log row so segmentation sees the touch-down now.
                log.contact[0][-1] = 1 if ctrl.stance == 0 else 0
                log.contact[1][-1] = 1 if ctrl.stance == 1 else 0
                if counter.touchdown(t, xc):
                    if starting and counter.steps >= switch_steps:
                        handover_state = (t, list(q_true), list(qd), ctrl.stance)
                        save_at = tick + 1
                        ctrl = _vnmc_controller(vnmc, handover_state)  # type: ignore[arg-type, assignment]
                        starting = False
                        log.switch_time = t
                        log.torque_sq_integral = log.torque_abs_integral = 0.0  # the VNMC's effort only
                        n_ticks = tick + round(seconds / DT)
                        counter = StepCounter(profile, t, xc)
                        act.all_torque = True
                        for sj in stance_joints:
                            set_motors(robot, sj, velocity_mode, forces=[0.0, 0.0], physicsClientId=c)
                        # the swing leg joins the torque loop
                        act.start_stance(1 - ctrl.stance, *_motor_space(q_true, qd))
                    elif not starting and total_steps is not None and counter.steps >= total_steps:
                        log.end_reason = "profile complete"
                        break
                    ctrl.target_speed = counter.target
            if delay:
                pending.append(cmd)
                cmd = pending.pop(0)
            # Motor space (_motor_space, inlined in the hot loop).
            m_rate = [qd[3], qd[3] + qd[4], qd[5], qd[5] + qd[6]]
            stance = ctrl.stance
            m_angle = [q_true[3], q_true[3] + q_true[4], q_true[5], q_true[5] + q_true[6]]
            if stance != last_stance and not act.all_torque:
                act.start_swing(1 - stance, m_angle, m_rate)
                act.start_stance(stance, m_angle, m_rate)
                # The new stance leg leaves position control for torque control.
                sj = stance_joints[stance]
                set_motors(robot, sj, velocity_mode, forces=[0.0, 0.0], physicsClientId=c)
                last_stance = stance
            act.step(cmd, stance, m_angle, m_rate)
            tau = act.torque
            sq = tau[0] * tau[0] + tau[1] * tau[1] + tau[2] * tau[2] + tau[3] * tau[3]
            log.torque_sq_integral += sq * DT
            log.torque_abs_integral += (abs(tau[0]) + abs(tau[1]) + abs(tau[2]) + abs(tau[3])) * DT
            # Joint torques from motor torques: tau_hip = tau_a + tau_b, tau_knee = tau_b.
            if act.all_torque:  # the VNMC: both legs
                set_motors(robot, stance_joints[0], torque_mode, forces=[tau[0] + tau[1], tau[1]], physicsClientId=c)
                set_motors(robot, stance_joints[1], torque_mode, forces=[tau[2] + tau[3], tau[3]], physicsClientId=c)
            else:
                i = 2 * stance
                set_motors(robot, stance_joints[stance], torque_mode, forces=[tau[i] + tau[i + 1], tau[i + 1]],
                           physicsClientId=c)
                j = 2 * (1 - stance)
                r, rd = act.rotor, act.rotor_rate
                set_motors(
                    robot, stance_joints[1 - stance], position_mode,
                    targetPositions=[r[j], r[j + 1] - r[j]], targetVelocities=[rd[j], rd[j + 1] - rd[j]],
                    forces=[follow_force, follow_force], positionGains=[FOLLOW_KP, FOLLOW_KP],
                    velocityGains=[FOLLOW_KD, FOLLOW_KD], physicsClientId=c,
                )
            step(physicsClientId=c)
        log.duration = t
        return log
