"""numba kernels: integrators and recorders over arrays (see layout.py).

Importing the package, or :mod:`granpipe.kernels.layout`, loads no numba:
granpipe.resources sizes a run from the layout's constants at the workflow's
parse time, which imports nothing heavy. Every module here that compiles
takes ``njit`` from :mod:`granpipe.kernels.compiled`, which first points
numba's cache at the folder of the kernel sources' digest
(tests/test_kernel_cache.py checks each module's compiled functions).
"""
