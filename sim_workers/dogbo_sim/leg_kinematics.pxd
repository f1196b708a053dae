# C-level signatures for the compiled build (Cython reads this beside leg_kinematics.py).
cdef double L, LENGTH_MIN, LENGTH_MAX
cpdef (double, double) foot_position(double a, double b)
cpdef (double, double, double, double) jacobian(double a, double b)
cpdef (double, double) inverse(double px, double pz)
cpdef (double, double) angle_rates(double a, double b, double vx, double vz)
