"""Case files: every malformed input gives one exact, one-line CaseError naming
the file, the key and what is allowed; overrides, sweeps and expressions.

Each bad file is the real hydrostatic case with one thing broken.
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from sphbench import cli
from sphbench.cases import CASES_DIR, CaseError, load_case
from sphbench.metrics import declared_names
from sphbench.expressions import ExpressionError, evaluate
from sphbench.materials import load_library
from sphbench.metrics import REFERENCES

HYDROSTATIC = CASES_DIR / "hydrostatic.toml"
# the real case with a plain-number dt and gravity, so that the edits below stay stable
# when the case's expressions change
BASE = re.sub(r'^gravity = .*$', 'gravity = 9.81', re.sub(r'^dt = .*$', 'dt = 2.0e-4', HYDROSTATIC.read_text(),
              flags=re.M), flags=re.M)

RESOLUTION_LINES = 'resolution = 40              # particles across the depth\nresolution_length = "H"'
SWEEP = "[sweep]\nresolution = [40, 20, 80]\n"
NUMERICS_KEYS = ("spacing, resolution, resolution_length, h_factor, kernel_support, dt, "
                 "density_tolerance, surface_threshold")
SECTIONS = "case, physics, numerics, time, geometry, benchmark, gates, parameters, metrics, backend, sweep"
MODULES = "gravity, viscosity, free_surface, surface_tension, heat_conduction, solidification"


def edit(*pairs: tuple[str, str], text: str = BASE) -> str:
    """``text`` with each (old, new) replaced once; old must occur exactly once."""
    for old, new in pairs:
        assert text.count(old) == 1, f"{old!r} occurs {text.count(old)} times in the case file"
        text = text.replace(old, new)
    return text


def spacing_case(spacing: str) -> str:
    """The hydrostatic case with a fixed spacing instead of a resolution sweep (and so no
    resolutions in its benchmark matrices)."""
    text = edit((RESOLUTION_LINES, f"spacing = {spacing}"), (SWEEP, ""))
    return re.sub(r"\n(quick|default) = \{ resolution = [^}]*\}[^\n]*", "", text)


def write(tmp_path: Path, text: str, name: str = "bad.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def error(path: Path, overrides=None) -> str:
    """The CaseError message of loading and resolving ``path`` (every run)."""
    with pytest.raises(CaseError) as exc:
        load_case(str(path), overrides).runs()
    msg = str(exc.value)
    assert "\n" not in msg
    return msg


def test_the_hydrostatic_case_itself_is_valid():
    case = load_case(str(HYDROSTATIC))
    runs = case.runs()
    assert [r.run_id for r in runs] == ["hydrostatic[resolution=40]", "hydrostatic[resolution=20]",
                                        "hydrostatic[resolution=80]"]


# (id, bad file text, expected message after "{path}: ")
BAD_FILES = [
    ("misspelt key", edit((RESOLUTION_LINES, RESOLUTION_LINES + "\nspcing = 0.001")),
     f"[numerics] key 'spcing': unknown key (did you mean 'spacing'?); allowed: {NUMERICS_KEYS}"),
    ("unknown key, no suggestion", edit(("dt = 2.0e-4", "dt = 2.0e-4\ncourant = 0.2")),
     f"[numerics] key 'courant': unknown key; allowed: {NUMERICS_KEYS}"),
    ("negative spacing", spacing_case("-0.001"),
     "[numerics] spacing: must be > 0, got -0.001"),
    ("zero dt", edit(("dt = 2.0e-4", "dt = 0"), ),
     "[numerics] dt: must be > 0, got 0"),
    ("h_factor above its maximum", edit(("h_factor = 2.0 ", "h_factor = 5.0 ")),
     "[numerics] h_factor: must be <= 4, got 5"),
    ("negative gravity", edit(("gravity = 9.81", "gravity = -9.81")),
     "[physics] gravity: must be >= 0, got -9.81"),
    ("not-a-number dt", edit(("dt = 2.0e-4", "dt = nan")),
     "[numerics] dt: must be a finite number, got nan"),
    ("infinite end", edit(("end = 2.0", "end = inf")),
     "[time] end: must be a finite number, got inf"),
    ("string that is not an expression", edit(("dt = 2.0e-4", 'dt = "fast"')),
     "[numerics] dt: must be a number or an expression of [parameters]: "
     "unknown name 'fast' in 'fast'; parameters: H, W, g, spacing"),
    ("string with a unit", edit(("dt = 2.0e-4", 'dt = "2e-4 s"')),
     "[numerics] dt: must be a number or an expression of [parameters]: cannot parse expression '2e-4 s'"),
    ("boolean for a number", edit(("dt = 2.0e-4", "dt = true")),
     "[numerics] dt: must be a number (or an expression string), got True"),
    ("number for a string", edit(('kernel_support = "2h"', "kernel_support = 2")),
     "[numerics] kernel_support: must be a string, got 2"),
    ("string outside its choices", edit(('kernel_support = "2h"', 'kernel_support = "3h"')),
     "[numerics] kernel_support: must be one of '2h', 'h', got '3h'"),
    ("list where a table is", "time = [2.0, 0.02]\n" + edit(("[time]\nend = 2.0\noutput_interval = 0.02\n", "")),
     "[time]: must be a table, got list"),
    ("list where a free table is", "sweep = [40, 20]\n" + edit((SWEEP, "")),
     "[sweep]: must be a table, got list"),
    ("table where an array of tables is", edit(("[[geometry.fluid]]", "[geometry.fluid]")),
     "[geometry] fluid: must be an array of tables ([[geometry.fluid]])"),
    ("[gates] as a table", edit(("[[gates]]\nmetric = \"pressure_l2_of_time_mean\"",
                                  "[gates]\nmetric = \"pressure_l2_of_time_mean\"")).split("[[gates]]")[0],
     "[gates]: must be an array of tables, one [[gates]] per gate"),
    ("vector of three", edit(('origin = [0.0, 0.0]\nsize = ["W", "H"]', 'origin = [0.0, 0.0, 0.0]\nsize = ["W", "H"]')),
     "[[geometry.fluid]] #1 origin: must be a pair [x, y] of numbers or expressions, got [0.0, 0.0, 0.0]"),
    ("unknown section", BASE + "\n[solver]\ntolerance = 1e-6\n",
     f"top-level key 'solver': unknown section; allowed: {SECTIONS}"),
    ("misspelt section", BASE + "\n[metric]\nwindow = [1.0, 2.0]\n",
     f"top-level key 'metric': unknown section (did you mean 'metrics'?); allowed: {SECTIONS}"),
    ("unknown physics module", edit(('"viscosity"', '"viscocity"')),
     f"[physics] modules: unknown entry 'viscocity' (did you mean 'viscosity'?); allowed: {MODULES}"),
    ("missing required key", edit(("end = 2.0\n", "")),
     "[time]: missing required key 'end' (physical end time [s])"),
    ("missing required section", edit(("[time]\nend = 2.0\noutput_interval = 0.02\n", "")),
     "[time]: missing required section"),
    ("missing case name", edit(('name = "hydrostatic"\n', "")),
     "[case]: missing required key 'name' (case identifier (the file's stem by convention; it names the results' folder))"),
    ("case name that leaves the results folder", edit(('name = "hydrostatic"', 'name = "../../x"')),
     "[case] name: must be a letter, then up to 63 letters, digits, '_' or '-', got '../../x'"),
    ("both spacing and resolution", edit((RESOLUTION_LINES, RESOLUTION_LINES + "\nspacing = 0.001")),
     "[numerics]: give exactly one of 'spacing' and 'resolution'"),
    ("resolution without its length", edit(('\nresolution_length = "H"', "")),
     "[numerics]: 'resolution' needs 'resolution_length' (the length it divides)"),
    ("no fluid", edit(('[[geometry.fluid]]\nname = "water"\nmaterial = "water"\norigin = [0.0, 0.0]\nsize = ["W", "H"]\n', "")),
     "[geometry]: needs at least one [[geometry.fluid]] block"),
    ("unknown material", edit(('material = "water"', 'material = "watr"')),
     "[[geometry.fluid]] #1 material: unknown material 'watr' (did you mean 'water'?); "
     "the library (materials.toml) has: " + ", ".join(sorted(load_library()))),
    ("unknown name in a parameter", edit(('W = "2 * H"', 'W = "2 * Hh"')),
     "[parameters] W: unknown name 'Hh' in '2 * Hh'; parameters: H, W, g"),
    ("unknown name in the geometry", edit(('size = ["W", "1.5 * H"]', 'size = ["W", "1.5 * depth"]')),
     "[[geometry.tank]] #1 size: must be a number or an expression of [parameters]: "
     "unknown name 'depth' in '1.5 * depth'; parameters: H, W, g"),
    ("circular parameters", edit(("H = 0.04 ", 'H = "W / 2" ')),
     "[parameters]: circular definitions: H, W depend on each other"),
    ("refused expression", edit(('W = "2 * H"', 'W = "__import__(\'os\').getpid()"')),
     "[parameters] W: not allowed in an expression: \"__import__('os').getpid()\" in \"__import__('os').getpid()\""),
    ("wrong arguments of a function", edit(('W = "2 * H"', 'W = "sqrt(H, 2)"')),
     "[parameters] W: cannot evaluate 'sqrt(H, 2)': math.sqrt() takes exactly one argument (2 given)"),
    ("non-positive size", edit(('size = ["W", "H"]', 'size = ["W", "-H"]')),
     "[[geometry.fluid]] #1 size: must be positive, got [0.08, -0.04]"),
    ("bad wall_layers", edit(("[[geometry.fluid]]", '[geometry]\nwall_layers = "two"\n\n[[geometry.fluid]]')),
     "[geometry] wall_layers: must be 'auto' or a whole number from 1 to 20 as a string, got 'two'"),
    ("output interval shorter than a step", edit(("output_interval = 0.02", "output_interval = 0.0001"), ("end = 2.0", "end = 0.01")),
     "[time] output_interval: must be at least one time step dt = 0.0002 s, got 0.0001 s"),
    ("end not a whole number of intervals", edit(("end = 2.0", "end = 2.01")),
     "[time] end: must be a whole number of output intervals (0.02 s), got 2.01 s"),
    ("sweep key that names nothing", edit((SWEEP, SWEEP + "width = [0.08, 0.16]\n")),
     "[sweep] key 'width': must name a [parameters] entry or 'resolution'; allowed: H, W, g, resolution"),
    ("misspelt sweep key", edit((SWEEP, "[sweep]\nresolutoin = [40, 20, 80]\n")),
     "[sweep] key 'resolutoin': must name a [parameters] entry or 'resolution' (did you mean 'resolution'?); "
     "allowed: H, W, g, resolution"),
    ("resolution sweep without resolution", edit((RESOLUTION_LINES, "spacing = 0.001")),
     "[sweep] resolution: needs [numerics] resolution (not spacing)"),
    ("empty sweep", edit((SWEEP, "[sweep]\nresolution = []\n")),
     "[sweep] resolution: must be a non-empty list of numbers, got []"),
    ("gate bound as an expression", edit(("max = 0.05", 'max = "five"')),
     "[[gates]] #1 max: must be a number (not an expression), got 'five'"),
    ("gate without why", edit(('max = 0\nwhy = "no particle may cross a wall"', "max = 0")),
     "[[gates]] #5: missing required key 'why' (the bound's justification)"),
    ("unknown reference", edit(('reference = "hydrostatic"', 'reference = "hydrostatc"')),
     "[case] reference: no metric module 'hydrostatc' (did you mean 'hydrostatic'?); known: "
     + ", ".join(sorted(REFERENCES))),
    ("unknown metrics parameter", edit(("window = [1.0, 2.0]", "windw = [1.0, 2.0]")),
     "[metrics] key 'windw': unknown key for reference 'hydrostatic' (did you mean 'window'?); allowed: window"),
    ("gate on a metric the reference does not compute",
     edit(('[[gates]]\nmetric = "pressure_l2_of_time_mean"', '[[gates]]\nmetric = "pressure_l2_of_time_men"')),
     "[[gates]] #1 metric: no metric 'pressure_l2_of_time_men' for reference 'hydrostatic' (did you mean "
     "'pressure_l2_of_time_mean'?); allowed: " + ", ".join(sorted(declared_names("hydrostatic")))),
    ("backend options not a table", edit(('[backend.isph-numba]\nvariant = "default"', '[backend]\nvariant = "default"')),
     "[backend]: must hold one table per backend, e.g. [backend.isph-numba]"),
]


@pytest.mark.parametrize("text, expected", [b[1:] for b in BAD_FILES], ids=[b[0] for b in BAD_FILES])
def test_bad_case_file_gives_exact_one_line_message(tmp_path, text, expected):
    path = write(tmp_path, text)
    assert error(path) == f"{path}: {expected}"


def test_invalid_toml(tmp_path):
    text = edit(("end = 2.0", "end = 2.0 s"))
    line = text.splitlines().index("end = 2.0 s") + 1
    path = write(tmp_path, text)
    assert error(path) == (f"{path}: not valid TOML: Expected newline or end of document after a statement "
                           f"(at line {line}, column 11)")


def test_missing_file_and_unknown_case_name(tmp_path):
    path = tmp_path / "nothere.toml"
    assert error(path) == f"{path}: no such case file"
    with pytest.raises(CaseError) as exc:
        load_case("hydrostatc")
    # the closest name first (hydrostatic_long_rest is close too)
    assert str(exc.value).startswith(f"no case named 'hydrostatc' in {CASES_DIR} (did you mean hydrostatic")
    assert "; cases: " in str(exc.value) and "dam_break" in str(exc.value)


# ---------------------------------------------------------------- the command line

CLI_BAD = [b for b in BAD_FILES if b[0] in (
    "misspelt key", "negative spacing", "string that is not an expression", "list where a table is",
    "unknown section", "unknown physics module", "missing required key", "unknown material",
    "unknown name in a parameter", "output interval not a whole number of steps", "sweep key that names nothing")]


@pytest.mark.parametrize("command", ["validate", "run"])
@pytest.mark.parametrize("text, expected", [b[1:] for b in CLI_BAD], ids=[b[0] for b in CLI_BAD])
def test_cli_reports_bad_file_in_one_line(tmp_path, capsys, command, text, expected):
    path = write(tmp_path, text)
    assert cli.main([command, str(path)]) == cli.EXIT_INPUT
    out, err = capsys.readouterr()
    assert out == ""
    assert err == f"sphbench: error: {path}: {expected}\n"
    assert "Traceback" not in err


def test_cli_validate_catches_geometry_errors(tmp_path, capsys):
    """A fluid block overlapping the tank walls is found by ``validate`` (it builds the scenes)."""
    path = write(tmp_path, edit(('origin = [0.0, 0.0]\nsize = ["W", "H"]', 'origin = [-0.004, 0.0]\nsize = ["W", "H"]')))
    assert cli.main(["validate", str(path)]) == cli.EXIT_INPUT
    # the block shifted 4 mm into the left wall: not inside the tank
    assert capsys.readouterr().err == (f"sphbench: error: {path}: [[geometry.fluid]] #1 ('water'): the block "
                                       "x in [-0.004, 0.076] m, y in [0, 0.04] m is not inside any tank (tank: x in "
                                       "[0, 0.08] m, y >= 0 m); a fluid block must lie inside a tank\n")


def test_cli_validate_catches_a_wall_block_in_the_fluid(tmp_path, capsys):
    path = write(tmp_path, edit(("[physics]", '[[geometry.wall]]\nname = "post"\norigin = [0.03, 0.0]\n'
                                              'size = [0.01, 0.01]\n\n[physics]')))
    assert cli.main(["validate", str(path)]) == cli.EXIT_INPUT
    err = capsys.readouterr().err
    assert err.startswith(f"sphbench: error: {path}: [geometry]: ") and err.endswith(
        " fluid particles overlap wall particles; fluid blocks must lie inside the tank/walls\n"), err


def test_cli_validate_good_file(capsys):
    assert cli.main(["validate", str(HYDROSTATIC)]) == 0
    assert capsys.readouterr().out == f"{HYDROSTATIC}: ok (3 runs)\n"


@pytest.mark.parametrize("args, expected", [
    (["--set", "numerics.dt"], "{path}: override 'numerics.dt': expected SECTION.KEY=VALUE, e.g. numerics.dt=1e-4"),
    (["--set", "dt=1e-4"], "{path}: override 'dt=1e-4': expected SECTION.KEY=VALUE, e.g. numerics.dt=1e-4"),
    (["--set", "numerics.dt=-1e-4"], "{path}: [numerics] dt: must be > 0, got -0.0001"),
    (["--set", "numerics.spcing=1e-3"],
     f"{{path}}: [numerics] key 'spcing': unknown key (did you mean 'spacing'?); allowed: {NUMERICS_KEYS}"),
    (["--set", "case.name.x=1"], "{path}: override 'case.name.x=1': 'name' is not a table"),
    (["--set", "numerics.resolution=4"],
     "{path}: override 'numerics.resolution=4': [sweep] resolution = [40, 20, 80] sets this in every run; "
     "use --sweep resolution=VALUE (or --set 'sweep.resolution=[VALUE]')"),
    (["--sweep", "resolution"], "--sweep 'resolution': expected KEY=NUMBER, e.g. resolution=40"),
    (["--sweep", "resolutoin=4"],
     "{path}: sweep point resolutoin=4: 'resolutoin' names no [parameters] entry (did you mean 'resolution'?); "
     "allowed: H, W, g, resolution"),
])
def test_cli_run_bad_overrides(capsys, args, expected):
    assert cli.main(["run", str(HYDROSTATIC), *args]) == cli.EXIT_INPUT
    out, err = capsys.readouterr()
    assert out == ""
    assert err == "sphbench: error: " + expected.format(path=HYDROSTATIC) + "\n"


# ---------------------------------------------------------------- overrides

def test_override_dt_applies_to_every_run():
    case = load_case(str(HYDROSTATIC), ["numerics.dt=1e-4"])
    runs = case.runs()
    assert len(runs) == 3
    assert all(r.numerics["dt"] == 1e-4 for r in runs)
    assert case.overrides == ["numerics.dt=1e-4"]
    # the file is not changed: its dt = 0.125 d / sqrt(g H) at d = H / 40
    assert load_case(str(HYDROSTATIC)).runs()[0].numerics["dt"] == pytest.approx(0.125 * 0.001 / (9.81 * 0.04) ** 0.5)
    assert runs[0].resolved()["numerics"]["dt"] == 1e-4


def test_override_values_are_toml_or_strings():
    case = load_case(str(HYDROSTATIC), ['physics.modules=["gravity"]', "backend.isph-numba.variant=literal",
                                        'parameters.W="3 * H"', "time.end=0.1", "sweep.resolution=[10]"])
    (run,) = case.runs()
    assert run.physics["modules"] == ["gravity"]
    assert case.backend_options["isph-numba"]["variant"] == "literal"
    assert run.parameters == {"H": 0.04, "W": pytest.approx(0.12), "g": 9.81}
    assert run.geometry["fluid"][0]["size"] == [pytest.approx(0.12), 0.04]
    assert run.time["end"] == 0.1
    assert run.numerics["spacing"] == 0.004


def test_override_of_a_swept_parameter_is_refused(tmp_path):
    path = write(tmp_path, edit((SWEEP, SWEEP + "H = [0.04, 0.02]\n")))
    assert error(path, ["parameters.H=0.03"]) == (
        f"{path}: override 'parameters.H=0.03': [sweep] H = [0.04, 0.02] sets this in every run; "
        "use --sweep H=VALUE (or --set 'sweep.H=[VALUE]')")


# ---------------------------------------------------------------- sweeps

def test_resolution_sweep_gives_one_run_per_resolution():
    runs = load_case(str(HYDROSTATIC)).runs()
    assert [r.sweep_point for r in runs] == [{"resolution": 40}, {"resolution": 20}, {"resolution": 80}]
    for r, n in zip(runs, (40, 20, 80)):
        assert r.numerics["resolution"] == n
        assert r.numerics["spacing"] == pytest.approx(0.04 / n, rel=1e-15)


def test_two_sweep_keys_give_the_product(tmp_path):
    path = write(tmp_path, edit((SWEEP, SWEEP + "H = [0.04, 0.02]\n")))
    runs = load_case(str(path)).runs()
    assert len(runs) == 6
    points = [(r.sweep_point["resolution"], r.sweep_point["H"]) for r in runs]
    assert sorted(points) == sorted((n, h) for n in (40, 20, 80) for h in (0.04, 0.02))
    for r in runs:
        n, h = r.sweep_point["resolution"], r.sweep_point["H"]
        assert r.parameters == {"H": h, "W": 2 * h, "g": 9.81}            # W = "2 * H" follows the swept H
        assert r.numerics["spacing"] == pytest.approx(h / n, rel=1e-15)   # resolution_length = "H"
        assert r.geometry["fluid"][0]["size"] == [2 * h, h]
        assert r.run_id == f"hydrostatic[resolution={n:g},H={h:g}]"
    assert len({r.run_id for r in runs}) == 6


def test_sweep_point_selection(tmp_path):
    case = load_case(str(HYDROSTATIC))
    (run,) = case.runs({"resolution": 30})       # values not listed are allowed
    assert run.numerics["spacing"] == pytest.approx(0.04 / 30)
    path = write(tmp_path, edit((SWEEP, SWEEP + "H = [0.04, 0.02]\n")))
    runs = load_case(str(path)).runs({"H": 0.02})
    assert [r.sweep_point for r in runs] == [{"resolution": n, "H": 0.02} for n in (40, 20, 80)]


def test_sweep_point_resolution_for_a_spacing_case(tmp_path):
    path = write(tmp_path, spacing_case("0.002"))
    case = load_case(str(path))
    (run,) = case.runs()
    assert run.run_id == "hydrostatic" and run.numerics["spacing"] == 0.002
    with pytest.raises(CaseError) as exc:
        case.runs({"resolution": 10})
    assert str(exc.value) == f"{path}: sweep point resolution=10: the case sets [numerics] spacing, not resolution"


def test_parameters_may_refer_to_later_ones(tmp_path):
    path = write(tmp_path, edit(('H = 0.04          # water depth [m]\nW = "2 * H"',
                                 'W = "2 * H"\nA = "W * H / 2"\nH = 0.04')))
    (run,) = load_case(str(path)).runs({"resolution": 20})
    assert run.parameters == {"H": 0.04, "W": 0.08, "A": pytest.approx(0.0016), "g": 9.81}


# ---------------------------------------------------------------- expressions

@pytest.mark.parametrize("text, value", [
    ("2 * a", 6.0),
    ("a ** 2 - 1 / 4", 8.75),
    ("-a + +1", -2.0),
    ("(a + 1) / 2", 2.0),
    ("1e-3 * a", 3e-3),
    ("sqrt(16) + abs(-1)", 5.0),
    ("a * tan(radians(45))", 3.0),
    ("degrees(pi)", 180.0),
    ("sin(0) + cos(0) + exp(0) + log(1)", 2.0),
    ("min(a, 2) + max(1, a, 5)", 7.0),
    ("ceil(a + 0.5) + floor(a - 0.5)", 6.0),
    ("2 * a\n        + 1", 7.0),            # a TOML multi-line string
    ("pi", math.pi),
    ("7", 7.0),
])
def test_allowed_expressions(text, value):
    assert evaluate(text, {"a": 3.0}) == pytest.approx(value, rel=1e-15)


@pytest.mark.parametrize("text, message", [
    ("a.real", "not allowed in an expression: 'a.real' in 'a.real'"),
    ("math.pi", "not allowed in an expression: 'math.pi' in 'math.pi'"),
    ("__import__('os')", "not allowed in an expression: \"__import__('os')\" in \"__import__('os')\""),
    ("__import__", "unknown name '__import__' in '__import__'; parameters: a"),
    ("lambda: 1", "not allowed in an expression: 'lambda: 1' in 'lambda: 1'"),
    ("(lambda: 1)()", "not allowed in an expression: '(lambda: 1)()' in '(lambda: 1)()'"),
    ("().__class__", "not allowed in an expression: '().__class__' in '().__class__'"),
    ("open('x')", "not allowed in an expression: \"open('x')\" in \"open('x')\""),
    ("sqrt(x=4)", "not allowed in an expression: 'sqrt(x=4)' in 'sqrt(x=4)'"),
    ("a if a else 1", "not allowed in an expression: 'a if a else 1' in 'a if a else 1'"),
    ("a < 2", "not allowed in an expression: 'a < 2' in 'a < 2'"),
    ("[1, 2]", "not allowed in an expression: '[1, 2]' in '[1, 2]'"),
    ("'text'", "not allowed in an expression: \"'text'\" in \"'text'\""),
    ("True", "not allowed in an expression: 'True' in 'True'"),
    ("1j", "not allowed in an expression: '1j' in '1j'"),
    ("a // 2", "not allowed in an expression: 'a // 2' in 'a // 2'"),
    ("b", "unknown name 'b' in 'b'; parameters: a"),
    ("2 *", "cannot parse expression '2 *'"),
    ("1 / 0", "cannot evaluate '1 / 0': float division by zero"),
    ("log(-a)", "cannot evaluate 'log(-a)': math domain error"),
    ("10.0 ** 1000", "cannot evaluate '10.0 ** 1000': (34, 'Numerical result out of range')"),
    ("sqrt(1, 2)", "cannot evaluate 'sqrt(1, 2)': math.sqrt() takes exactly one argument (2 given)"),
])
def test_refused_expressions(text, message):
    with pytest.raises(ExpressionError) as exc:
        evaluate(text, {"a": 3.0})
    assert str(exc.value) == message


def test_expression_refused_in_a_case_file(tmp_path):
    path = write(tmp_path, edit(('size = ["W", "1.5 * H"]', 'size = ["W", "(lambda: H)()"]')))
    assert error(path) == (f"{path}: [[geometry.tank]] #1 size: must be a number or an expression of [parameters]: "
                           "not allowed in an expression: '(lambda: H)()' in '(lambda: H)()'")


def test_gate_needs_a_bound_and_min_bounds_work(tmp_path):
    from sphbench.runner import evaluate_gates
    path = write(tmp_path, edit(('max = 0.05\n', '')))
    assert error(path).endswith("[[gates]] #1: needs a bound: 'max', 'min' or both")
    case = load_case("dam_break")
    gates = {g["metric"]: g for g in evaluate_gates(case, {"front_rms_rel_dev": 0.1, "front_points_compared": 3,
                                                           "wall_crossings": 0})}
    assert gates["front_rms_rel_dev"]["passed"] and gates["wall_crossings"]["passed"]
    assert not gates["front_points_compared"]["passed"]          # a run too short to compare fails
    gates = evaluate_gates(case, {"front_rms_rel_dev": float("nan")})
    assert not any(g["passed"] for g in gates)                   # a missing metric never passes


def test_a_gate_where_table_selects_its_runs_and_is_checked(tmp_path):
    """``where`` limits a gate to the runs whose parameters (or resolution) take a listed value;
    a key that is no parameter is refused in one line."""
    from sphbench.runner import evaluate_gates
    base = load_case("slope")
    text = base.path.read_text().replace('metric = "wall_crossings"\nmax = 0\n',
                                         'metric = "wall_crossings"\nmax = 0\nwhere = { theta_deg = [19.5] }\n', 1)
    assert text != base.path.read_text()
    case = load_case(str(write(tmp_path, text, "slope.toml")))
    at = {r.parameters["theta_deg"]: r for r in case.runs({"paper_dt": 0})}
    m = {"wall_crossings": 3.0}
    on = [g for g in evaluate_gates(case, m, at[19.5]) if g["metric"] == "wall_crossings"]
    off = [g for g in evaluate_gates(case, m, at[12.7]) if g["metric"] == "wall_crossings"]
    assert len(on) == 1 and not on[0]["passed"] and off == []
    bad = write(tmp_path, text.replace("where = { theta_deg = [19.5] }", "where = { theta = [19.5] }"), "bad2.toml")
    msg = error(bad)
    assert "[[gates]] #1 where key 'theta'" in msg and "did you mean 'theta_deg'" in msg and "\n" not in msg
    bad = write(tmp_path, text.replace("where = { theta_deg = [19.5] }", 'where = { theta_deg = ["x"] }'), "bad3.toml")
    assert "must be a non-empty list of finite numbers" in error(bad)
