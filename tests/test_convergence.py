"""Convergence studies (issue 14): the GCI arithmetic, and `contactpetsc converge` on the Hertz
case."""

import json
import os
import re
import subprocess
import sys
from itertools import pairwise

import pytest
from mpi4py import MPI

from contactpetsc.convergence import quantities, study, triplet
from tests.helpers import LAUNCH, ROOT, mpiexec


@pytest.mark.parametrize(
    "order, sizes", [(2.0, (0.4, 0.2, 0.1)), (1.5, (0.3, 0.2, 0.12)), (0.8, (1.0, 0.5, 0.25))]
)
def test_triplet_recovers_order_and_limit_of_a_power_law(order, sizes):
    """f(h) = f0 + C h^p on three grids (equal and unequal ratios): the observed order is p and the
    extrapolated value f0, to round-off; the GCI band holds the fine grid's error with Roache's
    factor."""
    f0, c = 3.25, -0.7
    values = [f0 + c * h**order for h in sizes]
    entry = triplet(*values, *sizes)
    assert entry["asymptotic"] and abs(entry["observed_order"] - order) < 1e-9
    assert abs(entry["extrapolated"] - f0) < 1e-12
    assert entry["safety_factor"] == (1.25 if abs(order - 2.0) <= 0.2 else 3.0)
    assert abs(values[-1] - f0) / abs(values[-1]) <= entry["gci_fine"]


def test_triplet_says_when_it_is_not_in_the_asymptotic_range():
    assert triplet(1.0, 1.2, 1.1, 0.4, 0.2, 0.1)["reason"].startswith("the differences oscillate")
    assert not triplet(1.0, 1.01, 1.05, 0.4, 0.2, 0.1)["asymptotic"]  # growing differences
    flat = triplet(2.0, 2.0, 2.0, 0.4, 0.2, 0.1)
    assert flat["extrapolated"] is None and "do not change" in flat["reason"]
    # a semi-axis of patches in contact, 0.45, 0.45, 0.4375 (issue 30, item 7): it changed, between
    # two levels
    step = triplet(0.45, 0.45, 0.4375, 0.4, 0.2, 0.1)
    assert step["extrapolated"] is None and "do not change" not in step["reason"], step["reason"]
    assert "equal on the two coarser levels" in step["reason"], step["reason"]
    assert "equal on the two finer levels" in triplet(0.5, 0.45, 0.45, 0.4, 0.2, 0.1)["reason"]
    entry = study([1.0, 1.5, 1.75, 1.875], [0.8, 0.4, 0.2, 0.1])
    assert len(entry["triplets"]) == 2 and abs(entry["observed_order"] - 1.0) < 1e-12


def _run(args, ranks=None):
    command = [sys.executable, "-m", "contactpetsc", *args]
    if ranks:
        command = [*mpiexec(ranks), *command]
    return subprocess.run(command, capture_output=True, text=True, timeout=600, **LAUNCH)


def test_converge_hertz_four_levels(tmp_path):
    """Acceptance 1 of issue 14: configs/hertz.toml, 20^2 to 160^2: the observed orders of the
    maximum pressure and the approach from the three finest grids in [1.5, 2.5], every triplet
    reported (the approach's first is non-monotone), the extrapolated values within 2e-5 of Hertz's,
    and the finest grid's exact error inside its GCI band."""
    completed = _run(
        [
            "converge",
            os.path.join(ROOT, "configs", "hertz.toml"),
            "--levels",
            "4",
            "--output",
            str(tmp_path),
        ]
    )
    assert completed.returncode == 0, completed.stderr
    assert "level 3: 160 x 160 patches" in completed.stdout
    with open(tmp_path / "convergence.json") as stream:
        document = json.load(stream)
    assert [run["patches_x"] for run in document["runs"]] == [20, 40, 80, 160]
    for name in ("max_pressure", "approach"):
        entry = document["quantities"][name]
        assert len(entry["triplets"]) == 2 and 1.5 <= entry["observed_order"] <= 2.5, entry
        assert abs(entry["extrapolated_error"]) < 2e-5, entry
        assert abs(entry["errors"][-1]) <= entry["gci_fine"], entry
    assert not document["quantities"]["approach"]["triplets"][0]["asymptotic"]
    assert os.path.getsize(tmp_path / "convergence.png") > 1000
    assert "| max_pressure |" in (tmp_path / "convergence.md").read_text()


def test_converge_under_mpi_equals_one_rank(tmp_path):
    """Acceptance 3 of issue 14 (3 levels, 24^2 to 96^2, FFT): the JSON of 2 ranks equals one rank's
    to 1e-10."""
    scene = tmp_path / "scene.toml"
    text = (
        open(os.path.join(ROOT, "configs", "hertz.toml"))
        .read()
        .replace('operator = "dense"', 'operator = "fft"')
    )
    scene.write_text(
        text.replace("patches_x = 20", "patches_x = 24").replace("patches_y = 20", "patches_y = 24")
    )
    documents = []
    for ranks, folder in ((None, "one"), (2, "two")):
        completed = _run(
            [
                "converge",
                str(scene),
                "--levels",
                "3",
                "--output",
                str(tmp_path / folder),
                "--quiet",
            ],
            ranks,
        )
        assert completed.returncode == 0, completed.stderr
        documents.append(json.loads((tmp_path / folder / "convergence.json").read_text()))

    def numbers(value, path=""):
        if isinstance(value, dict):
            for key, item in value.items():
                if key != "time":
                    yield from numbers(item, f"{path}.{key}")
        elif isinstance(value, list):
            for k, item in enumerate(value):
                yield from numbers(item, f"{path}[{k}]")
        elif isinstance(value, float):
            yield path, value

    one, two = (dict(numbers(document)) for document in documents)
    assert sorted(one) == sorted(two)
    # issue 25, item 6: each number to what its kind allows (an absolute 1e-10 floor let values
    # below 1 differ by more): values to 1e-10 relative; relative errors, GCIs and uncertainties
    # (differences of the values over a value) to 1e-10 absolute, which is the values' 1e-10;
    # observed orders, logarithms of ratios of differences, to 1e-6 absolute (a difference of 1e-3
    # of a value known to 1e-10 is known to 1e-7)
    leaf = re.compile(r"\.(\w+)(\[\d+\])*$")
    for key, value in one.items():
        name = leaf.search(key).group(1)
        if "order" in name:
            limit = 1e-6
        elif "error" in name or "gci" in name or name in ("uncertainty", "standard_deviation"):
            limit = 1e-10
        else:
            limit = 1e-10 * abs(value)
        assert abs(two[key] - value) <= limit, (key, value, two[key])


@pytest.mark.parametrize(
    "args, expected",
    [
        (["--levels", "2"], "--levels must be at least 3"),
        (["--ratio", "1"], "--ratio must be > 1"),
        (["--coarsest", "10y5"], "--coarsest must be NX or NXxNY"),
    ],
)
def test_bad_options_are_clear_errors_before_any_solve(tmp_path, args, expected):
    completed = _run(
        ["converge", os.path.join(ROOT, "configs", "hertz.toml"), "--output", str(tmp_path), *args]
    )
    assert (
        completed.returncode == 2
        and expected in completed.stderr
        and "Traceback" not in completed.stderr
    )
    assert not os.path.exists(tmp_path / "convergence.json")


def test_a_study_that_would_not_fit_in_memory_is_refused(monkeypatch):
    """The finest level's memory is estimated before any solve; a study that would not fit names the
    blanket."""
    from contactpetsc import studies
    from contactpetsc.errors import SceneError
    from contactpetsc.scene import load_scene

    scene = load_scene(os.path.join(ROOT, "configs", "hertz.toml"))
    solved = []
    monkeypatch.setattr("contactpetsc.memory.available_bytes", lambda: 50 * 2**20)
    monkeypatch.setattr("contactpetsc.solver.solve", lambda *a, **k: solved.append(1))
    with pytest.raises(SceneError) as failure:
        studies.converge(scene, MPI.COMM_SELF, levels=4)
    assert failure.value.key == "blanket" and "GiB" in str(failure.value) and not solved


def test_sweep_over_two_parameters(tmp_path):
    """`contactpetsc sweep` over a grid (load x friction): every combination solved once, its
    quantities in the JSON; Hertz's maximum pressure grows as the load's cube root (within the 12^2
    grid's discretisation)."""
    from tests.helpers import small_scene_dict, to_toml

    scene = tmp_path / "scene.toml"
    data = small_scene_dict(output=str(tmp_path / "out"))
    data["materials"]["body1"] = {"rigid": True}
    data["blanket"].update(patches_x=12, patches_y=12)
    scene.write_text(to_toml(data))
    completed = _run(
        [
            "sweep",
            str(scene),
            "--set",
            "load.normal_force=44480,88960,177920",
            "--set",
            "friction.coefficient=0,0.3",
            "--output",
            str(tmp_path / "sweep"),
        ]
    )
    assert completed.returncode == 0, completed.stderr
    assert "run 6/6" in completed.stdout
    document = json.loads((tmp_path / "sweep" / "sweep.json").read_text())
    assert (
        document["parameters"] == ["load.normal_force", "friction.coefficient"]
        and len(document["runs"]) == 6
    )
    frictionless = [run for run in document["runs"] if run["values"]["friction.coefficient"] == 0]
    pressures = [run["quantities"]["max_pressure"] for run in frictionless]
    for low, high in pairwise(pressures):
        assert abs(high / low - 2 ** (1 / 3)) < 0.02, pressures
    sliding = [run for run in document["runs"] if run["values"]["friction.coefficient"] == 0.3]
    assert all("friction_pressure_centre_shift_x" in run["quantities"] for run in sliding)
    assert os.path.getsize(tmp_path / "sweep" / "sweep.png") > 1000


def test_a_creep_curve_by_sweep_solves_the_normal_problem_once(tmp_path):
    """`contactpetsc sweep --set rolling.creepage=[..],[..]` (arrays: their commas are theirs):
    the normal problem solved once, each run's creep force that of a solve of its own (solve()
    from scratch, normal problem included) to 1e-10, rising with the creepage; the plot drawn."""
    from contactpetsc.scene import load_scene
    from contactpetsc.solver import solve
    from tests.helpers import to_toml

    data = {
        "title": "creep curve",
        "geometry": {"type": "quadratic", "radius_x": 100.0, "radius_y": 100.0},
        "materials": {
            "body1": {"young_modulus": 210000.0, "poisson_ratio": 0.25},
            "body2": {"young_modulus": 210000.0, "poisson_ratio": 0.25},
        },
        "load": {"normal_force": 1000.0},
        "blanket": {"patches_x": 32, "patches_y": 32, "size_x": 2.0, "size_y": 2.0},
        "friction": {"coefficient": 0.3, "regime": "rolling"},
        "rolling": {"creepage": [1e-4, 0.0]},
        "output": {"directory": str(tmp_path / "out")},
    }
    scene = tmp_path / "scene.toml"
    scene.write_text(to_toml(data))
    creepages = "[1e-6, 0],[4e-4,0], [8e-4, 0.0]"
    completed = _run(
        ["sweep", str(scene), "--set", f"rolling.creepage={creepages}", "--output", str(tmp_path)]
    )
    assert completed.returncode == 0, completed.stderr
    document = json.loads((tmp_path / "sweep.json").read_text())
    assert document["normal_solved_once"] and len(document["runs"]) == 3
    forces = [run["quantities"]["rolling_force_x"] for run in document["runs"]]
    assert 0 < forces[0] < forces[1] < forces[2] < 300.0
    assert document["runs"][0]["full_adhesion"] and not document["runs"][2]["full_adhesion"]
    data["rolling"]["creepage"] = [8e-4, 0.0]
    scene.write_text(to_toml(data))
    alone = solve(load_scene(str(scene), comm=MPI.COMM_SELF), comm=MPI.COMM_SELF)
    assert abs(alone.summary.rolling.force[0] - forces[2]) <= 1e-10 * forces[2]
    assert os.path.getsize(tmp_path / "sweep.png") > 1000


def test_an_area_load_curve_by_sweep_warm_starts_each_load(tmp_path):
    """Issue 29: `contactpetsc sweep --set load.normal_force=...` on a periodic rough surface: each
    load after the first starts from the previous pressure scaled (``start`` "warm"), and each
    run's pressure and rough quantities are those of a solve of its own (its own start) to the
    solver's tolerance; the area grows with the load, sub-linearly per spot."""
    from contactpetsc.builders import periodic_rough
    from contactpetsc.scene import load_scene
    from contactpetsc.solver import solve
    from tests.helpers import to_toml

    data = periodic_rough(64, 100.0, seed=3)
    data.update(output={"directory": str(tmp_path / "out")}, solver={"rtol": 1e-12})
    scene = tmp_path / "scene.toml"
    scene.write_text(to_toml(data))
    loads = [50.0, 150.0, 450.0, 1350.0]
    completed = _run(
        [
            "sweep",
            str(scene),
            "--set",
            "load.normal_force=" + ",".join(map(str, loads)),
            "--output",
            str(tmp_path),
        ]
    )
    assert completed.returncode == 0, completed.stderr
    document = json.loads((tmp_path / "sweep.json").read_text())
    runs = document["runs"]
    # the first from the method's own start (at 64^2 uniform: no nested level below)
    first = runs[0]["start"]
    assert document["warm_started"] and [run["start"] for run in runs] == [first] + 3 * ["warm"]
    areas = [run["quantities"]["rough_relative_area"] for run in runs]
    assert 0 < areas[0] < areas[1] < areas[2] < areas[3] < 1
    for run, load in zip(runs, loads, strict=True):
        data["load"]["normal_force"] = load
        scene.write_text(to_toml(data))
        alone = solve(load_scene(str(scene), comm=MPI.COMM_SELF), comm=MPI.COMM_SELF)
        assert alone.summary.solve.start == first
        for name in (
            "max_pressure",
            "approach",
            "rough_mean_gap",
            "rough_mean_pressure_over_slope",
        ):
            mine, theirs = run["quantities"][name], quantities(alone.summary)[name]
            assert abs(mine - theirs) <= 1e-9 * abs(theirs), (load, name, mine, theirs)
        assert abs(
            run["quantities"]["rough_relative_area"] - alone.summary.rough.relative_area
        ) <= (2 / 64**2)


def test_sweep_values_may_be_arrays_and_quoted_text():
    from contactpetsc.studies import parse_setting, shown

    assert parse_setting("rolling.creepage=[1e-4,0], [2e-4, 0]") == (
        "rolling.creepage",
        [[1e-4, 0], [2e-4, 0]],
    )
    assert parse_setting('title="a, b",c') == ("title", ["a, b", "c"])
    assert shown([1e-4, 0]) == "[0.0001, 0]"


@pytest.mark.parametrize(
    "setting, key",
    [
        ("geometry.radius_z=1,2", "geometry.radius_z"),
        ("load.normal_force=100,abc", "load.normal_force"),
        ("load.normal_force=100,-5", "load.normal_force"),
        ("friction.coefficient=0.2,true", "friction.coefficient"),
    ],
)
def test_sweep_bad_values_are_named_before_any_solve(tmp_path, setting, key):
    completed = _run(
        [
            "sweep",
            os.path.join(ROOT, "configs", "hertz.toml"),
            "--set",
            setting,
            "--output",
            str(tmp_path),
        ]
    )
    assert completed.returncode == 2, completed.stderr
    assert (
        key in completed.stderr
        and "Traceback" not in completed.stderr
        and "run 1/" not in completed.stdout
    )
    assert not os.path.exists(tmp_path / "sweep.json")


def test_sweep_malformed_setting_is_a_usage_error(tmp_path):
    completed = _run(
        [
            "sweep",
            os.path.join(ROOT, "configs", "hertz.toml"),
            "--set",
            "slope",
            "--output",
            str(tmp_path),
        ]
    )
    assert completed.returncode == 2 and "--set must be KEY=V1,V2" in completed.stderr


def test_roller_stress_intensity_extrapolates_consistently():
    """Acceptance 2 of issue 14: the aligned roller with singular edges refined along y: the
    extrapolated stress intensity factor from ny 64..512 agrees with the one from ny 128..1024
    within 0.2 % (measured: 0.07 %)."""
    from contactpetsc import studies
    from contactpetsc.scene import load_scene

    scene = load_scene(os.path.join(ROOT, "configs", "fig06a_roller_singular.toml"))
    extrapolated = []
    for coarsest in ((40, 64), (40, 128)):
        document = studies.converge(scene, MPI.COMM_SELF, levels=4, axis="y", coarsest=coarsest)
        entry = document["quantities"]["stress_intensity_max_lower"]
        assert entry["asymptotic"] and entry["extrapolated"] is not None, entry
        extrapolated.append(entry["extrapolated"])
    assert abs(extrapolated[1] / extrapolated[0] - 1) < 2e-3, extrapolated
    # the maximum pressure at a singular end is not a converging quantity, and the study says so
    assert not document["quantities"]["max_pressure"]["asymptotic"]


def test_a_sweep_keeps_what_it_solved_when_a_run_fails(tmp_path):
    """Issue 30, item 1: a run whose contact reaches the blanket's edge is recorded with its error,
    the others are solved and written (sweep.json, .md, .png), the command names the failed run and
    exits 7."""
    from tests.helpers import small_scene_dict, to_toml

    scene = tmp_path / "scene.toml"
    data = small_scene_dict(output=str(tmp_path / "out"))
    data["materials"]["body1"] = {"rigid": True}
    data["blanket"].update(patches_x=12, patches_y=12)
    scene.write_text(to_toml(data))
    completed = _run(
        [
            "sweep",
            str(scene),
            "--set",
            "load.normal_force=44480,8896000,88960",
            "--output",
            str(tmp_path / "sweep"),
        ]
    )
    assert completed.returncode == 7, completed.stderr
    assert "run 3/3" in completed.stdout and "Traceback" not in completed.stderr
    assert (
        "failed: load.normal_force = 8896000" in completed.stdout
        and "1 of 3 runs failed" in completed.stdout
    )
    document = json.loads((tmp_path / "sweep" / "sweep.json").read_text())
    assert document["failed"] == 1 and len(document["runs"]) == 3
    first, failed, last = document["runs"]
    assert "quantities" in first and "quantities" in last
    assert failed["error"].startswith("BlanketTooSmallError") and failed["exit_code"] == 4
    assert "reaches the edge" in (tmp_path / "sweep" / "sweep.md").read_text()
    assert os.path.getsize(tmp_path / "sweep" / "sweep.png") > 1000


def test_least_squares_recovers_a_second_order_series_and_flags_an_oscillating_one():
    """Issue 25, item 8: the fit over all levels (Eca & Hoekstra 2014) on exact series."""
    from contactpetsc.convergence import least_squares

    sizes = [0.8, 0.4, 0.2, 0.1]
    smooth = least_squares([1.0 + 0.3 * h**2 for h in sizes], sizes)
    assert abs(smooth["fitted_order"] - 2.0) < 1e-3 and abs(smooth["extrapolated"] - 1.0) < 1e-9, (
        smooth
    )
    assert smooth["safety_factor"] == 1.25 and smooth["uncertainty"] >= abs(1.0 + 0.3 * 0.01 - 1.0)
    wobbly = least_squares([1.02, 0.99, 1.005, 0.998], sizes)
    assert wobbly["band"][0] <= 1.0 <= wobbly["band"][1], wobbly
    assert least_squares([1.0, 1.1, 1.2], sizes[:3]) is None  # three levels: the triplet alone


def test_a_non_monotone_study_gets_an_uncertainty_band_that_covers_hertz():
    """Issue 25, item 8: an elliptic Hertz contact (relative radii 30 and 12 mm, steel, 1000 N) on a
    square blanket 1.25 times the larger semi-axis a side of the centre, 24^2 to 192^2: the
    approach's triplets are not monotone (the contact edge crosses patches), so no triplet
    extrapolates; the least-squares band covers Hertz's value."""
    from contactpetsc.builders import STEEL, build, hertz
    from contactpetsc.materials import Material, contact_modulus
    from contactpetsc.reference import hertz_elliptic
    from contactpetsc.studies import converge

    steel = Material(STEEL["young_modulus"], STEEL["poisson_ratio"])
    exact = hertz_elliptic(0.5 / 30.0, 0.5 / 12.0, 1000.0, contact_modulus(steel, steel))
    size = 2.0 * 1.25 * max(exact.semi_axis_x, exact.semi_axis_y)
    scene = build(
        hertz(24, size=size, radius_x=30.0, radius_y=12.0, force=1000.0, solver={"operator": "fft"})
    )
    approach = converge(scene, MPI.COMM_SELF, levels=4)["quantities"]["approach"]
    assert approach["extrapolated"] is None and not approach["asymptotic"], approach["reason"]
    band = approach["least_squares"]["band"]
    assert band[0] <= exact.approach <= band[1], (band, exact.approach)
    assert "least-squares fit over all levels" in approach["reason"]
