"""``compiled``: the one way a function of ``solvers`` is compiled, numba's ``njit`` with every
option stated that numba would otherwise take from the caller.

Numba compiles a function that another compiled function calls with the *caller's*
``fastmath``, ``error_model`` and ``forceinline`` unless the function states them itself
(``numba.core.targetconfig.Flags.inherit_if_not_set``), and its disk cache keys a compiled
function by its argument types only.  A kernel helper (``kernels.m4_slope``) first compiled
for a ``fastmath`` pair loop keeps reassociated arithmetic for every later caller, in that
process and from the cache, and a function that inlines it is compiled differently.  So the
machine code of ``isph_ppe.projection_operators.morris_matrix`` depended on which case had
filled the cache first (one multiplication order in the inlined slope), and, through a chaotic
run, so did the result: the dam break at a/dx = 20 on ``isph-ppe`` gave a front RMS of 13.5 %
or 14.0 % from the same source (issue 17, stop 29).  With every inheritable option stated, a
function's code is a function of its source and argument types alone, whatever was compiled
before it; ``tests/test_compiled_options.py`` checks that every compiled function of the
package is made here.
"""
from numba import njit

#: the options numba inherits from a caller when a function leaves them unset (numba 0.68),
#: and the value every function of ``solvers`` states instead (numba's own defaults)
STATED = {"error_model": "python", "forceinline": False}


def options(*, parallel: bool = False, fastmath=False, inline: str = "never") -> dict:
    """The options of ``compiled``: ``cache``, ``parallel``, ``fastmath`` (default off: IEEE
    arithmetic as written; ``kernels.PAIR_SUM`` for a pair loop), ``inline``, and ``STATED``, so
    that none is inherited from a caller.  ``inline = "always"`` inlines the function at numba's
    IR level, where its arithmetic takes each caller's ``fastmath`` (the caller's own, so still
    the same whatever was compiled before)."""
    return dict(cache=True, parallel=parallel, fastmath=fastmath, inline=inline, **STATED)


def compiled(**kwargs):
    """``njit`` with ``options(**kwargs)``: the decorator of every compiled function of ``solvers``."""
    return njit(**options(**kwargs))
