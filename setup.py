"""The compiled part of the simulator: the 1 kHz tick loop and what it calls (pyproject.toml has the rest).

Cython compiles four plain-Python modules with the C types of their ``.pxd`` files beside them, and
``bullet.pyx``, which drives Bullet through the C API of pybullet's own library. Floating-point contraction
is off so that the compiled arithmetic rounds as CPython's does (tests/sim_workers/test_golden_runs.py).
"""

from Cython.Build import cythonize
from setuptools import Extension, setup

SOURCES = ["leg_kinematics.py", "actuators.py", "reactive_controller.py", "simulation.py", "bullet.pyx"]

extensions = [
    Extension(f"dogbo_sim.{name.rsplit('.', 1)[0]}", [f"sim_workers/dogbo_sim/{name}"],
              extra_compile_args=["-O2", "-ffp-contract=off"])
    for name in SOURCES
]

setup(ext_modules=cythonize(extensions, compiler_directives={"language_level": 3, "annotation_typing": False},
                            quiet=True))
