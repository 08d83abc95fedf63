"""`sphbench compile`: which loop families it compiles, and that two processes never compile
the same piece at once."""
from sphbench.cases import case_names
from sphbench.compile_cache import _next, families


def _fam(name, *parts):
    return ("isph-numba", name, name, frozenset(parts))


def test_a_family_sharing_a_piece_in_compilation_waits_for_it():
    freezing, slope = _fam("freezing", "cap", "thermal"), _fam("slope", "cap")
    dam, tank = _fam("dam", "loop"), _fam("tank", "wloop")
    waiting = [slope, dam, tank, freezing]
    assert _next(waiting, set(), set()) is freezing                    # the most pieces first
    assert _next([slope, dam, tank], {"cap", "thermal"}, set()) in (dam, tank)
    assert _next([slope], {"cap", "thermal"}, {"loop", "wloop"}) is None   # waits: its loop is being compiled
    assert _next([slope], set(), {"cap", "thermal", "loop"}) is slope      # then loads it from the cache


def test_the_case_files_make_distinct_families_and_the_capillary_ones_share_their_loop():
    fams = families(case_names(), ["isph-numba", "wcsph-numba"])
    assert len({(b, p) for b, _, p, _ in fams}) == len(fams)
    for backend, case, physics, parts in fams:
        if backend == "isph-numba" and "surface_tension" in physics.split("+"):
            assert "isph-numba:loop-capillary" in parts, case
    assert any(parts == frozenset({"wcsph-numba:loop"}) for _, _, _, parts in fams)
