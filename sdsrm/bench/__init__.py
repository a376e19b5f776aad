"""Benchmarks of SDS-RM: the Riemannian LASA benchmark, data efficiency, goal vs fixed tangent
space on S^2, and the ``sdsrm-bench`` command line (see :mod:`sdsrm.bench.cli`)."""
