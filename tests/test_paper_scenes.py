"""The paper's scenes in configs/: they validate, and the misaligned roller's critical slope."""

import dataclasses
import glob
import os
import subprocess
import sys

import numpy as np
import pytest
from mpi4py import MPI

from contactpetsc.scene import Analysis, load_scene
from contactpetsc.solver import solve
from tests.helpers import ROOT, roller_scene

CONFIGS = sorted(glob.glob(os.path.join(ROOT, "configs", "*.toml")))


HERTZ = {
    "geometry.radius_x": 50.8,
    "geometry.radius_y": 101.6,
    "normal_force": 88960.0,
    "k1": 2.76e-6,
}
ROLLER = {
    "geometry.radius": 50.8,
    "geometry.length": 12.7,
    "normal_force": 26700.0,
    "body1.is_rigid": True,
    "k1": 1.38e-6,
}
RUBBER = {
    "geometry.length": 12.7,
    "normal_force": 7.22,
    "body2.young_modulus": 3.45,
    "body2.poisson_ratio": 0.474,
}
# what the paper's Results give for each scene (issue 25, item 6: the test checked only a force and
# a title)
PAPER = {
    "hertz.toml": dict(HERTZ, **{"grid.nx": 20, "grid.patch_size_x": 0.508}),
    "hertz_fine.toml": dict(HERTZ, **{"grid.nx": 256}),
    "hertz_friction.toml": dict(HERTZ, **{"friction.coefficient": 0.5, "body2.is_rigid": True}),
    "hertz_subsurface.toml": dict(HERTZ, **{"subsurface.depth": 3.0, "subsurface.layers": 48}),
    "cylinder_friction_across.toml": dict(
        ROLLER, **{"friction.coefficient": 0.8, "friction.sliding_direction": 0.0}
    ),
    "cylinder_friction_along.toml": dict(
        ROLLER, **{"friction.coefficient": 0.8, "friction.sliding_direction": 90.0}
    ),
    "fig05_roller_graded.toml": dict(ROLLER, **{"grid.spacing_y": "cosine"}),
    "fig06a_roller_singular.toml": dict(ROLLER, edge_elements="singular"),
    "fig06b_roller_crowned.toml": dict(
        ROLLER, edge_elements="singular", **{"geometry.crown_radius": -762.0}
    ),
    "fig07a_rubber_short_roller.toml": dict(RUBBER, **{"geometry.radius": 12.7}),
    # the same line load on the long roller: 7.22 N / 12.7 mm over 139.7 mm
    "fig07b_rubber_long_roller.toml": dict(
        RUBBER, **{"geometry.length": 139.7, "normal_force": 79.42}
    ),
    "fig10_roller_tilted_003.toml": dict(
        ROLLER,
        edge_elements="singular",
        **{"geometry.slope": 0.003, "analysis.critical_slope": True},
    ),
    "fig11_roller_tilted_006.toml": dict(
        ROLLER, edge_elements="singular", **{"geometry.slope": 0.006}
    ),
    "fig12_conical_roller.toml": dict(
        RUBBER, **{"geometry.radius": 5.08, "geometry.end_radius": 12.7}
    ),
    "roller_fine_singular.toml": dict(
        ROLLER,
        edge_elements="singular",
        **{"grid.nx": 128, "grid.ny": 1024, "analysis.edge_extrapolation": True},
    ),
    # not the paper's: issue 26's Cattaneo-Mindlin scene
    "cattaneo.toml": {
        "friction.regime": "shift",
        "friction.coefficient": 0.5,
        "tangential.force": (25.0, 0.0),
        "normal_force": 100.0,
        "grid.nx": 128,
    },
    # issue 26's Spence compression: dissimilar bodies fully coupled, a normal ramp of 24 states
    "spence.toml": {
        "friction.regime": "shift",
        "friction.coupling": "full",
        "friction.coefficient": 0.2986,
        "normal_force": (35.0 / 45.0) ** 3,
        "grid.nx": 96,
    },
    # issue 27's steady rolling: a sphere at about half saturation, a crowned roller with sharp
    # ends
    "rolling_sphere.toml": {
        "friction.regime": "rolling",
        "friction.coefficient": 0.3,
        "rolling.creepage": (5e-4, 0.0),
        "normal_force": 1000.0,
        "grid.nx": 96,
    },
    "rolling_roller.toml": {
        "friction.regime": "rolling",
        "friction.coupling": "decoupled",
        "rolling.creepage": (1.5e-3, 0.0),
        "geometry.crown_radius": 762.0,
        "normal_force": 26700.0,
        "grid.nx": 64,
    },
    # issue 27's Carter case (CONTACT's guide case) in the middle of a long roller, force control
    "rolling_carter.toml": {
        "friction.regime": "rolling",
        "friction.coupling": "decoupled",
        "rolling.force": (0.64 * 0.3 * 7156.0, 0.0),
        "rolling.creepage": None,
        "normal_force": 7156.0,
        "grid.nx": 120,
    },
    # issue 27's dissimilar bodies rolling freely, fully coupled (Bentall and Johnson)
    "rolling_bentall_johnson.toml": {
        "friction.regime": "rolling",
        "friction.coupling": "full",
        "friction.coefficient": 0.05,
        "rolling.force": (0.0, 0.0),
        "rolling.creepage": None,
        "normal_force": 518.4608,
        "grid.nx": 96,
    },
    # issue 28's bearing roller (10 x 10 mm, steel on a 50 mm steel inner raceway, 5 kN), one
    # config a profile
    **{
        f"bearing_{name}.toml": {
            "geometry.radius": 5.0,
            "geometry.length": 10.0,
            "geometry.raceway_radius": 25.0,
            "geometry.crown.name": profile,
            "body1.is_rigid": False,
            "normal_force": 5000.0,
            "output.slices": 25,
        }
        for name, profile in (
            ("iso", "iso-logarithmic"),
            ("lundberg", "lundberg"),
            ("johns_gohar", "johns-gohar"),
            ("fujiwara_kawase", "fujiwara-kawase"),
        )
    },
    # issue 29's periodic scenes: Westergaard's wavy surface at p_mean = p*/2, a generated rough
    # surface
    "westergaard.toml": {
        "grid.periodic": "exact",
        "geometry.amplitude": 0.01,
        "geometry.wavelength_x": 1.0,
        "normal_force": 0.5 * 3.141592653589793 * 0.01 * 0.00390625,
        "grid.nx": 1024,
    },
    "rough_periodic.toml": {
        "grid.periodic": "exact",
        "geometry.surface.hurst": 0.8,
        "geometry.surface.rms_slope": 0.1,
        "grid.nx": 256,
    },
    # and its fretting: nine states between +-0.6 mu P with stick and slip on the period
    "rough_fretting.toml": {
        "grid.periodic": "exact",
        "friction.regime": "shift",
        "friction.coupling": "decoupled",
        "normal_force": 500.0,
        "tangential": None,
        "grid.nx": 256,
    },
    # issue 26's Mindlin-Deresiewicz loop: 18 states between +-0.7 mu P
    "fretting_history.toml": {
        "friction.regime": "shift",
        "friction.coefficient": 0.5,
        "normal_force": 100.0,
        "tangential": None,
        "grid.nx": 128,
    },
}


def _value(scene, path):
    if path == "k1":
        from contactpetsc.materials import elastic_constant_k1

        return elastic_constant_k1(scene.body1, scene.body2)
    value = scene
    for name in path.split("."):
        value = getattr(value, name)
    return value


@pytest.mark.parametrize("path", CONFIGS, ids=[os.path.basename(p) for p in CONFIGS])
def test_config_is_the_papers_scene(path):
    scene = load_scene(path, comm=MPI.COMM_SELF)
    expected = PAPER[os.path.basename(path)]  # a new config needs its row here
    for key, value in expected.items():
        found = _value(scene, key)
        if isinstance(value, float):
            # K1 = 2.76e-6 to the paper's digits
            assert found == pytest.approx(value, rel=2e-3), (
                key,
                found,
                value,
            )
        else:
            assert found == value, (key, found, value)


def test_every_paper_figure_has_a_config():
    names = {os.path.basename(p) for p in CONFIGS}
    for prefix in (
        "hertz.toml",
        "hertz_friction.toml",
        "fig05_",
        "fig06a_",
        "fig06b_",
        "fig07a_",
        "fig07b_",
        "cylinder_friction_across",
        "cylinder_friction_along",
        "fig10_",
        "fig11_",
        "fig12_",
    ):
        assert any(name.startswith(prefix) for name in names), prefix


def tilted(slope, edge_elements="singular", rtol=None):
    scene = roller_scene(
        24,
        32,
        size_x=4.0,
        edge_elements=edge_elements,
        slope=slope,
        operator="fft" if edge_elements == "singular" else "auto",
    )
    if rtol is not None:
        scene = dataclasses.replace(scene, analysis=Analysis(True, rtol))
    return scene


def test_critical_slope_separates_full_and_receding_contact():
    result = solve(tilted(0.0, rtol=1e-3))
    study = result.summary.critical_slope
    theta0 = study.value
    low, high = study.bracket
    assert low < theta0 < high and high - low <= 1e-3 * high
    # the tilt that lifts the end by about the approach (0.021 mm / 6.35 mm)
    assert 1e-3 < theta0 < 4e-3
    below, beyond = solve(tilted(0.8 * theta0)), solve(tilted(1.3 * theta0))
    # below theta0 both ends carry a singular pressure; the deeper end (y = -l) more
    k_below = below.summary.stress_intensity
    assert 0 < k_below.max_upper < k_below.max_lower
    # beyond it the end y = +l carries nothing and the contact has receded from it
    assert beyond.summary.stress_intensity.max_upper == 0.0
    contact = beyond.allgather("contact")
    assert not contact[:, -1].any()
    extent = beyond.grid.y_edges[np.flatnonzero(contact.any(axis=0))[-1] + 1]
    assert extent < beyond.grid.y_edges[-1] - 2 * beyond.grid.patch_size_y
    assert beyond.summary.normal.load_error < 1e-10


def test_critical_slope_agrees_between_edge_treatments():
    singular = solve(tilted(0.0, rtol=1e-2)).summary.critical_slope.value
    constant = solve(tilted(0.0, edge_elements="constant", rtol=1e-2)).summary.critical_slope.value
    assert abs(constant - singular) < 0.1 * singular, (singular, constant)


def test_paper_figure_script_makes_an_image(tmp_path):
    completed = subprocess.run(
        [
            sys.executable,
            os.path.join(ROOT, "scripts", "paper_figures.py"),
            "--only",
            "fig04_hertz",
            "fig06a",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert completed.returncode == 0, completed.stderr[-2000:]
    for name in ("fig04_hertz.png", "fig06a_roller_singular.png", "numbers.md", "numbers.json"):
        assert (tmp_path / name).stat().st_size > 1000 or name.endswith(".md")
    with open(tmp_path / "fig04_hertz.png", "rb") as stream:
        assert stream.read(8) == b"\x89PNG\r\n\x1a\n"


def test_critical_slope_builds_the_singular_operator_once():
    """Every trial slope solves the same blanket and kernel: one operator serves the main solve and
    all trials, and the search finds the same slope as solves that each build their own."""
    from contactpetsc.plan import make_plan
    from contactpetsc.solver import solve_normal
    from contactpetsc.solver.slope import critical_slope

    scene = tilted(0.0, rtol=1e-2)
    study = solve(scene, comm=MPI.COMM_SELF).summary.critical_slope
    assert study.operators_built == 1 and len(study.trials) >= 4, study.operators_built
    fresh = critical_slope(
        scene,
        MPI.COMM_SELF,
        lambda tilted_scene: solve_normal(
            tilted_scene, make_plan(tilted_scene, MPI.COMM_SELF), MPI.COMM_SELF
        ),
        1e-2,
    )
    assert fresh.bracket == study.bracket, (fresh.bracket, study.bracket)
