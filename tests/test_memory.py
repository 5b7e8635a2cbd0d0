"""The memory estimate (issue 25, item 3): each stage of a solve that the scene asks for, the GMRES
restart, the fallback, and the estimate in the summary. Its agreement with measured peaks is a
benchmark (scripts/bench_memory.py, docs/memory.md), not a test."""

import dataclasses

from mpi4py import MPI

from contactpetsc import builders, memory
from contactpetsc.plan import make_plan
from contactpetsc.solver import solve

SELF = MPI.COMM_SELF


def _planned(data):
    scene = builders.build(data)
    return scene, make_plan(scene, SELF)


def test_the_active_set_counts_every_restart_vector():
    scene, plan = _planned(builders.hertz(256, solver={"operator": "fft", "method": "active-set"}))
    full = memory.method_bytes(scene.grid, plan, 1, settings=scene.solver)
    short = memory.method_bytes(
        scene.grid, plan, 1, settings=dataclasses.replace(scene.solver, gmres_restart=50)
    )
    assert full - short == 8.0 * 150 * scene.grid.size
    assert full == 8.0 * (200 + memory.KRYLOV_EXTRA_VECTORS) * scene.grid.size
    # two ranks hold half each
    assert memory.method_bytes(scene.grid, plan, 2, settings=scene.solver) == full / 2


def test_each_stage_the_scene_asks_for_is_estimated():
    scene, plan = _planned(
        builders.hertz(
            128, body2=builders.RIGID, solver={"operator": "fft"}, friction={"coefficient": 0.5}
        )
    )
    estimated = memory.estimate(scene, plan, 1)
    stages = estimated.stages
    assert plan.frictionless_comparison and plan.fallback == "active-set"
    assert set(stages) == {"solve", "comparison", "output"}
    assert stages["solve"] == memory.method_bytes(scene.grid, plan, 1, "fixed-point", scene.solver)
    # the fixed point's fallback (the active set with its GMRES basis) is estimated apart: it runs
    # only if needed
    assert estimated.fallback == estimated.process + memory.method_bytes(
        scene.grid, plan, 1, "active-set", scene.solver
    )
    assert estimated.fallback > estimated.bytes
    roller, roller_plan = _planned(
        builders.roller(32, 128, edge_elements="singular", analysis={"edge_extrapolation": True})
    )
    assert "extrapolation" in memory.estimate(roller, roller_plan, 1).stages
    data = builders.hertz(64)
    data["subsurface"] = {"depth": 2.0, "layers": 16}
    data["output"] = {"formats": ["summary", "xdmf"]}
    deep, deep_plan = _planned(data)
    kept = memory.estimate(deep, deep_plan, 1).stages["subsurface"]
    data["output"] = {"formats": ["summary"]}
    shallow, shallow_plan = _planned(data)
    # the volume kept for XDMF
    assert kept > memory.estimate(shallow, shallow_plan, 1).stages["subsurface"]


def test_the_dense_matrix_is_counted_twice_and_five_times_on_a_graded_blanket():
    uniform, plan = _planned(builders.hertz(40, solver={"operator": "dense", "symmetry": "none"}))
    matrix = 8.0 * uniform.grid.size**2
    assert memory.method_bytes(uniform.grid, plan, 1, settings=uniform.solver) >= 2 * matrix
    graded, graded_plan = _planned(builders.roller(20, 40, spacing_y="cosine"))
    assert graded_plan.operator == "dense"
    assert (
        memory.method_bytes(graded.grid, graded_plan, 1, settings=graded.solver)
        >= 5 * 8.0 * graded.grid.size**2
    )


def test_the_summary_reports_the_estimate_made_before_the_solve():
    scene = builders.build(builders.hertz(24))
    result = solve(scene, comm=SELF)
    block = result.summary.memory
    expected = memory.estimate(scene, make_plan(scene, SELF), 1)
    assert block.estimate == expected.bytes and block.peak_stage == expected.peak_stage
    assert block.estimate == block.process + max(block.stages.values())
    assert result.summary.as_dict()["memory"]["stages"] == expected.stages


def test_a_fallback_that_cannot_fit_is_not_started(monkeypatch):
    """The fixed point fails; its fallback, the active set, would need more than is available: the
    error says both, and no KSP is made."""
    from contactpetsc.errors import ConvergenceError
    from contactpetsc.solver import active_set, fixed_point

    scene = builders.build(
        builders.hertz(
            48, body2=builders.RIGID, solver={"operator": "fft"}, friction={"coefficient": 0.5}
        )
    )
    estimated = memory.estimate(scene, make_plan(scene, SELF), 1)

    def fails(self):
        raise ConvergenceError("the Cerruti fixed point does not converge (forced)")

    def never(self, *args, **kwargs):
        raise AssertionError("the fallback was started")

    monkeypatch.setattr(fixed_point.CerrutiFixedPoint, "solve", fails)
    monkeypatch.setattr(active_set.ActiveSetSolver, "__init__", never)
    # more than the estimate of the main solve, less than the fallback's
    monkeypatch.setattr(
        memory, "available_bytes", lambda: 0.5 * (estimated.bytes + estimated.fallback)
    )
    try:
        solve(scene, comm=SELF)
    except ConvergenceError as error:
        assert "forced" in str(error) and "its fallback, active-set, would need about" in str(error)
    else:
        raise AssertionError("no error")


def test_the_tangential_box_is_hertzs_contact_for_a_quadratic_gap_and_the_blanket_otherwise():
    """Issue 26: the stick-slip CG's arrays are on the contact's box. For the Hertz case the box
    predicted from Hertz's semi-axes (10 % wider, with the box's margins) is about the one the
    solve takes (the contact's bounding box; checked on a solved 128^2 shift within 25 %); a
    roller's is the whole blanket."""
    from mpi4py import MPI

    from contactpetsc.solver import solve

    data = builders.hertz(
        128,
        solver={"operator": "fft", "method": "cg"},
        friction={"coefficient": 0.5, "regime": "shift"},
        output={"formats": ["summary"]},
    )
    data["tangential"] = {"force": [0.25 * 88960.0, 0.0]}
    scene, plan = _planned(data)
    predicted = plan.tangential_box
    block = solve(scene, comm=MPI.COMM_SELF).summary.tangential
    i0, i1, j0, j1 = block.part
    solved = (i1 - i0) * (j1 - j0) / scene.grid.size
    assert 0.3 < solved < 0.7 and abs(predicted / solved - 1) < 0.25, (predicted, solved)
    roller = builders.roller(32, 64, friction={"coefficient": 0.3, "regime": "shift"})
    roller["tangential"] = {"force": [10.0, 0.0]}
    assert _planned(roller)[1].tangential_box == 1.0
