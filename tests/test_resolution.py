"""A contact resolved by a handful of patches says so, and implausible input names its likely cause
(issue 25, item 7; issue 30, item 6)."""

import glob
import json
import os
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from mpi4py import MPI

from contactpetsc.builders import build, hertz
from contactpetsc.plausibility import input_warnings
from contactpetsc.scene import load_scene
from contactpetsc.solver import solve
from contactpetsc.solver.checks import RESOLUTION_ACROSS, resolution
from tests.helpers import LAUNCH, ROOT, to_toml

PASCAL_STEEL = {"young_modulus": 2.1e11, "poisson_ratio": 0.3}  # a modulus written in Pa


def spanning(rows, columns, nx=20, ny=20):
    """A stand-in result whose contact is a ``rows`` x ``columns`` block of patches."""
    contact = np.zeros((nx, ny), dtype=bool)
    contact[:rows, :columns] = True
    return SimpleNamespace(
        comm=MPI.COMM_SELF,
        contact=contact,
        grid=SimpleNamespace(ny=ny),
        summary=SimpleNamespace(normal=SimpleNamespace(contact_patches=rows * columns)),
    )


def test_the_limit_holds_at_both_sides():
    assert resolution(spanning(RESOLUTION_ACROSS, 30)).passed
    assert not resolution(spanning(RESOLUTION_ACROSS - 1, 30)).passed
    assert not resolution(spanning(30, RESOLUTION_ACROSS - 1)).passed
    found = resolution(spanning(9, 12))
    assert (found.rows, found.columns, found.patches, found.limit) == (
        9,
        12,
        108,
        RESOLUTION_ACROSS,
    )


def test_a_modulus_in_pascal_is_flagged_by_its_cause_and_its_consequence():
    data = hertz(20, body1=PASCAL_STEEL, body2=PASCAL_STEEL)
    result = solve(build(data), comm=MPI.COMM_SELF)
    found = result.summary.checks.resolution
    assert not found.passed and found.patches == 4 and found.rows == 2, found
    text = "\n".join(result.summary.warnings)
    assert "under-resolved" in text and "blanket.patches_x (now 20)" in text
    assert (
        "materials.body1.young_modulus = 2.1e+11 MPa is above any solid's" in text and "Pa?" in text
    )
    # no nan among the errors: the L2 error is undefined there, and says so by None
    assert result.summary.reference.error_pressure_l2 is None


def test_the_paper_scenes_are_plausible_and_resolved():
    for path in sorted(glob.glob(os.path.join(ROOT, "configs", "*.toml"))):
        assert input_warnings(load_scene(path, comm=MPI.COMM_SELF)) == [], path
    result = solve(
        load_scene(os.path.join(ROOT, "configs", "hertz.toml"), comm=MPI.COMM_SELF),
        comm=MPI.COMM_SELF,
    )
    assert result.summary.checks.resolution.passed and result.summary.warnings == ()


def test_radii_in_metres_are_named():
    data = hertz(20, radius_x=0.0254, radius_y=0.0005)
    messages = input_warnings(build(data))
    assert (
        len(messages) == 1
        and messages[0].startswith("geometry.radius_y = 0.0005 mm")
        and "in m?" in messages[0]
    )


@pytest.mark.parametrize("policy, code", [("warn", 0), ("error", 8)])
def test_the_command_line_warns_once_or_refuses_as_the_scene_asks(tmp_path, policy, code):
    data = hertz(
        20,
        body1=PASCAL_STEEL,
        body2=PASCAL_STEEL,
        solver={"on_underresolved": policy},
        output={"directory": str(tmp_path / "out")},
    )
    scene = tmp_path / "scene.toml"
    scene.write_text(to_toml(data))
    completed = subprocess.run(
        [sys.executable, "-m", "contactpetsc", "run", str(scene)],
        capture_output=True,
        text=True,
        timeout=300,
        **LAUNCH,
    )
    assert completed.returncode == code, completed.stderr
    output = completed.stdout + completed.stderr
    assert output.count("under-resolved") == 1 and "Traceback" not in output, output
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["checks"]["resolution"] == {
        "rows": 2,
        "columns": 2,
        "patches": 4,
        "limit": RESOLUTION_ACROSS,
        "passed": False,
    }
    if policy == "error":
        assert "under-resolved" in summary["error"]
    else:
        assert "L2 pressure error undefined" in completed.stdout
