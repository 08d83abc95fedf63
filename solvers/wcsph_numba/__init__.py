"""``wcsph-numba``: weakly compressible SPH (see ``backend``)."""
