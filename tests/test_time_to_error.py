"""The report's wall-time-to-error table, on rows whose answer is worked out by hand."""
from sphbench.report import time_to_error


def _row(label, error, wall, status="ok", gates="pass"):
    return {"label": label, "front_rms_rel_dev": error, "wall_time_s": wall, "status": status, "gates": gates}


def test_each_level_gets_each_backends_cheapest_run_at_or_below_it():
    rows = [_row("a", 0.20, 1.0), _row("a", 0.10, 10.0), _row("a", 0.12, 30.0),   # a finer run, dearer and worse
            _row("b", 0.15, 2.0, gates="FAIL: wall_crossings"),                       # counted, marked
            _row("b", 0.05, 99.0, status="blew-up")]                                   # not finished: not counted
    table = time_to_error(rows, "front_rms_rel_dev")
    assert list(table["front_rms_rel_dev"]) == [0.2, 0.15, 0.12, 0.1]
    assert list(table["a"]) == ["1 s", "10 s", "10 s", "10 s"]
    assert list(table["b"]) == ["2 s *", "2 s *", "-", "-"]


def test_fewer_than_two_finished_runs_make_no_table():
    assert time_to_error([_row("a", 0.2, 1.0), _row("b", 0.1, 2.0, status="blew-up")], "front_rms_rel_dev") is None
