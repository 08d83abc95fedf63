"""A 2D sessile drop under surface tension alone (no gravity) on a flat wall: a
circular cap.

* Shape: with no gravity the interface has one constant curvature (Young-Laplace),
  so it is an arc of a circle.  A cap of base half-width a and height h has the
  radius  R = (a^2 + h^2) / (2 h)  and the contact angle theta (measured in the
  liquid) with  cos(theta) = (R - h) / R  (elementary geometry of the circular
  segment).
* Pressure: the interior pressure above the gas is  dp = gamma / R  in 2D (Young
  1805; Laplace 1806), whatever the contact angle.
* Contact angle at equilibrium: Young's equation, cos(theta_e) = (gamma_sg -
  gamma_sl) / gamma (Young 1805, "An essay on the cohesion of fluids", Phil.
  Trans. R. Soc. Lond. 95, 65-87).  A *neutral* wall (gamma_sg = gamma_sl) has
  theta_e = 90 degrees: a half-disc standing on it is in equilibrium.
"""
from __future__ import annotations

import math


def cap_radius(half_width: float, height: float) -> float:
    """Radius [m] of the circular cap of base half-width a and height h."""
    return (half_width ** 2 + height ** 2) / (2.0 * height)


def contact_angle_deg(half_width: float, height: float) -> float:
    """Contact angle [degrees] of that cap, in the liquid (90 for a half-disc)."""
    R = cap_radius(half_width, height)
    return math.degrees(math.acos(max(-1.0, min(1.0, (R - height) / R))))


def neutral_contact_angle_deg() -> float:
    """Young's equilibrium angle on a wall whose solid-gas and solid-liquid tensions are equal."""
    return 90.0
