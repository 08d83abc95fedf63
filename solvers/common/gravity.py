"""Body force: the gravity ramp of Adami, Hu & Adams (2012), section 6.

Switching gravity on at full strength at t = 0 sends an acoustic shock
through a fluid at rest; a case may ask for it to be ramped in over
``ramp`` seconds instead:

    g(t) = g * 1/2 (sin((t/ramp - 1/2) pi) + 1)   for t < ramp,   g   after.
"""
import math

from .compiled import compiled


@compiled()
def gravity_factor(t, ramp):
    """The factor g(t)/g (1 for ``ramp`` <= 0 or t >= ramp)."""
    if ramp <= 0.0 or t >= ramp:
        return 1.0
    return 0.5 * (math.sin((t / ramp - 0.5) * math.pi) + 1.0)
