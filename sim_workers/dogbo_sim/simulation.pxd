# Marks simulation.py as compiled (setup.py's rule: a module with a .pxd). Its C types are declared in the
# module itself (cython.locals on Simulator.run, cython.declare for the tick's arrays).
