"""The pybullet simulation of ATRIAS on a boom, 1 kHz physics and control.

Compiled by Cython (setup.py) with the C types declared in ``Simulator.run`` and the tick's helpers (C
functions: sense, log, actuate), the C constants in ``simulation.pxd``; the physics go through
``bullet.World``, Bullet's C API in pybullet's own library, so a tick costs the physics step and little more
(BENCHMARKS.md, "Simulator speed"). After editing this module, or any module with a ``.pxd`` beside it,
rebuild: ``pip install -e .`` (``make setup``); tests/conftest.py refuses a stale build.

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
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import cython
import numpy as np
from cython.cimports.dogbo_sim.actuators import Actuators
from cython.cimports.dogbo_sim.bullet import ContactInformation, World
from cython.cimports.dogbo_sim.reactive_controller import ReactiveController
from cython.cimports.libc.math import cos, fabs, sin

from dogbo_sim import leg_kinematics as kin
from dogbo_sim import reactive_controller
from dogbo_sim.gait import StepCounter
from dogbo_sim.profiles import SpeedProfile
from dogbo_sim.reactive_controller import RaibertGains
from dogbo_sim.robot_model import FOOT_RADIUS, GRAVITY, RobotParams, urdf_path
from dogbo_sim.variants import ModelVariant
from dogbo_sim.vnmc_parameters import VnmcGains

if TYPE_CHECKING:
    from dogbo_sim.vnmc_controller import VnmcController

DT = 0.001
TRUNK_LINK = 2
FOOT_LINKS = (4, 6)
URDF_USE_INERTIA_FROM_FILE = 2  # pybullet's flag: the URDF's inertia tensors, not ones from the shapes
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
LEG_JOINTS = ([3, 4], [5, 6])  # each leg's hip and knee
# The constants the tick's helpers read, as C values (simulation.pxd; Python objects otherwise when compiled).
_FOOT_LINK_0, _FOOT_LINK_1, _TRUNK_LINK = FOOT_LINKS[0], FOOT_LINKS[1], TRUNK_LINK
_FALL_HIP_HEIGHT, _FALL_PITCH, _FOLLOW_KP, _FOLLOW_KD = FALL_HIP_HEIGHT, FALL_PITCH, FOLLOW_KP, FOLLOW_KD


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


@cython.cfunc
@cython.inline
@cython.locals(q=cython.p_double, qd=cython.p_double, angle=cython.p_double, rate=cython.p_double)
@cython.returns(cython.void)
@cython.exceptval(check=False)
def _motor_space(q, qd, angle, rate):
    """Motor angles and rates into ``angle`` and ``rate``: m_a = q_hip, m_b = q_hip + q_knee (relative to the
    trunk)."""
    angle[0], angle[1], angle[2], angle[3] = q[3], q[3] + q[4], q[5], q[5] + q[6]
    rate[0], rate[1], rate[2], rate[3] = qd[3], qd[3] + qd[4], qd[5], qd[5] + qd[6]


@cython.cfunc
@cython.inline
@cython.locals(world=World, robot=cython.int, plane=cython.int, qa=cython.p_double, qda=cython.p_double,
               loads=cython.p_double, k=cython.int, link=cython.int, trunk_hit=cython.bint)
@cython.returns(cython.bint)
def _sense(world, robot, plane, qa, qda, loads):
    """This tick's joint states into ``qa`` and ``qda``, each foot's normal load into ``loads``; whether the
    trunk touches the ground."""
    contacts = cython.declare(ContactInformation)
    world.read_joints(robot, 7, qa, qda)
    loads[0] = loads[1] = 0.0
    trunk_hit = False
    world.contacts(robot, plane, cython.address(contacts))
    for k in range(contacts.count):
        link = contacts.points[k].link_a
        if link == _FOOT_LINK_0:
            loads[0] += contacts.points[k].normal_force
        elif link == _FOOT_LINK_1:
            loads[1] += contacts.points[k].normal_force
        elif link == _TRUNK_LINK:
            trunk_hit = True
    return trunk_hit


@cython.cfunc
@cython.inline
@cython.locals(log_t=list, log_com_x=list, log_com_z=list, log_pitch=list, log_foot_z=tuple, log_contact=tuple,
               t=cython.double, qa=cython.p_double, true_com=cython.double, stance=cython.int, leg=cython.int,
               th=cython.double, xc=cython.double, zc=cython.double, a=cython.double)
@cython.returns(cython.double)
def _log_tick(log_t, log_com_x, log_com_z, log_pitch, log_foot_z, log_contact, t, qa, true_com, stance):
    """Appends this tick's row of the true state to the log's columns; returns the CoM's x."""
    th = qa[2]
    xc = qa[0] + true_com * sin(th)
    zc = qa[1] + true_com * cos(th)
    log_t.append(t)
    log_com_x.append(xc)
    log_com_z.append(zc)
    log_pitch.append(th)
    for leg in range(2):
        a = qa[3 + 2 * leg] - th
        log_foot_z[leg].append(qa[1] - 0.5 * (cos(a) + cos(a + qa[4 + 2 * leg])))
        log_contact[leg].append(1 if stance == leg else 0)
    return xc


@cython.cfunc
@cython.inline
@cython.locals(trunk_hit=cython.bint, hip_z=cython.double, pitch=cython.double, t=cython.double)
def _fall_reason(trunk_hit, hip_z, pitch, counter: StepCounter, t):
    """Why the run falls at this tick, or None."""
    if trunk_hit:
        return "trunk touched the ground"
    if hip_z < _FALL_HIP_HEIGHT:
        return "hip dropped below 0.45 m"
    if fabs(pitch) > _FALL_PITCH:
        return "trunk pitched past 1 rad"
    if counter.stalled(t):
        return "no step for 2 s"
    return None


@cython.cfunc
@cython.locals(log_contact=tuple, stance=cython.int)
@cython.returns(cython.void)
def _mark_stance(log_contact, stance):
    """Marks a switch of legs in this tick's log row, so segmentation sees the touch-down now."""
    log_contact[0][-1] = 1 if stance == 0 else 0
    log_contact[1][-1] = 1 if stance == 1 else 0


@cython.cfunc
@cython.locals(world=World, robot=cython.int, act=Actuators, qa=cython.p_double, qda=cython.p_double,
               m_angle=cython.p_double, m_rate=cython.p_double, swing=cython.int)
@cython.returns(cython.void)
def _torque_control_both_legs(world, robot, act, qa, qda, m_angle, m_rate, swing):
    """The VNMC's handover: both legs leave position control, the swing leg joins the torque loop (in motor
    space, from the true state)."""
    act.all_torque = True
    for joints in LEG_JOINTS:
        world.disable_motors(robot, joints)
    _motor_space(qa, qda, m_angle, m_rate)
    act.start_stance(swing, m_angle, m_rate)


@cython.cfunc
@cython.locals(world=World, robot=cython.int, act=Actuators, stance=cython.int, m_angle=cython.p_double,
               m_rate=cython.p_double)
@cython.returns(cython.void)
def _switch_legs(world, robot, act, stance, m_angle, m_rate):
    """The reactive controller's touch-down: the old stance leg swings, following its rotors; the new stance leg
    leaves position control for torque control."""
    act.start_swing(1 - stance, m_angle, m_rate)
    act.start_stance(stance, m_angle, m_rate)
    world.disable_motors(robot, LEG_JOINTS[stance])


@cython.cfunc
@cython.inline
@cython.locals(act=Actuators, dt=cython.double, effort=cython.p_double, tau0=cython.double, tau1=cython.double,
               tau2=cython.double, tau3=cython.double)
@cython.returns(cython.void)
@cython.exceptval(check=False)
def _add_effort(act, dt, effort):
    """Adds this tick's integrals of tau^2 and |tau| over the motors to ``effort``."""
    tau0, tau1, tau2, tau3 = act.torque[0], act.torque[1], act.torque[2], act.torque[3]
    effort[0] += (tau0 * tau0 + tau1 * tau1 + tau2 * tau2 + tau3 * tau3) * dt
    effort[1] += (fabs(tau0) + fabs(tau1) + fabs(tau2) + fabs(tau3)) * dt


@cython.cfunc
@cython.inline
@cython.locals(world=World, robot=cython.int, act=Actuators, stance=cython.int, follow_force=cython.double,
               i=cython.int, j=cython.int)
@cython.returns(cython.void)
def _drive_joints(world, robot, act, stance, follow_force):
    """The motors' torques onto the joints (tau_hip = tau_a + tau_b, tau_knee = tau_b): both legs' for the VNMC,
    else the stance leg's, with the swing leg following its rotors."""
    if act.all_torque:
        world.torques(robot, 3, 4, act.torque[0] + act.torque[1], act.torque[1])
        world.torques(robot, 5, 6, act.torque[2] + act.torque[3], act.torque[3])
    else:
        i = 2 * stance
        world.torques(robot, 3 + i, 4 + i, act.torque[i] + act.torque[i + 1], act.torque[i + 1])
        j = 2 * (1 - stance)
        world.position_targets(robot, 3 + j, 4 + j, act.rotor[j], act.rotor[j + 1] - act.rotor[j], act.rotor_rate[j],
                               act.rotor_rate[j + 1] - act.rotor_rate[j], follow_force, _FOLLOW_KP, _FOLLOW_KD)


def _vnmc_controller(gains: VnmcGains, handover: tuple[float, list[float], list[float], int]) -> VnmcController:
    """The VNMC, taking over at ``handover`` (t, q, qd, the leg in stance)."""
    # Imported here: the VNMC compiles with numba, which reactive runs never need.
    from dogbo_sim.vnmc_controller import VnmcController

    t, q, qd, stance = handover
    ctrl = VnmcController(gains, DT)
    ctrl.start(t, q, qd, stance=stance)
    return ctrl


def _hand_over(vnmc: VnmcGains, handover: tuple[float, list[float], list[float], int], profile: SpeedProfile,
               com_x: float) -> tuple[VnmcController, StepCounter]:
    """The VNMC taking over at ``handover``, and the step count and speed profile started afresh there."""
    return _vnmc_controller(vnmc, handover), StepCounter(profile, handover[0], com_x)


class Simulator:
    """One physics world, reused across runs (a batch of specs shares it).

    VNMC runs on one client reuse their start-up: the first run of a start-up (model variant, profile,
    start-up gains, frame rate) saves the world and the run's state at the tick after its switch, and
    later runs of the same start-up restore it instead of walking the ten steps again. The world is the
    same bodies in the same state, so the result is the same as a fresh run's (tests/sim_workers/test_vnmc.py);
    any other run rebuilds the world, which forgets the saved start-up."""

    def __init__(self) -> None:
        self.world = World()
        self._startup: _StartUp | None = None
        self._built: tuple[tuple[str, float], int, int] | None = None  # model key, robot body, its built state

    def close(self) -> None:
        self.world.close()

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _build(self, params: RobotParams) -> int:
        """The world for a run of ``params``: built afresh, or, when the last run used the same model, put back
        as it stood when built (a chunk's points share one model; building it is most of a short run's
        overhead). Either way every joint's motor is off, as the run expects."""
        w = self.world
        if self._startup is not None:
            w.remove_state(self._startup.state_id)
            self._startup = None
        key = str(urdf_path(params)), params.ground_friction
        if self._built is not None and self._built[0] == key:
            _, robot, state_id = self._built
            w.restore_state(state_id)
            w.disable_motors(robot, list(range(w.joints)))  # motor settings are not part of a saved state
            return robot
        if self._built is not None:
            w.remove_state(self._built[2])
            self._built = None
        w.reset_simulation()
        w.set_gravity(0, 0, -GRAVITY)
        w.set_engine(DT, SOLVER_ITERATIONS, 1)
        plane = w.add_plane()
        w.change_dynamics(plane, -1, lateral_friction=params.ground_friction)
        robot = w.load_urdf(str(urdf_path(params)), True, URDF_USE_INERTIA_FROM_FILE)
        n = w.joints
        for link in range(-1, n):
            w.change_dynamics(robot, link, linear_damping=0.0, angular_damping=0.0)
        for foot in FOOT_LINKS:
            w.change_dynamics(robot, foot, lateral_friction=params.ground_friction, contact_stiffness=GROUND_STIFFNESS,
                              contact_damping=GROUND_DAMPING)
        w.disable_motors(robot, list(range(n)))
        self._built = key, robot, w.save_state()
        self.plane = plane
        return robot

    def _reset_state(self, robot: int, params: RobotParams, gains: RaibertGains, variant: ModelVariant) -> None:
        """Stance leg (right) vertical and loaded, CoM at z_des (reachable), swing leg short."""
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
            self.world.reset_joint(robot, j, value, rate)

    def _resume_startup(self, saved: _StartUp, vnmc: VnmcGains) -> tuple:
        """The saved start-up put back, with the VNMC taking over: the robot, the controller, and copies of the
        run's state at the tick after the switch (log, actuators, step counter, delayed commands, noise)."""
        robot = saved.robot
        self.world.restore_state(saved.state_id)
        for joints in LEG_JOINTS:  # both legs torque-controlled, as at the switch
            self.world.disable_motors(robot, joints)
        log, act, counter = copy.deepcopy((saved.log, saved.act, saved.counter))
        pending, rng = copy.deepcopy(saved.pending), copy.deepcopy(saved.rng)
        ctrl = _vnmc_controller(vnmc, saved.handover)
        ctrl.target_speed = counter.target
        return robot, ctrl, log, act, counter, pending, rng

    def _start_fresh(self, params: RobotParams, gains: RaibertGains, variant: ModelVariant, frame_every: int) -> tuple:
        """The robot standing at the start, under the reactive controller, and the run's fresh state (log,
        actuators, no step counter yet, delayed commands, noise)."""
        robot = self._build(params)
        self._reset_state(robot, params, gains, variant)
        # Looked up on the module, so a test may put a subclass there.
        ctrl = reactive_controller.ReactiveController(gains, DT, initial_stance=1)
        act = Actuators(params, DT)
        pending = [[0.0] * 4 for _ in range(variant.control_delay_ms)]
        rng = np.random.default_rng(variant.noise_seed) if variant.sensor_noise_std > 0 else None
        log = RunLog(frames_hz=1.0 / (frame_every * DT) if frame_every else None)
        return robot, ctrl, log, act, None, pending, rng

    @cython.locals(tick=cython.int, first_tick=cython.int, n_ticks=cython.int, frame_every=cython.int,
                   delay=cython.int, last_stance=cython.int, stance=cython.int, t=cython.double, th=cython.double,
                   xc=cython.double, trunk_hit=cython.bint, starting=cython.bint, noise_std=cython.double,
                   ground_z=cython.double, true_com=cython.double, follow_force=cython.double, act=Actuators,
                   world=World, rc=ReactiveController, dt=cython.double, startup_limit=cython.double)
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
        params = RobotParams.from_variant(variant)
        startup_key = (variant.model_dump_json(), repr(profile), gains, switch_steps, record_frames_hz)
        saved = self._startup if vnmc is not None and self._startup and self._startup.key == startup_key else None
        frame_every = round(1.0 / (record_frames_hz * DT)) if record_frames_hz else 0
        if saved is not None:
            robot, ctrl, log, act, counter, pending, rng = self._resume_startup(saved, vnmc)  # type: ignore[arg-type]
            rc, starting, last_stance, first_tick = None, False, saved.last_stance, saved.tick
            n_ticks = first_tick - 1 + round(seconds / DT)
        else:
            robot, ctrl, log, act, counter, pending, rng = self._start_fresh(params, gains, variant, frame_every)
            # ``rc`` calls the reactive controller without Python's method-call overhead while it is in charge.
            rc, starting, last_stance, first_tick = ctrl, vnmc is not None, -1, 0
            n_ticks = round(seconds / DT)
            if starting:  # the start-up's time comes on top, up to the switch
                n_ticks += round(MAX_STARTUP_SECONDS / DT)
        save_at: int | None = None  # the tick at whose start the start-up is saved
        handover_state: tuple[float, list[float], list[float], int] | None = None
        total_steps = profile.total_steps
        follow_force = 2 * params.torque_limit
        delay = variant.control_delay_ms
        noise_std = variant.sensor_noise_std
        ground_z = FOOT_RADIUS
        world = self.world
        # The tick's joint states, foot loads, motor-space state and effort integrals, as C arrays.
        qa = cython.declare(cython.double[7])
        qda = cython.declare(cython.double[7])
        loads = cython.declare(cython.double[2])
        m_angle = cython.declare(cython.double[4])
        m_rate = cython.declare(cython.double[4])
        effort = cython.declare(cython.double[2])  # written back to log below
        plane = self.plane
        true_com = params.true_com_above_hip
        dt, startup_limit = DT, MAX_STARTUP_SECONDS  # as C values for the loop
        effort[0], effort[1] = log.torque_sq_integral, log.torque_abs_integral
        t = 0.0
        log_t, log_com_x, log_com_z, log_pitch = log.t, log.com_x, log.com_z, log.pitch
        log_foot_z, log_contact = log.foot_z, log.contact
        for tick in range(first_tick, n_ticks + 1):
            if tick == save_at:
                log.torque_sq_integral, log.torque_abs_integral = effort[0], effort[1]
                self._startup = _StartUp(startup_key, world.save_state(), robot, tick,
                                         handover_state,  # type: ignore[arg-type]
                                         *copy.deepcopy((log, act, counter, pending, rng)), last_stance)
            t = tick * dt
            trunk_hit = _sense(world, robot, plane, qa, qda, loads)
            q = [qa[0], qa[1], qa[2], qa[3], qa[4], qa[5], qa[6]]
            qd = [qda[0], qda[1], qda[2], qda[3], qda[4], qda[5], qda[6]]
            # Log the true state; the controller sees the noisy one.
            th = qa[2]
            xc = _log_tick(log_t, log_com_x, log_com_z, log_pitch, log_foot_z, log_contact, t, qa, true_com,
                           ctrl.stance)
            if counter is None:
                counter = StepCounter(profile, t, xc)
                ctrl.target_speed = counter.target
            if frame_every and tick % frame_every == 0:
                log.frames.append([t, q[0], q[1], th, q[3], q[4], q[5], q[6]])

            fall = _fall_reason(trunk_hit, qa[1], th, counter, t)
            if fall:
                log.fell, log.fall_reason, log.end_reason = True, fall, "fall"
                break
            if tick == n_ticks or (starting and t >= startup_limit):
                if starting:
                    log.fell, log.fall_reason, log.end_reason = True, "no switch to the VNMC", "fall"
                break

            q_true = q
            if rng is not None:
                noise = rng.normal(0.0, noise_std, 7)
                q = [qi + float(ni) for qi, ni in zip(q, noise, strict=True)]
            if rc is not None:
                cmd, touchdown = rc.control(t, q, qd, (loads[0], loads[1]), ground_z)
            else:
                cmd, touchdown = ctrl.control(t, q, qd, (loads[0], loads[1]), ground_z)
            if touchdown:
                _mark_stance(log_contact, ctrl.stance)
                if counter.touchdown(t, xc):
                    if starting and counter.steps >= switch_steps:
                        handover_state = (t, list(q_true), list(qd), ctrl.stance)
                        ctrl, counter = _hand_over(vnmc, handover_state, profile, xc)  # type: ignore[arg-type]
                        rc, starting, save_at, log.switch_time = None, False, tick + 1, t
                        effort[0] = effort[1] = 0.0  # the VNMC's effort only
                        n_ticks = tick + round(seconds / DT)
                        _torque_control_both_legs(world, robot, act, qa, qda, m_angle, m_rate, 1 - ctrl.stance)
                    elif not starting and total_steps is not None and counter.steps >= total_steps:
                        log.end_reason = "profile complete"
                        break
                    ctrl.target_speed = counter.target
            if delay:
                pending.append(cmd)
                cmd = pending.pop(0)
            _motor_space(qa, qda, m_angle, m_rate)
            stance = ctrl.stance
            if stance != last_stance and not act.all_torque:
                _switch_legs(world, robot, act, stance, m_angle, m_rate)
                last_stance = stance
            act.step(cmd, stance, m_angle, m_rate)
            _add_effort(act, dt, effort)
            _drive_joints(world, robot, act, stance, follow_force)
            world.step()
        log.torque_sq_integral, log.torque_abs_integral = effort[0], effort[1]
        log.duration = t
        return log
