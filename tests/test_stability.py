"""The stability study: a case's time-step sweep, what broke first, the map and its report."""
import json

import xarray as xr

from sphbench import cli
from sphbench.cases import load_case
from sphbench.stability import run_study, stability_map, study_runs, write_report

from test_bench import TINY     # the bench tests' tiny tank


def test_a_time_step_sweep_until_it_breaks(tmp_path):
    """The tiny tank at 1, 4 and 16 times its dt, and at 64 times, which its own output interval
    refuses: every factor is accounted for, the map's largest stable factor is the last of an
    unbroken run of 'ok', and the report has the map, every point and the figure."""
    case_file = tmp_path / "tiny_tank.toml"
    case_file.write_text(TINY.replace("[benchmark]", "[benchmark]\nstability_dt_factors = [1, 4, 16, 64]"))
    case = load_case(str(case_file))
    study = study_runs(case)
    assert [f for f, _ in study] == [1.0, 4.0, 16.0, 64.0]
    nominal = float(study[0][1].numerics["dt"])
    assert float(study[1][1].numerics["dt"]) == 4.0 * nominal
    assert isinstance(study[-1][1], Exception)                       # 64 dt > the output interval
    points = run_study([str(case_file)], ["isph-numba"], tmp_path / "runs")
    assert [p.factor for p in points] == [1.0, 4.0, 16.0, 64.0]
    assert points[-1].status == "refused"
    for p in points[:-1]:
        assert p.status in ("ok", "blew-up", "not run")
        if p.status == "blew-up":
            assert p.criterion and p.step >= 1
    (row,) = stability_map(points)
    ok_prefix = []
    for p in points:
        if p.status != "ok":
            break
        ok_prefix.append(p.factor)
    assert row["largest_stable_dt_over_nominal"] == (ok_prefix[-1] if ok_prefix else 0.0)
    assert row["broke_first"].startswith("x")
    # a run of the study is an experiment: it never stands for the case's matrix point
    with xr.open_dataset(points[0].path) as ds:
        assert "numerics.dt=" in ds.attrs["case_overrides"]
    path = write_report(points, tmp_path / "stability")
    text = path.read_text()
    assert "## The map" in text and "| tiny_tank | isph-numba |" in text and "refuses it" in text
    assert (tmp_path / "stability" / "dt_sweep.png").stat().st_size > 1000
    assert json.loads((tmp_path / "stability" / "stability.json").read_text())[0]["case"] == "tiny_tank"
    # and again: every run is reused (content-addressed), same points
    again = run_study([str(case_file)], ["isph-numba"], tmp_path / "runs")
    assert [(p.factor, p.status, p.path) for p in again] == [(p.factor, p.status, p.path) for p in points]


def test_stability_cli_without_a_study(tmp_path, capsys):
    case_file = tmp_path / "tiny_tank.toml"
    case_file.write_text(TINY)
    assert cli.main(["stability", "--cases", str(case_file), "--runs-dir", str(tmp_path / "r"),
                     "--reports-dir", str(tmp_path / "s")]) == 0
    assert "no case declares" in capsys.readouterr().out


VARIANT = """
[benchmark.stability_variants.deep]
set = ["parameters.H=0.03", "sweep.resolution=[6]"]
backends = ["isph-numba"]
why = "a deeper, coarser tank"
dt_factors = [1, 2]
"""


def test_a_hard_variant_is_the_case_with_its_overrides_swept_on_its_backends(tmp_path):
    """A variant runs the case with its overrides (here a deeper, coarser tank), over its own
    factors, on the backends it names, under the label CASE:VARIANT."""
    case_file = tmp_path / "tiny_tank.toml"
    case_file.write_text(TINY + VARIANT)
    points = run_study([str(case_file)], ["isph-numba", "wcsph-numba"], tmp_path / "runs")
    assert {p.case for p in points} == {"tiny_tank:deep"}          # no own sweep: only the variant
    assert {p.backend for p in points} == {"isph-numba"}
    assert [p.factor for p in points] == [1.0, 2.0]
    assert points[0].run_id == "tiny_tank[resolution=6]"
    with xr.open_dataset(points[0].path) as ds:
        assert json.loads(ds.attrs["resolved_parameters"])["parameters"]["H"] == 0.03
        assert ds.attrs["spacing_m"] == 0.03 / 6


def test_a_malformed_variant_is_refused_naming_the_key(tmp_path):
    from sphbench.cases import CaseError
    import pytest

    for text, said in ((VARIANT.replace('why = "a deeper, coarser tank"\n', ""), "missing required key 'why'"),
                       (VARIANT.replace("dt_factors", "dt_factor"), "stability_variants.deep.dt_factor: unknown key"),
                       (VARIANT.replace("dt_factors = [1, 2]", "dt_factors = [-1]"), "must be > 0"),
                       (VARIANT.replace("[benchmark.stability_variants.deep]", "[benchmark.stability_variants.2deep]"),
                        "a variant's name must be a letter")):
        case_file = tmp_path / "bad.toml"
        case_file.write_text(TINY + text)
        with pytest.raises(CaseError, match=said.replace(".", r"\.").replace("(", r"\(")):
            load_case(str(case_file))
    case_file.write_text(TINY + VARIANT.replace('"parameters.H=0.03"', '"geometry.fluid.3.material=\\"water\\""'))
    from sphbench.stability import studies
    with pytest.raises(CaseError, match=r"stability_variants\.deep\] set: .*must index one of the 1 entries"):
        studies(load_case(str(case_file)))


def test_every_shipped_variant_builds_its_runs():
    from sphbench.cases import case_names
    from sphbench.stability import studies

    labels = []
    for name in case_names():
        for st in studies(load_case(name)):
            runs = study_runs(st.case, st.factors)
            assert runs and not isinstance(runs[0][1], Exception), (st.label, runs[0][1])
            labels.append(st.label)
    assert {"dam_break:literal", "dam_break:coarse", "slope:viscous_x10", "drop_at_rest:water_20_periods"} <= set(labels)


def test_the_report_of_a_study_with_no_stable_run(tmp_path):
    """The seed read literally breaks at the smallest dt: the map says so and the figure is drawn."""
    from sphbench.stability import StabilityPoint

    points = [StabilityPoint("dam_break:literal", "isph-numba", "dam_break[resolution=20]", 0.5, "blew-up",
                             "correction-not-converged", 0.0119, 12, "front_rms_rel_dev", float("nan"), 0.3, ""),
              StabilityPoint("dam_break:literal", "isph-numba", "dam_break[resolution=20]", 1.0, "not run", "",
                             float("nan"), -1, "front_rms_rel_dev", float("nan"), float("nan"), "")]
    text = write_report(points, tmp_path).read_text()
    assert "| dam_break:literal | isph-numba | 0 | x0.5: correction-not-converged at t = 0.0119 s (step 12) |" in text
    assert (tmp_path / "dt_sweep.png").stat().st_size > 1000


def test_the_studys_runs_are_told_apart_from_other_experiments():
    from sphbench.stability import is_study_run

    assert is_study_run(['numerics.dt="0.5 * (0.1 * spacing / sqrt(g * n2 * a))"'])
    assert is_study_run('["sweep.resolution=[10]", "numerics.dt=\\"16.0 * (x)\\""]')
    assert not is_study_run(["numerics.dt=1e-4"]) and not is_study_run("[]") and not is_study_run("not json")


def test_a_backend_that_chooses_its_own_dt_is_not_swept(tmp_path, monkeypatch):
    """An external solver that takes its own time step (the PySPH adapter) would run the same
    thing at every factor: the study leaves it out, and runs nothing for it."""
    from sphbench.solvers.isph_numba.backend import ISPHNumba

    case_file = tmp_path / "tiny_tank.toml"
    case_file.write_text(TINY.replace("[benchmark]", "[benchmark]\nstability_dt_factors = [1, 4]"))
    monkeypatch.setattr(ISPHNumba, "follows_case_dt", False)
    assert run_study([str(case_file)], ["isph-numba"], tmp_path / "runs") == []
    assert not (tmp_path / "runs").exists()
