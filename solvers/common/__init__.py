"""Numerics shared between backends: compiled numba functions on particle arrays
(kernels, neighbour search, density, pressure gradient, viscosity, walls, free
surface, surface tension, heat conduction, ...).  Nothing here knows about case files.

Importing this package launches numba's thread pool (``numba.get_num_threads``).
A cached, serial njit function that calls a parallel one (``neighbours.build_list``,
the step loops) segfaulted here (numba 0.68) when it was the process's first
parallel call: loaded from the cache, it runs the parallel region before any
dispatcher has launched the pool.
"""
import numba

numba.get_num_threads()
