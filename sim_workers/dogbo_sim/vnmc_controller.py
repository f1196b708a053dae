"""The virtual neuromuscular controller (VNMC, paper section IV-C), after Batts et al. 2015 and Song and
Geyer 2015, adapted to ATRIAS' legs.

**The virtual leg.** ATRIAS' leg (thigh at absolute angle a, shin at b, both from the downward vertical,
forward positive; knee bent backward) and a human-like leg with its knee bent forward put the foot in the
same place when the virtual thigh lies along the shin (b) and the virtual shank along the thigh (a). So:

- virtual hip flexion h = b + pitch (= q_hip + q_knee, motor b's angle), Geyer's hip angle phi_H = pi - h;
- virtual knee angle phi_K = pi - (b - a) (pi: straight), whose flexion is q_knee = m_b - m_a;
- leg angle alpha = pi/2 - (a + b) / 2, from the ground in front (Geyer's alpha, 70 deg at touch-down).

By virtual work, a virtual hip torque tau_H (flexing) and knee torque tau_K (flexing) are motor torques
tau_a = -tau_K and tau_b = tau_H + tau_K: the 2x2 map from the virtual joints to the two motors of a leg.

**Muscles.** Six Hill-type muscles per leg (``muscles``), on constant moment arms with Geyer and Herr's
reference angles and pennation factors (``GEOMETRY``). Their stimulations come from the reflexes below,
through one neural delay of 5 ms (``NEURAL_DELAY_TICKS``), which also delays the force feedback.

**Reflexes** (each gain one of the 50 parameters, ``spaces.VNMC_PARAMETERS``):

- stance: pre-stimulations; M1 compliant leg (VAS positive force feedback); M2 no knee hyperextension
  (VAS inhibited and BFSH excited past phi_K0 while the knee extends); M3 trunk balance (HFL and GLU PD on
  the trunk's lean from theta0, HAM following GLU), scaled by the leg's share of the body's weight; M4
  compensation of the swing leg's hip torque on the trunk (HFL from the other leg's GLU and HAM, GLU from
  its HFL and RF);
- transition: while the other leg has touched down, the trailing leg's stance reflexes fade with the
  other's load (Tr_St_sup) and HFL starts the swing (Tr_Sw);
- swing: the hip drives the leg to its target angle alpha_t = alpha0 + alpha_cd d + alpha_cv (v - v_target)
  (d: the stance foot's distance behind the CoM; v: the CoM's speed) with HFL and GLU PD terms; knee i:
  BFSH flexes the knee as the leg swings forward until the swing leg is l_clr times the stance leg's
  length; knee ii: RF and BFSH damp the knee (RF feeding VAS past a threshold); knee iii (late swing):
  HAM brakes the leg past its target and drives BFSH past a threshold; stance preparation (late swing):
  HFL and GLU hold the hip where the leg meets alpha_t and VAS extends the knee to phi_K0. Late swing
  begins when the leg is within Sw_a_del of its target, or once the forward swing, having been faster,
  slows past Sw_da_del.

Contact is by load, as on the robot (0.3 body weights to touch down, none to lift off), so there is a
double stance. ``stance`` is the leg that touched down last (the simulator logs it and counts steps on
its touch-downs).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from dogbo_sim.muscles import FORCE, PRE_ACTIVATION, MuscleBank, _step_one
from dogbo_sim.robot_model import GRAVITY, SEGMENT_LENGTH, RobotParams
from dogbo_sim.vnmc_parameters import BFSH, DEG, GLU, HAM, HFL, MUSCLES, RF, VAS, VnmcGains

NEURAL_DELAY_TICKS = 5  # one 5 ms delay at 1 kHz
TOUCHDOWN_LOAD = 0.3  # body weights
LIFTOFF_LOAD = 0.02
MIN_SWING_TIME = 0.1  # s, before a swing leg may touch down again


@dataclass(frozen=True)
class MuscleGeometry:
    """Moment arms (m), reference angles (rad) and pennation factors at the virtual hip and knee; 0 where
    a muscle does not span the joint. Signs: a flexor of the hip (HFL, RF) shortens as phi_H falls."""

    r_hip: float
    ref_hip: float
    rho_hip: float
    r_knee: float
    ref_knee: float
    rho_knee: float


# Geyer and Herr 2010's values; the knee's moment arms are held constant (theirs vary with the angle).
GEOMETRY: tuple[MuscleGeometry, ...] = (
    MuscleGeometry(0.08, 160 * DEG, 0.5, 0.0, 0.0, 0.0),  # HFL: hip flexor
    MuscleGeometry(0.08, 120 * DEG, 0.5, 0.0, 0.0, 0.0),  # GLU: hip extensor
    MuscleGeometry(0.08, 150 * DEG, 0.5, 0.05, 180 * DEG, 0.7),  # HAM: hip extensor, knee flexor
    MuscleGeometry(0.08, 170 * DEG, 0.3, 0.06, 125 * DEG, 0.5),  # RF: hip flexor, knee extensor
    MuscleGeometry(0.0, 0.0, 0.0, 0.06, 125 * DEG, 0.7),  # VAS: knee extensor
    MuscleGeometry(0.0, 0.0, 0.0, 0.04, 160 * DEG, 0.7),  # BFSH: knee flexor
)
# +1: the muscle flexes the joint (shortens as the joint angle phi falls), -1 extends it.
HIP_SIGN = (1.0, -1.0, -1.0, 1.0, 0.0, 0.0)
KNEE_SIGN = (0.0, 0.0, 1.0, -1.0, -1.0, 1.0)
# Per muscle, precomputed for the tick: the unit's length is base + kh (phi_H - ref_h) + kk (phi_K - ref_k)
# (the rest length lopt + l_slack at the reference angles), and its force's torque arms at hip and knee.
_LENGTH_TERMS = np.array([(c.l_opt + c.l_slack, HIP_SIGN[i] * g.rho_hip * g.r_hip, g.ref_hip,
                            KNEE_SIGN[i] * g.rho_knee * g.r_knee, g.ref_knee)
                           for i, (c, g) in enumerate(zip(MUSCLES, GEOMETRY, strict=True))])
_TORQUE_ARMS = np.array([(HIP_SIGN[i] * g.r_hip, KNEE_SIGN[i] * g.r_knee) for i, g in enumerate(GEOMETRY)])


@njit(cache=True)
def mtu_length(terms: np.ndarray, i: int, phi_h: float, phi_k: float) -> float:
    """Muscle i's unit length at the virtual hip and knee angles."""
    length = terms[i, 0]
    if terms[i, 1] != 0.0:
        length += terms[i, 1] * (phi_h - terms[i, 2])
    if terms[i, 3] != 0.0:
        length += terms[i, 3] * (phi_k - terms[i, 4])
    return length


@njit(cache=True)
def motor_torques(tau_hip: float, tau_knee: float) -> tuple[float, float]:
    """Motor a's and b's torques for a virtual hip torque (flexing: raising h = m_b) and knee torque
    (flexing: raising m_b - m_a), by virtual work."""
    return -tau_knee, tau_hip + tau_knee


@njit(cache=True)
def _muscle_tick(state: np.ndarray, stim: np.ndarray, phis: np.ndarray, terms: np.ndarray, arms: np.ndarray,
                 dt: float, decay: float, out: np.ndarray) -> None:
    """Both legs' twelve muscles (rows 6 leg + i) over one tick, and the motor torques they make."""
    for leg in range(2):
        phi_h, phi_k = phis[2 * leg], phis[2 * leg + 1]
        tau_h = 0.0
        tau_k = 0.0
        for i in range(6):
            k = 6 * leg + i
            f = _step_one(state, k, stim[k], mtu_length(terms, i, phi_h, phi_k), dt, decay)
            tau_h += arms[i, 0] * f
            tau_k += arms[i, 1] * f
        out[2 * leg], out[2 * leg + 1] = motor_torques(tau_h, tau_k)


def _leg_geometry(q: Sequence[float], qd: Sequence[float], leg: int) -> tuple[float, ...]:
    """phi_H, phi_K, their rates, the leg angle alpha, its rate, the leg length."""
    th, thd = q[2], qd[2]
    qh, qk = q[3 + 2 * leg], q[4 + 2 * leg]
    qhd, qkd = qd[3 + 2 * leg], qd[4 + 2 * leg]
    phi_h = math.pi - (qh + qk)
    phi_k = math.pi - qk
    a = qh - th
    psi = a + 0.5 * qk  # the leg axis from the downward vertical
    alpha = 0.5 * math.pi - psi
    alpha_rate = -(qhd - thd + 0.5 * qkd)
    length = 2.0 * SEGMENT_LENGTH * math.cos(0.5 * qk)
    return phi_h, phi_k, -(qhd + qkd), -qkd, alpha, alpha_rate, length


class VnmcController:
    """Reflexes and muscles of both legs; ``control`` maps one tick's measurements to four motor torques.

    ``start`` hands over from another controller (the reactive start-up): the leg in stance then, and the
    state, set the reflex phases and the muscles' lengths."""

    def __init__(self, gains: VnmcGains, dt: float) -> None:
        nominal = RobotParams()
        self.g = gains
        self.dt = dt
        self.weight = nominal.moving_mass * GRAVITY
        self.com_offset = nominal.com_above_hip
        self.stance = 1
        self.target_speed = 0.0
        self.muscles: MuscleBank | None = None  # rows 6 leg + muscle
        self.in_contact = [False, False]
        self.swing_start = [0.0, 0.0]
        self.late_swing = [False, False]
        self.fast_swing = [False, False]
        self.stim = [[0.0] * 6, [0.0] * 6]
        self._delay: list[list[list[float]]] = []
        self._torques = np.zeros(4)

    # ---------------------------------------------------------------------------------------- set-up

    def start(self, t: float, q: Sequence[float], qd: Sequence[float], stance: int) -> None:
        self.stance = stance
        self.in_contact = [leg == stance for leg in (0, 1)]
        self.swing_start = [t, t]
        lengths = []
        for leg in (0, 1):
            phi_h, phi_k, *_ = _leg_geometry(q, qd, leg)
            lengths += [mtu_length(_LENGTH_TERMS, i, phi_h, phi_k) for i in range(6)]
        self.muscles = MuscleBank(MUSCLES * 2, lengths, self.dt)
        rest = [[PRE_ACTIVATION] * 6, [PRE_ACTIVATION] * 6]
        self._delay = [[row[:] for row in rest] for _ in range(NEURAL_DELAY_TICKS)]

    # ------------------------------------------------------------------------------------------ tick

    def control(self, t: float, q: list[float], qd: list[float], foot_loads: tuple[float, float],
                ground_z: float) -> tuple[list[float], bool]:
        """One tick (the reactive controller's signature): motor torques (a0, b0, a1, b1) and whether a leg
        touched down on this tick."""
        g = self.g
        w = self.weight
        touchdown = self._update_contacts(t, foot_loads)
        th, thd = q[2], qd[2]
        xc_rate = qd[0] + self.com_offset * math.cos(th) * thd
        geo = [_leg_geometry(q, qd, leg) for leg in (0, 1)]
        # The stance foot's horizontal distance behind the CoM (foot placement's d).
        st = self.stance
        _, _, _, _, alpha_st, _, len_st = geo[st]
        d = len_st * math.cos(alpha_st) * -1.0 + self.com_offset * math.sin(th)
        alpha_t = g.alpha0 + g.alpha_cd * d + g.alpha_cv * (xc_rate - self.target_speed)
        shares = [min(max(foot_loads[leg] / w, 0.0), 1.0) for leg in (0, 1)]

        new_stim: list[list[float]] = [[0.0] * 6, [0.0] * 6]
        for leg in (0, 1):
            if self.in_contact[leg]:
                self._stance_stimulation(new_stim[leg], leg, geo[leg], th, thd, shares)
            else:
                self._swing_stimulation(new_stim[leg], leg, geo[leg], alpha_t, len_st)
        self.stim = new_stim
        self._delay.append(new_stim)
        delayed = self._delay.pop(0)

        bank = self.muscles
        angles = np.array((geo[0][0], geo[0][1], geo[1][0], geo[1][1]))
        _muscle_tick(bank.state, np.array(delayed[0] + delayed[1]), angles, _LENGTH_TERMS, _TORQUE_ARMS, self.dt,
                     bank.decay, self._torques)
        return self._torques.tolist(), touchdown

    def _update_contacts(self, t: float, foot_loads: tuple[float, float]) -> bool:
        """Lift-off and touchdown from the feet's loads; whether a leg touched down on this tick."""
        w = self.weight
        touchdown = False
        for leg in (0, 1):
            load = foot_loads[leg]
            if self.in_contact[leg]:
                if load <= LIFTOFF_LOAD * w and leg != self.stance:
                    self.in_contact[leg] = False
                    self.swing_start[leg] = t
                    self.late_swing[leg] = False
                    self.fast_swing[leg] = False
            elif load > TOUCHDOWN_LOAD * w and t - self.swing_start[leg] > MIN_SWING_TIME:
                self.in_contact[leg] = True
                self.stance = leg
                touchdown = True
        return touchdown

    def _stance_stimulation(self, s: list[float], leg: int, geo: tuple, th: float, thd: float,
                            shares: list[float]) -> None:
        """A stance leg's muscle stimulations ``s`` (the paper's modules M1-M4 and the transition), in place."""
        g = self.g
        other = 1 - leg
        _, phi_k, _, dphi_k, _, _, _ = geo
        share = shares[leg]
        s[:] = g.st_pres
        # M1: compliant leg, VAS positive force feedback (the delay is the stimulation's)
        s[VAS] += g.st_fgain_vas * float(self.muscles.state[6 * leg + VAS, FORCE])
        # M2: no hyperextension
        if phi_k > g.st_phik0 and dphi_k > 0.0:
            s[VAS] -= g.st_phikgain_vas * (phi_k - g.st_phik0)
            s[BFSH] += g.st_phikgain_bfsh * (phi_k - g.st_phik0)
        # M3: trunk balance (lean forward positive)
        lean = th - g.theta0
        s[HFL] += max(-(g.st_gainth_hfl * lean + g.st_gaindth_hfl * thd), 0.0) * share
        glu = max(g.st_gainth_glu * lean + g.st_gaindth_glu * thd, 0.0) * share
        s[GLU] += glu
        s[HAM] += g.st_sgain_glu_ham * glu
        # M4: the swing leg's hip torque, compensated
        if not self.in_contact[other]:
            so = self.stim[other]
            s[HFL] += g.st_sgain_cglu_hfl * so[GLU] + g.st_sgain_cham_hfl * so[HAM]
            s[GLU] += g.st_sgain_chfl_glu * so[HFL] + g.st_sgain_crf_glu * so[RF]
        # Transition: the other leg has touched down after this one
        if self.in_contact[0] and self.in_contact[1] and self.stance == other:
            fade = max(1.0 - g.tr_st_sup * shares[other], 0.0)
            s[VAS] *= fade
            s[GLU] *= fade
            s[HAM] *= fade
            s[HFL] += g.tr_sw * 0.5 * shares[other]
            s[BFSH] += g.tr_sw * 0.5 * shares[other]

    def _swing_stimulation(self, s: list[float], leg: int, geo: tuple, alpha_t: float, len_st: float) -> None:
        """A swing leg's muscle stimulations ``s`` (hip to the target angle ``alpha_t``, the knee's three phases),
        in place."""
        g = self.g
        _, phi_k, _, dphi_k, alpha, dalpha, length = geo
        s[:] = g.sw_pres
        err = alpha - alpha_t  # > 0: the leg is still behind its target
        if dalpha < g.sw_da_del:
            self.fast_swing[leg] = True
        if err < g.sw_a_del or (self.fast_swing[leg] and dalpha > g.sw_da_del):
            self.late_swing[leg] = True
        # swing hip
        s[HFL] += max(g.sw_alpgain_hfl * err + g.sw_dalpgain_hfl * dalpha, 0.0)
        s[GLU] += max(-g.sw_alpgain_glu * err - g.sw_dalpgain_glu * dalpha, 0.0)
        if not self.late_swing[leg]:
            # knee i: flex while the leg is long and swinging forward
            if length > g.l_clr * len_st:
                s[BFSH] += g.sw_dalpgain_bfsh * max(-dalpha, 0.0)
            # knee ii: damp the knee
            s[RF] += g.sw_dphikgain_rf * max(-dphi_k, 0.0)
            s[BFSH] += g.sw_dphikgain_bfsh * max(dphi_k, 0.0)
            s[VAS] += g.sw_sgain_rf_vas * max(s[RF] - g.sw_srf_thr, 0.0)
        else:
            # knee iii: brake the leg past its target
            s[HAM] += g.sw_alpgain_ham * max(-err, 0.0)
            s[BFSH] += g.sw_sgain_ham_bfsh * max(s[HAM] - g.sw_sham_thr, 0.0)
            # stance preparation: hold the hip where the leg meets alpha_t, extend the knee
            # (with the knee's bend and the trunk's pitch held, the hip's error is the leg's, err)
            s[HFL] += g.sw_phihgain_hfl * max(err, 0.0)
            s[GLU] += g.sw_phihgain_glu * max(-err, 0.0)
            s[VAS] += g.sw_phikgain_vas * max(g.sw_phik0 - phi_k, 0.0)

