"""The optional C extensions of fishocp; everything else is declared in pyproject.toml.

Both kernels are plain C99 with the CPython API only (no numpy headers).  They are optional:
without a C compiler the install still succeeds and fishocp uses the numpy paths, which give
the same numbers (tests/test_jerk_compiled.py).  ``-ffp-contract=off`` keeps the compiler from
fusing multiply-adds, so every operation rounds as numpy's does.
"""
from setuptools import Extension, setup

FLAGS = ["-O3", "-fno-math-errno", "-ffp-contract=off"]

setup(ext_modules=[
    # the rest-to-rest profiles (fishocp.methods.jerk_profiles)
    Extension("fishocp.methods._jerk_rest_c", ["fishocp/methods/_jerk_rest_c.c"], extra_compile_args=FLAGS,
              optional=True),
    # profiles between arbitrary states: brake, extremal chain (jerk_rows, jerk_chain, jerk_general)
    Extension("fishocp.methods._jerk_general_c", ["fishocp/methods/_jerk_general_c.c"],
              depends=["fishocp/methods/_jerk_chain.h"], extra_compile_args=FLAGS, optional=True),
])
