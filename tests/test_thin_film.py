"""The slope's lubrication model (reference_data/thin_film_slope.py) against Huppert's (1982)
similarity solution, which it must reproduce when its extra terms are dropped, and its
volume, which it must keep."""
import math

import numpy as np

from sphbench.reference_data import huppert_slope as huppert
from sphbench.reference_data import thin_film_slope as film

AREA, NU, THETA, G = 5e-4, 98e-6, math.radians(19.5), 9.8   # the seed's block of KF-96-100cs


def test_from_huppert_profile_the_kinematic_wave_stays_on_huppert_front():
    """Started on Huppert's profile at 0.5 s, without the hydrostatic term, the front follows
    x_N ~ t^(1/3) (the solver's own volume, 0.1 % in the precursor film, moves it by 0.03 %)."""
    t0 = 0.5
    sol = film.solve(0.05, 0.01, 0.6, THETA, NU, G, [0.0, 1.0, 2.0], cells=600, hydrostatic=False,
                     initial=lambda x: huppert.thickness(x, t0, AREA, NU, THETA, G), front_threshold=1e-4)
    exact = huppert.front_position(t0 + sol.t, AREA, NU, THETA, G)
    assert np.all(np.abs(sol.front / exact - 1.0) < 0.01)
    assert abs(sol.volume[-1] / sol.volume[0] - 1.0) < 1e-8


def test_the_release_from_the_block_is_slowed_by_the_films_own_pressure_and_converges():
    """From the 50 mm x 10 mm block, with the along-slope pressure term: behind Huppert's
    long-time front at 2.5 s, and the same within 0.5 % on two grids."""
    fronts = []
    for cells in (300, 600):
        sol = film.solve(0.05, 0.01, 0.6, THETA, NU, G, [0.0, 2.5], cells=cells)
        assert abs(sol.volume[-1] / sol.volume[0] - 1.0) < 1e-8
        fronts.append(sol.front[-1])
    assert fronts[1] < huppert.front_position(2.5, AREA, NU, THETA, G)
    assert abs(fronts[1] / fronts[0] - 1.0) < 0.005
