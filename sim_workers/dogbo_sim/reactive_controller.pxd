# C-level declarations for the compiled build (Cython reads this beside reactive_controller.py).
cimport cython

cdef double SWING_KP, SWING_KD, SWING_APEX, FIRST_STEP_APEX, SWING_END_DEPTH, FOOT_PLACEMENT_LIMIT
cdef double MIN_FEEDFORWARD_SWING_TIME, TOUCHDOWN_LOAD, XP_FREEZE_FRACTION
cdef int VELOCITY_WINDOW_TICKS


@cython.locals(T=double, dx=double, c3=double, c4=double, c5=double, pos=double, vel=double)
cdef (double, double) _quintic(double x0, double v0, double x1, double v1, double duration, double t)
cdef (double, double) _smoothstep(double u)


cdef class ReactiveController:
    cdef public object g
    cdef public double k, T, C, K_pt, K_dt, theta_des, z_des, K_pz, K_dz
    cdef public double dt, mass, com_offset, weight, swing_start_time, target_speed
    cdef public double swing_start_x, swing_start_z, swing_start_vx, swing_start_vz
    cdef public int stance
    cdef public bint swing_lifted, first_step
    cdef double _a[2]
    cdef double _b[2]
    cdef double _ad[2]
    cdef double _bd[2]
    cdef double _x_hist[30]  # VELOCITY_WINDOW_TICKS
    cdef int _hist_i
    cdef bint _hist_filled, _pending_liftoff, _has_xp
    cdef double _xp

    @cython.locals(x=double, z=double, th=double, xd=double, zd=double, thd=double, s_th=double, c_th=double,
                   xc=double, zc=double, zcd=double, v=double, sw=int, touchdown=bint, elapsed=double,
                   swing_time=double, tau_a=double, tau_b=double, d=double, xp=double)
    cpdef tuple control(self, double t, list q, list qd, tuple foot_loads, double ground_z)
    # The tick's parts (control calls them at C speed).
    @cython.locals(i=int, old=double)
    cdef double _forward_speed(self, double xc, double xd, double c_th, double thd) noexcept
    @cython.locals(leg=int, a=double, ad=double)
    cdef void _read_legs(self, list q, list qd, double th, double thd) except *
    @cython.locals(touchdown=bint)
    cdef bint _switch_at_touchdown(self, double t, double swing_load, double v, double elapsed,
                                   double swing_time) noexcept
    @cython.locals(a=double, b=double, fx_rel=double, fz_rel=double, h=double, d=double, fz=double, fx=double,
                   j11=double, j12=double, j21=double, j22=double, tau_a_abs=double, tau_b_abs=double)
    cdef (double, double, double) _stance_torques(self, double x, double z, double th, double thd, double xc,
                                                  double zc, double zcd)
    @cython.locals(t_ff=double, xp=double)
    cdef double _foot_placement(self, double v, double d, double elapsed, double swing_time) noexcept
    @cython.locals(a=double, b=double, ad=double, bd=double, px=double, pvx=double, apex=double, half=double,
                   lift_z=double, u=double, du=double, fz_world=double, fz_rate=double, end=double, pz=double,
                   pvz=double, a_des=double, b_des=double, ad_des=double, bd_des=double, tau_a=double, tau_b=double)
    cdef (double, double) _swing_torques(self, int sw, double xp, double v, double z, double zd, double elapsed,
                                         double swing_time, double ground_z)
    @cython.locals(a=double, b=double, ad=double, bd=double, px=double, pz=double, j11=double, j12=double,
                   j21=double, j22=double)
    cdef void _start_swing(self, double t, int leg, double v) noexcept
