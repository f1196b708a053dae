# Marks simulation.py as compiled (setup.py's rule: a module with a .pxd). Its C types are declared in the
# module itself (cython.locals on Simulator.run and the tick's helpers, cython.declare for the tick's arrays),
# except the module's C constants, here.
cdef int _FOOT_LINK_0, _FOOT_LINK_1, _TRUNK_LINK
cdef double _FALL_HIP_HEIGHT, _FALL_PITCH, _FOLLOW_KP, _FOLLOW_KD
