# C-level declarations for the compiled build (Cython reads this beside actuators.py).
cimport cython

cdef double SWING_LEG_INERTIA, SEA_K_FF, SEA_KP, SEA_KD, ROTOR_INERTIA


cdef class Actuators:
    cdef public double limit, speed_limit, dt, k, b, inertia
    cdef public double torque[4]
    cdef public double rotor[4]
    cdef public double rotor_rate[4]
    cdef public bint all_torque

    @cython.locals(limit=double, wmax=double, hi=double, lo=double)
    cdef double _saturate(self, double u, double w) noexcept
    @cython.locals(i=int)
    cdef void start_swing(self, int leg, const double* motor_angles, const double* motor_rates) noexcept
    @cython.locals(i=int)
    cdef void start_stance(self, int leg, const double* motor_angles, const double* motor_rates) noexcept
    @cython.locals(i=int, w=double, defl_rate=double, tau_s=double, u=double)
    cdef int step(self, list cmd, int stance, const double* motor_angles, const double* motor_rates) except -1
