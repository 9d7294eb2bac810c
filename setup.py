"""The IK step's arithmetic in C, compiled at install (everything else is in pyproject.toml).

``ifrecon/ik/_ik.c`` is built with the platform's C compiler when ifrecon is installed from
source (wheels carry it built), so no IK use waits for a compiler and a whole trajectory runs
in one call (issue 14). It uses only Python's stable buffer protocol (no NumPy headers).
"""

from setuptools import Extension, setup

setup(ext_modules=[Extension("ifrecon.ik._ik", sources=["ifrecon/ik/_ik.c"],
                             extra_compile_args=["-O3", "-std=c99"])])
