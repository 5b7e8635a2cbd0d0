"""A constant offset of the heights (absolute heights) changes nothing but the approach, for every
method.

Issue 25, item 2: the stopping scale of each method is the largest
displacement (``solver/gap_scale.py``) and every method solves the gap less
its smallest value (``solver/domains._without_constant``), so offsets of
0, 10 mm and 1 m give the same iterations (to one) and pressures within
1e-9 of each other; the approach moves by the offset.  Before, the fixed
point took 13 / 11 / 9 outer iterations and the active set's pressure was
7.5e-8 away at 1 m (a 48^2 scene, rtol 1e-12).
"""

import numpy as np
import pytest
from mpi4py import MPI

from contactpetsc.builders import build, hertz
from contactpetsc.solver import solve

SLIDING = {"coefficient": 0.5, "compare_frictionless": False}


def offset_scene(method, offset, n=48, friction=None):
    """The paper's Hertz gap as a height map plus ``offset`` (mm); with friction a rigid body 1 (K2
    != 0)."""
    data = hertz(n, solver={"method": method, "operator": "fft", "rtol": 1e-12}, friction=friction)
    x = (np.arange(n) + 0.5 - n / 2) * (10.16 / n)
    heights = 0.5 * x[:, None] ** 2 / 25.4 + 0.5 * x[None, :] ** 2 / 50.8 + offset
    data["geometry"] = {"type": "height_map", "heights": heights}
    if friction:
        data["materials"]["body1"] = {"rigid": True}
    return build(data)


@pytest.mark.parametrize(
    "method, friction", [("cg", None), ("active-set", None), ("fixed-point", SLIDING)]
)
def test_an_offset_of_the_heights_changes_only_the_approach(method, friction):
    base = solve(offset_scene(method, 0.0, friction=friction), comm=MPI.COMM_SELF)
    assert base.summary.solve.method == method
    for offset in (10.0, 1000.0):
        shifted = solve(offset_scene(method, offset, friction=friction), comm=MPI.COMM_SELF)
        assert shifted.summary.solve.method == method
        assert abs(shifted.summary.solve.iterations - base.summary.solve.iterations) <= 1, (
            offset,
            shifted.summary.solve.iterations,
            base.summary.solve.iterations,
        )
        difference = np.max(np.abs(shifted.pressure - base.pressure)) / np.max(base.pressure)
        assert difference < 1e-9, (offset, difference)
        assert shifted.approach - base.approach == pytest.approx(offset, rel=1e-12)
        # the monitor's and the records' approach is the scene's, not the shifted problem's
        assert shifted.steps[-1].approach == pytest.approx(shifted.approach, rel=1e-12)
