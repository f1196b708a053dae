"""The compiled part of the simulator: the 1 kHz tick loop and what it calls (pyproject.toml has the rest).

Cython compiles four plain-Python modules with the C types of their ``.pxd`` files beside them, and
``bullet.pyx``, which drives Bullet through the C API of pybullet's own library. Floating-point contraction
is off so that the compiled arithmetic rounds as CPython's does (tests/sim_workers/test_golden_runs.py).
"""

from pathlib import Path

from Cython.Build import cythonize
from setuptools import Extension, setup

PACKAGE = Path("sim_workers/dogbo_sim")
# One rule: a module with a .pxd beside it is compiled (its .pyx, or else its .py).
SOURCES = sorted(p.with_suffix(".pyx") if p.with_suffix(".pyx").exists() else p.with_suffix(".py")
                 for p in PACKAGE.glob("*.pxd"))

extensions = [Extension(f"dogbo_sim.{source.stem}", [str(source)], extra_compile_args=["-O2", "-ffp-contract=off"])
              for source in SOURCES]

setup(ext_modules=cythonize(extensions, compiler_directives={"language_level": 3, "annotation_typing": False},
                            quiet=True))
