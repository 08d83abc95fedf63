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


def test_stored_fronts_are_the_solvers_own_and_grid_independent():
    """The stored fronts (``thin_film_slope_fronts.csv``, drawn in the slope report) are what the
    solver gives today on the coarsest grid (recomputed here at 19.5 degrees); at every angle,
    with and without surface tension, the finest two grids agree within 0.3 % of L at 2.5 s
    (the coarsest is within 0.7 % of the finest), the front never recedes, and a steeper plate
    carries it further."""
    sol = film.solve(0.05, 0.01, 0.6, THETA, NU, G, [0.0, 1.0, 2.5], cells=film.FRONT_GRIDS[0])
    t, L, finest, spread = film.load_fronts(19.5)
    stored = np.interp(sol.t, t, L[film.FRONT_GRIDS[0]])
    assert np.allclose(stored, sol.front - 0.05, rtol=1e-5, atol=1e-7)
    finals = []
    for theta in (12.7, 19.5, 26.3, 33.1):
        for tension in (False, True):
            t, L, finest, spread = film.load_fronts(theta, tension)
            assert spread[-1] < 0.007 * finest[-1]
            assert abs(L[film.FRONT_GRIDS[1]][-1] - finest[-1]) < 0.003 * finest[-1]
            assert np.all(np.diff(finest) >= -1e-9)
        finals.append(finest[-1])
    assert np.all(np.diff(finals) > 0)


def test_the_slope_metric_finds_the_stored_front_only_for_the_flow_it_is_of():
    """``metrics.slope.lubrication_front`` (drawn in the slope report) returns the stored finest
    front for the case's block, oil and g at a stored angle, and nothing for another oil or angle."""
    import math

    from sphbench.metrics import slope as slope_metrics

    f = film.STORED_FLOW
    flow = {"theta": math.radians(19.5), "g": f["g"], "nu": f["nu"], "exit_x": f["length"]}
    block = {"size": [f["length"], f["height"]]}
    t, L = slope_metrics.lubrication_front(flow, block)
    t_ref, _, finest, _ = film.load_fronts(19.5)
    np.testing.assert_array_equal(t, t_ref)
    np.testing.assert_array_equal(L, finest)
    assert slope_metrics.lubrication_front({**flow, "nu": 2 * f["nu"]}, block) is None
    assert slope_metrics.lubrication_front({**flow, "theta": math.radians(20.0)}, block) is None
