"""Hill-type virtual muscles (Geyer, Seyfarth and Blickhan 2003; Geyer and Herr 2010), the six of one
leg of the virtual neuromuscular controller (``vnmc_controller``): HFL (hip flexor), GLU (hip extensor),
HAM (hip extensor and knee flexor), RF (hip flexor and knee extensor), VAS (knee extensor) and BFSH (knee
flexor).

Each muscle-tendon unit is a contractile element (CE) in series with an elastic tendon (SE), with a
parallel elastic element (PE) that resists stretch beyond the optimal length and a buffer (BE) that keeps
the fibre from collapsing:

- activation: da/dt = (S - a) / tau, S the (delayed) stimulation clipped to [0.01, 1];
- CE force: a Fmax f_l(l_ce) f_v(v_ce), with f_l = exp(c |(l_ce - lopt) / (lopt w)|^3), c = ln 0.05, and
  the Hill curve f_v = (vmax - v) / (vmax + K v) when shortening (v < 0, vmax = -12 lopt/s), and
  N + (N - 1) (vmax + v) / (7.56 K v - vmax) when lengthening;
- tendon force: Fmax ((l_se - l_slack) / (l_slack eps_ref))^2 when stretched, 0 when slack;
- contraction dynamics: the tendon's force sets the fibre's velocity (the force-velocity curve inverted),
  which is integrated for l_ce.

Units: lengths in metres, velocities of the CE in lopt per second (negative: shortening), forces in N.
Constants: ``../shared/reference/atrias.md``.

Speed: the controller steps 12 muscles every millisecond, which in plain Python cost as much as the physics
(about 26 us a tick). The curves and the bank's step are compiled with numba (``njit``, IEEE arithmetic, no
fast-math; compiled once per machine and cached beside this file); called from Python, each function is
the same function, so the tests check exactly what the simulator runs.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from dogbo_sim.vnmc_parameters import MuscleConstants

TAU = 0.01  # excitation-contraction time constant, s
PRE_ACTIVATION = 0.01  # the lowest stimulation and activation
WIDTH = 0.56  # force-length width w
C_FL = math.log(0.05)  # f_l is 5% at lopt (1 +- w)
VMAX = -12.0  # lopt/s, negative: the fastest shortening
N_ECC = 1.5  # eccentric force enhancement
K_CURV = 5.0  # curvature of the concentric branch
EPS_REF = 0.04  # tendon strain at Fmax
NEWTON_ITERATIONS = 12  # at most, per tick, from the last tick's fibre velocity (_step_one says why)


@njit(cache=True)
def force_length(l_ce: float, l_opt: float) -> float:
    """f_l: 1 at the optimal length, 5% at lopt (1 +- w)."""
    x = abs((l_ce - l_opt) / (l_opt * WIDTH))
    return math.exp(C_FL * x * x * x)


@njit(cache=True)
def force_velocity(v: float) -> float:
    """f_v of the CE velocity v (lopt/s, negative shortening): 0 at vmax, 1 isometric, up to about N
    lengthening."""
    if v < 0.0:
        if v <= VMAX:
            return 0.0
        return (VMAX - v) / (VMAX + K_CURV * v)
    return N_ECC + (N_ECC - 1.0) * (VMAX + v) / (7.56 * K_CURV * v - VMAX)


@njit(cache=True)
def force_velocity_slope(v: float) -> float:
    """d f_v / d v (per lopt/s)."""
    if v < 0.0:
        if v <= VMAX:
            return 0.0
        d = VMAX + K_CURV * v
        return -(1.0 + K_CURV) * VMAX / (d * d)
    d = 7.56 * K_CURV * v - VMAX
    return (N_ECC - 1.0) * (d - (VMAX + v) * 7.56 * K_CURV) / (d * d)


def activation_closed_form(a0: float, stimulation: float, t: float) -> float:
    """a(t) under a constant stimulation: the activation ODE's exact solution."""
    return stimulation + (a0 - stimulation) * math.exp(-t / TAU)


@njit(cache=True)
def _step_one(state: np.ndarray, k: int, stimulation: float, l_mtu: float, dt: float, decay: float) -> float:
    """One muscle (row k of the bank's state) over one tick; returns its tendon force.

    The fibre's velocity follows the tendon's force, a stiff system: at low activation its time constant
    (the force-velocity slope over the tendon's stiffness) falls below a millisecond, and explicit steps
    of 1 ms (or 0.25 ms) give forces several times Fmax. So each tick solves the force balance
    ``a Fmax f_l f_v(v) + F_pe(l_ce + v dt) = F_se(l_mtu - l_ce - v dt)`` for the fibre's velocity v at the
    end of the tick (implicit Euler, f_l held from the tick's start) by Newton's method from the last
    tick's v, kept inside a bracket (bisecting when a step leaves it: the curve's kink at v = 0 and its
    flat end at vmax would otherwise make Newton cycle). Both sides are monotone in v (the left rises,
    the right falls), so the root is unique; at the velocity that slackens the tendon the residual is
    positive, which bounds the bracket from above.
    """
    f_max, l_opt, l_slack = state[k, F_MAX], state[k, L_OPT], state[k, L_SLACK]
    s = PRE_ACTIVATION if stimulation < PRE_ACTIVATION else (1.0 if stimulation > 1.0 else stimulation)
    a = state[k, ACT] + (s - state[k, ACT]) * decay  # exact discretization of the activation ODE
    state[k, ACT] = a
    l_ce = state[k, L_CE]
    ax = abs((l_ce - l_opt) / (l_opt * WIDTH))
    active = a * f_max * max(math.exp(C_FL * ax * ax * ax), 1e-3)
    span = l_opt * dt  # metres of fibre per (lopt/s) of velocity over the tick
    pe_k = f_max / (l_opt * WIDTH) ** 2
    se_k = f_max / (l_slack * EPS_REF) ** 2
    v_slack = max((l_mtu - l_slack - l_ce) / span, VMAX)
    lo, hi = VMAX, v_slack  # the root stays between them
    v = min(max(state[k, VEL], lo), hi)
    tol = 1e-4 * f_max
    for _ in range(NEWTON_ITERATIONS):
        l_new = l_ce + v * span
        dx = l_new - l_opt
        be = l_new - l_opt * (1.0 - WIDTH)
        stretch = l_mtu - l_new - l_slack
        # residual r(v) = CE + PE - BE - SE and its slope (every term rises with v)
        r = active * force_velocity(v)
        slope = active * force_velocity_slope(v)
        if stretch > 0.0:
            r -= se_k * stretch * stretch
            slope += 2.0 * se_k * stretch * span
        if dx > 0.0:
            r += pe_k * dx * dx
            slope += 2.0 * pe_k * dx * span
        if be < 0.0:  # buffer: below lopt (1 - w) the fibre resists further shortening
            r -= 4.0 * pe_k * be * be
            slope -= 8.0 * pe_k * be * span
        if abs(r) < tol:
            break
        if r > 0.0:
            hi = v
        else:
            lo = v
        step = v - r / slope if slope > 0.0 else lo - 1.0
        v = step if lo < step < hi else 0.5 * (lo + hi)  # Newton inside the bracket, else bisection
        if hi - lo < 1e-9:
            break
    state[k, VEL] = v
    l_ce += v * span
    state[k, L_CE] = l_ce
    stretch = l_mtu - l_ce - l_slack
    force = se_k * stretch * stretch if stretch > 0.0 else 0.0
    state[k, FORCE] = force
    return force


@njit(cache=True)
def step_bank(state: np.ndarray, stimulation: np.ndarray, l_mtu: np.ndarray, dt: float, decay: float) -> None:
    """Every muscle of the bank over one tick (forces into ``state[:, FORCE]``)."""
    for k in range(state.shape[0]):
        _step_one(state, k, stimulation[k], l_mtu[k], dt, decay)


# Columns of a bank's state: constants, then activation, fibre length and velocity, and tendon force.
F_MAX, L_OPT, L_SLACK, ACT, L_CE, VEL, FORCE = range(7)


class MuscleBank:
    """The state of several muscle-tendon units (one row each), stepped together."""

    def __init__(self, constants: tuple[MuscleConstants, ...] | list[MuscleConstants], l_mtu: list[float],
                 dt: float) -> None:
        self.dt = dt
        self.decay = 1.0 - math.exp(-dt / TAU)
        self.state = np.zeros((len(constants), 7))
        for k, (c, length) in enumerate(zip(constants, l_mtu, strict=True)):
            # At rest: the tendon at slack length (no force) unless the unit is shorter than that.
            self.state[k, :4] = (c.f_max, c.l_opt, c.l_slack, PRE_ACTIVATION)
            self.state[k, L_CE] = max(length - c.l_slack, 0.5 * c.l_opt)

    def step(self, stimulation: np.ndarray, l_mtu: np.ndarray) -> np.ndarray:
        """Advance one tick; the tendon forces (a view of the state)."""
        step_bank(self.state, stimulation, l_mtu, self.dt, self.decay)
        return self.state[:, FORCE]

    @property
    def activation(self) -> np.ndarray:
        return self.state[:, ACT]

    @property
    def fibre_length(self) -> np.ndarray:
        return self.state[:, L_CE]

    @property
    def force(self) -> np.ndarray:
        return self.state[:, FORCE]
