"""Build of the optional C kernels (everything else is in pyproject.toml).

``optional=True``: where no C compiler is available the install still succeeds and sdsrm falls
back to its numpy code (``sdsrm.native.AVAILABLE`` is then False).
"""

from setuptools import Extension, setup

setup(ext_modules=[Extension("sdsrm._native", ["sdsrm/_native.c"], optional=True, extra_compile_args=["-O3"])])
