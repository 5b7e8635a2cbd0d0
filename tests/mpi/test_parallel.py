"""Assertions that hold on any number of ranks.

The suite runs this file serially and under ``mpiexec -n 2`` and ``-n 4``
(tests/test_mpi.py).  Distributed answers are compared with the same
computation on ``COMM_SELF`` in the same process.
"""

import dataclasses
import os

import numpy as np
import pytest
from mpi4py import MPI
from numpy.testing import assert_allclose

from contactpetsc.grid import Grid, RowLayout
from contactpetsc.influence import make_operator
from contactpetsc.solver import solve
from tests.helpers import global_norm, hertz_scene

WORLD = MPI.COMM_WORLD
K1 = 2.76e-6


def random_pressure(grid, seed=3):
    return np.random.default_rng(seed).uniform(0.0, 1000.0, grid.shape)


@pytest.mark.parametrize("shape, size", [((37, 53), (7.4, 3.18)), ((16, 5), (1.0, 4.0))])
def test_dense_and_fft_operators_agree(shape, size):
    grid = Grid(*shape, *size, centre_x=0.3, centre_y=-1.1)
    assert grid.half_x != grid.half_y
    layout = RowLayout.for_comm(grid, WORLD)
    pressure = random_pressure(grid)[layout.rows]
    dense = make_operator("dense", grid, WORLD, K1).apply(pressure)
    fft = make_operator("fft", grid, WORLD, K1).apply(pressure)
    error = global_norm(WORLD, fft - dense) / global_norm(WORLD, dense)
    assert error < 1e-12, (
        f"dense vs FFT relative difference {error:.2e} on {WORLD.Get_size()} ranks"
    )


def test_operator_matches_direct_summation_and_is_symmetric():
    grid = Grid(9, 14, 2.0, 5.0)
    layout = RowLayout.for_comm(grid, WORLD)
    operator = make_operator("fft", grid, WORLD, K1)
    from contactpetsc.influence.kernels import boussinesq_patch

    p_global = random_pressure(grid, seed=5)
    q_global = random_pressure(grid, seed=6)
    x, y = np.meshgrid(grid.x, grid.y, indexing="ij")
    xs, ys = x.ravel(), y.ravel()
    matrix = K1 * boussinesq_patch(
        xs[None, :] - xs[:, None], ys[None, :] - ys[:, None], grid.half_x, grid.half_y
    )
    expected = (matrix @ p_global.ravel()).reshape(grid.shape)[layout.rows]
    applied = operator.apply(p_global[layout.rows])
    assert_allclose(applied, expected, rtol=1e-12, atol=1e-15 * np.abs(expected).max())
    # dot test: <M p, q> = <p, M q>
    left = WORLD.allreduce(float(np.sum(applied * q_global[layout.rows])))
    right = WORLD.allreduce(
        float(np.sum(p_global[layout.rows] * operator.apply(q_global[layout.rows])))
    )
    assert abs(left - right) <= 1e-13 * abs(left)


@pytest.mark.parametrize(
    "operator, linear_solver, n",
    [("fft", "gmres", 24), ("dense", "gmres", 16), ("dense", "direct", 16)],
)
def test_distributed_solve_matches_one_rank(operator, linear_solver, n):
    scene = hertz_scene(n=n, operator=operator, linear_solver=linear_solver, rtol=1e-13)
    distributed = solve(scene, comm=WORLD)
    alone = solve(scene, comm=MPI.COMM_SELF)
    pressure = distributed.allgather("pressure")
    reference = alone.pressure
    error = np.linalg.norm(pressure - reference) / np.linalg.norm(reference)
    assert error < 1e-10, f"{WORLD.Get_size()} ranks vs 1: relative pressure difference {error:.2e}"
    assert (
        distributed.summary.solve.active_set_iterations == alone.summary.solve.active_set_iterations
    )
    assert_allclose(distributed.approach, alone.approach, rtol=1e-10)
    np.testing.assert_array_equal(distributed.allgather("contact"), alone.fields["contact"])


@pytest.mark.parametrize("direction", [0.0, 90.0, 180.0, 37.0])
def test_dense_and_fft_coupled_operators_agree(direction):
    from contactpetsc.influence import ContactKernel

    angle = np.radians(direction)
    kernel = ContactKernel(K1, -0.4 * K1, (np.cos(angle), np.sin(angle)))
    grid = Grid(37, 53, 7.4, 3.18)
    layout = RowLayout.for_comm(grid, WORLD)
    pressure = random_pressure(grid, seed=11)[layout.rows]
    dense = make_operator("dense", grid, WORLD, kernel).apply(pressure)
    fft = make_operator("fft", grid, WORLD, kernel).apply(pressure)
    error = global_norm(WORLD, fft - dense) / global_norm(WORLD, dense)
    assert error < 1e-12, (
        f"coupled dense vs FFT at {direction} deg: {error:.2e} on {WORLD.Get_size()} ranks"
    )
    # the Cerruti part really is there: it changes the result
    frictionless = make_operator("dense", grid, WORLD, K1).apply(pressure)
    assert global_norm(WORLD, dense - frictionless) > 1e-3 * global_norm(WORLD, dense)


def test_distributed_sliding_solve_matches_one_rank():
    from contactpetsc.scene import scene_from_text
    from tests.helpers import small_scene_dict, to_toml

    scene = small_scene_dict()
    scene["blanket"].update(patches_x=20, patches_y=18)
    scene["materials"]["body1"] = {"rigid": True}
    scene["solver"] = {"operator": "fft", "rtol": 1e-13}
    scene["friction"] = {"coefficient": 0.6, "sliding_direction": 120.0}
    scene = scene_from_text(to_toml(scene))
    distributed = solve(scene, comm=WORLD)
    alone = solve(scene, comm=MPI.COMM_SELF)
    error = np.linalg.norm(distributed.allgather("pressure") - alone.pressure) / np.linalg.norm(
        alone.pressure
    )
    assert error < 1e-10, f"sliding: {WORLD.Get_size()} ranks vs 1: {error:.2e}"
    assert_allclose(
        distributed.allgather("traction"), alone.fields["traction"], rtol=1e-9, atol=1e-9
    )
    assert_allclose(
        distributed.summary.friction.pressure_centre_shift,
        alone.summary.friction.pressure_centre_shift,
        rtol=1e-8,
    )


@pytest.mark.parametrize("friction", [False, True])
def test_fourier_preconditioner_gives_the_same_answer_in_fewer_iterations(friction):
    extra = 'preconditioner = "{}"'
    results = {}
    for preconditioner in ("fourier", "none"):
        scene = hertz_scene(
            n=48, operator="fft", rtol=1e-12, extra_solver=extra.format(preconditioner)
        )
        if friction:
            from dataclasses import replace

            from contactpetsc.materials import Material
            from contactpetsc.scene import Friction

            scene = replace(scene, body1=Material.rigid(), friction=Friction(0.7, 45.0, False))
        results[preconditioner] = solve(scene, comm=WORLD)
    fast, slow = results["fourier"], results["none"]
    pressure, reference = fast.allgather("pressure"), slow.allgather("pressure")
    error = np.linalg.norm(pressure - reference) / np.linalg.norm(reference)
    assert error < 1e-9, f"preconditioned vs plain GMRES: {error:.2e}"
    assert fast.summary.solve.ksp_iterations * 2 < slow.summary.solve.ksp_iterations, (
        fast.summary.solve.ksp_iterations_per_step,
        slow.summary.solve.ksp_iterations_per_step,
    )


@pytest.mark.parametrize("shape", [(13, 11), (6, 17)])
def test_dense_and_fft_singular_edge_operators_agree(shape):
    from contactpetsc.influence.singular import EdgeWeight

    grid = Grid(*shape, 2.6, 12.7)
    weight = EdgeWeight(6.35, grid.y_edges)
    layout = RowLayout.for_comm(grid, WORLD)
    coefficient = random_pressure(grid, seed=21)[layout.rows]
    from contactpetsc.influence import ContactKernel
    from contactpetsc.influence.singular import SingularFFTInfluence

    dense = make_operator("dense", grid, WORLD, K1, weight)
    # the table applied by FFT along x (make_operator's "fft" is now the O(N log N) operator, tested
    # below)
    fft = SingularFFTInfluence(grid, WORLD, ContactKernel(K1), weight)
    expected, applied = dense.apply(coefficient), fft.apply(coefficient)
    error = global_norm(WORLD, applied - expected) / global_norm(WORLD, expected)
    assert error < 1e-12, (
        f"singular dense vs FFT relative difference {error:.2e} on {WORLD.Get_size()} ranks"
    )
    # and on this rank alone: the distributed table is the serial one
    alone = make_operator("dense", grid, MPI.COMM_SELF, K1, weight)
    assert_allclose(alone.table, dense.table, rtol=0, atol=0)


def test_singular_and_graded_roller_solves_match_one_rank():
    from tests.helpers import roller_scene

    for scene in (
        roller_scene(24, 16, edge_elements="singular", operator="fft"),
        roller_scene(12, 10, spacing_y="cosine"),
    ):
        distributed = solve(scene, comm=WORLD)
        alone = solve(scene, comm=MPI.COMM_SELF)
        pressure = distributed.allgather("pressure")
        error = np.linalg.norm(pressure - alone.pressure) / np.linalg.norm(alone.pressure)
        assert error < 1e-10, f"{scene.title}: {WORLD.Get_size()} ranks vs 1: {error:.2e}"
        assert_allclose(distributed.approach, alone.approach, rtol=1e-10)
        if scene.singular_edges:
            assert_allclose(
                distributed.summary.stress_intensity.upper,
                alone.summary.stress_intensity.upper,
                rtol=1e-9,
            )


@pytest.mark.parametrize("operator, n", [("fft", 40), ("dense", 16), ("fft", 128)])
def test_constrained_cg_matches_one_rank_and_the_active_set(operator, n):
    # n = 128 starts from the nested 64 x 64 solution
    scene = hertz_scene(n=n, operator=operator, method="cg")
    distributed = solve(scene, comm=WORLD)
    alone = solve(scene, comm=MPI.COMM_SELF)
    pressure = distributed.allgather("pressure")
    error = np.linalg.norm(pressure - alone.pressure) / np.linalg.norm(alone.pressure)
    assert error < 1e-10, f"CG on {WORLD.Get_size()} ranks vs 1: {error:.2e}"
    assert distributed.summary.solve.iterations == alone.summary.solve.iterations
    reference = solve(hertz_scene(n=n, operator=operator, method="active-set"), comm=WORLD)
    error = np.linalg.norm(pressure - reference.allgather("pressure")) / np.linalg.norm(pressure)
    assert error < 1e-9, f"CG vs active set on {WORLD.Get_size()} ranks: {error:.2e}"


def test_trimmed_solve_matches_one_rank():
    scene = hertz_scene(n=128, size=24.0, operator="fft", method="cg")
    distributed = solve(scene, comm=WORLD)
    alone = solve(scene, comm=MPI.COMM_SELF)
    trimmed, reference = distributed.summary.solve.trim, alone.summary.solve.trim
    assert reference is not None and trimmed is not None
    # the same window and patches exactly; the approach bound (a coarse solve's) to round-off, which
    # depends on the alignment of the arrays a process's heap gives (numpy's vectorised sums)
    assert trimmed.approach_bound == pytest.approx(reference.approach_bound, rel=1e-12, abs=0.0)
    assert dataclasses.replace(trimmed, approach_bound=reference.approach_bound) == reference
    pressure = distributed.allgather("pressure")
    error = np.linalg.norm(pressure - alone.pressure) / np.linalg.norm(alone.pressure)
    assert error < 1e-10, f"trimmed on {WORLD.Get_size()} ranks vs 1: {error:.2e}"


@pytest.mark.parametrize(
    "n, ny, direction, size",
    [(128, 128, 0.0, 10.16), (48, 31, 225.0, 10.16), (256, 256, 100.0, 20.0)],
)
def test_fixed_point_sliding_matches_one_rank(n, ny, direction, size):
    """The lagged-Cerruti fixed point (coupled friction) on the FFT slabs: nested start at 128^2,
    trimmed on the oversized 20 mm blanket."""
    from contactpetsc.builders import RIGID, build, hertz

    scene = build(
        hertz(
            n,
            ny,
            size=size,
            body2=RIGID,
            solver={"operator": "fft"},
            friction={
                "coefficient": 0.5,
                "sliding_direction": direction,
                "compare_frictionless": False,
            },
        )
    )
    distributed = solve(scene, comm=WORLD)
    alone = solve(scene, comm=MPI.COMM_SELF)
    assert distributed.summary.solve.method == alone.summary.solve.method == "fixed-point"
    error = np.max(np.abs(distributed.allgather("pressure") - alone.pressure)) / np.max(
        alone.pressure
    )
    assert error < 1e-10, f"fixed point: {WORLD.Get_size()} ranks vs 1: {error:.2e}"
    assert abs(distributed.approach - alone.approach) < 1e-10 * abs(alone.approach)
    if n >= 128 and size < 15:  # (the trimmed part is under 128 patches a side: no nested start)
        assert distributed.summary.solve.coarse_iterations, "the nested start did not run"
    assert (distributed.summary.solve.trim is not None) == (size > 15), (
        distributed.summary.solve.trim
    )


@pytest.mark.parametrize(
    "shape, size_x", [((48, 96), 3.2), ((64, 256), 3.2), ((13, 11), 2.6), ((20, 9), 0.5)]
)
def test_fast_singular_operator_equals_the_table_operators(shape, size_x):
    """The O(N log N) singular-edge operator (far convolutions + exact sparse near part) against the
    nx ny^2 table, applied dense and by FFT, on this many ranks; and against one rank."""
    from contactpetsc.influence import ContactKernel
    from contactpetsc.influence.singular import EdgeWeight, SingularFFTInfluence
    from contactpetsc.influence.singular_fast import SingularSplitInfluence

    grid = Grid(*shape, size_x, 12.7)
    weight = EdgeWeight(6.35, grid.y_edges)
    layout = RowLayout.for_comm(grid, WORLD)
    fast = make_operator("fft", grid, WORLD, K1, weight)
    assert isinstance(fast, SingularSplitInfluence)
    references = {"FFT table": SingularFFTInfluence(grid, WORLD, ContactKernel(K1), weight)}
    if grid.size <= 5000:
        references["dense table"] = make_operator("dense", grid, WORLD, K1, weight)
    for seed in (3, 4):
        coefficient = random_pressure(grid, seed=seed)[layout.rows]
        applied = fast.apply(coefficient)
        for name, reference in references.items():
            expected = reference.apply(coefficient)
            error = global_norm(WORLD, applied - expected) / global_norm(WORLD, expected)
            worst = WORLD.allreduce(
                float(np.max(np.abs(applied - expected), initial=0.0)), op=MPI.MAX
            )
            largest = WORLD.allreduce(float(np.max(np.abs(expected), initial=0.0)), op=MPI.MAX)
            assert error < 1e-10 and worst < 1e-10 * largest, (
                name,
                error,
                worst / largest,
                WORLD.Get_size(),
            )
    # the same diagonal coefficients, averaged in another order
    assert fast.self_influence == pytest.approx(references["FFT table"].self_influence, rel=1e-14)
    alone = SingularSplitInfluence(grid, MPI.COMM_SELF, ContactKernel(K1), weight)
    whole = random_pressure(grid, seed=5)
    assert_allclose(
        fast.apply(whole[layout.rows]), alone.apply(whole)[layout.rows], rtol=1e-13, atol=0
    )


class _GlobalArrayWatch:
    """Records every whole field of a distributed grid that a contactpetsc function holds.

    The grids are those laid out over the ranks during the watch (every
    ``RowLayout.for_comm`` on more than one rank: the blanket, the trimmed
    part, the nested coarse grids).  A profile hook looks, at each return
    from a function of the package, at its local variables and return value:
    an array is a whole field of a grid ``nx x ny`` when its leading axes
    are ``(nx, ny)`` (flat arrays are not judged by their size: on 4 ranks a
    rank's flat field has as many entries as the whole coarse grid; the row
    gathers, which make the whole fields, are watched separately).  The
    padded FFT buffers and spectra (``2 nx`` rows, ``(ny + 1) / P`` columns a
    rank) are not whole fields: they shrink as 1/P.
    """

    def __init__(self):
        import contactpetsc

        self.package = os.path.dirname(contactpetsc.__file__)
        self.grids = set()
        self.found = []

    def _check(self, value, where):
        if isinstance(value, np.ndarray):
            for nx, ny in self.grids:
                if value.shape[:2] == (nx, ny):
                    self.found.append((where, value.shape, (nx, ny)))
        elif isinstance(value, (tuple, list)) and len(value) < 16:
            for item in value:
                self._check(item, where)

    def _profile(self, frame, event, arg):
        if event == "return" and frame.f_code.co_filename.startswith(self.package):
            where = (
                f"{os.path.relpath(frame.f_code.co_filename, self.package)}:{frame.f_code.co_name}"
            )
            for value in list(frame.f_locals.values()) + [arg]:
                self._check(value, where)

    def watch_layouts(self, monkeypatch):
        original = RowLayout.for_comm.__func__
        grids = self.grids

        def for_comm(cls, grid, comm):
            if comm.Get_size() > 1:
                grids.add((grid.nx, grid.ny))
            return original(cls, grid, comm)

        monkeypatch.setattr(RowLayout, "for_comm", classmethod(for_comm))

    def __enter__(self):
        import sys

        sys.setprofile(self._profile)
        return self

    def __exit__(self, *exc):
        import sys

        sys.setprofile(None)


def test_no_rank_holds_a_global_field_in_a_solve_with_nested_cg_trimming_and_friction(monkeypatch):
    """Issue 12: a sliding contact (fixed point with nested CG inner solves) on an oversized blanket
    (trimmed; the part has a nested start), with the frictionless comparison, solved without any
    rank holding an array of the whole blanket; the answer equals one rank's."""
    from contactpetsc.builders import RIGID, build, hertz

    if WORLD.Get_size() == 1:
        pytest.skip("on one rank every field is global")
    scene = build(
        hertz(
            384,
            size=20.0,
            body2=RIGID,
            solver={"operator": "fft"},
            friction={"coefficient": 0.5, "sliding_direction": 30.0},
        )
    )
    alone = solve(scene, comm=MPI.COMM_SELF)
    watch = _GlobalArrayWatch()
    watch.watch_layouts(monkeypatch)
    gathered = []
    for name in ("allgather", "gather"):
        original = getattr(RowLayout, name)

        def watched(self, comm, local, *args, _original=original, **kwargs):
            whole = _original(self, comm, local, *args, **kwargs)
            if whole is not None and whole.shape[:2] == self.grid.shape:
                gathered.append(whole.shape)
            return whole

        monkeypatch.setattr(RowLayout, name, watched)
    with watch:
        distributed = solve(scene, comm=WORLD)
    monkeypatch.undo()
    found = WORLD.allgather(watch.found[:5] + [("gather", shape, "") for shape in gathered[:5]])
    assert not any(found), f"whole fields per rank: {found}"
    # blanket, part, coarse
    assert scene.grid.shape in watch.grids and len(watch.grids) >= 3, watch.grids
    # the watch sees a whole field when there is one (the gap, evaluated on this process)
    from contactpetsc.symmetry import global_gap

    with watch:
        global_gap(scene.geometry, scene.grid)
    assert watch.found and watch.found[0][1] == scene.grid.shape, watch.found
    summary = distributed.summary
    assert summary.solve.trim is not None and summary.solve.method == "fixed-point", summary.plan
    assert summary.solve.coarse_iterations, "the nested start did not run"
    assert summary.friction.frictionless_approach is not None, (
        "the frictionless comparison did not run"
    )
    error = np.max(np.abs(distributed.allgather("pressure") - alone.pressure)) / np.max(
        alone.pressure
    )
    assert error < 1e-10, f"{WORLD.Get_size()} ranks vs 1: {error:.2e}"
    assert abs(distributed.approach - alone.approach) < 1e-10 * abs(alone.approach)


@pytest.mark.parametrize("case", ["capped", "sliding", "shift"])
def test_no_rank_holds_a_global_field_in_a_periodic_rough_solve(monkeypatch, case):
    """Issue 29: a generated periodic surface (made a rank's rows at a time), solved with a
    hardness cap (the CG's box constraint), in full sliding (the Cerruti fixed point on the
    periodic split operator) or under a tangential force with stick and slip (the periodic
    tangential blocks), its rough block (the rms slope from each rank's column
    slab, the clusters' union-find, the gap's histogram) and checks (the table's rows round a ring
    of the ranks): no rank holds an array of the whole blanket or of a coarse grid."""
    from contactpetsc.builders import periodic_rough
    from contactpetsc.scene import scene_from_dict

    if WORLD.Get_size() == 1:
        pytest.skip("on one rank every field is global")
    data = periodic_rough(128, 400.0, seed=2, hardness=6000.0 if case == "capped" else None)
    if case == "sliding":
        data["friction"] = {"coefficient": 0.3}
    if case == "shift":  # decoupled: the coupled passes' operators are the sliding case's
        data["friction"] = {"coefficient": 0.3, "regime": "shift", "coupling": "decoupled"}
        data["tangential"] = {"force": [0.5 * 0.3 * 400.0, 0.0]}
    scene = scene_from_dict(data, comm=WORLD)
    watch = _GlobalArrayWatch()
    watch.watch_layouts(monkeypatch)
    with watch:
        distributed = solve(scene, comm=WORLD)
    monkeypatch.undo()
    found = WORLD.allgather(watch.found[:5])
    assert not any(found), f"whole fields per rank: {found}"
    assert scene.grid.shape in watch.grids and len(watch.grids) >= 2, watch.grids  # and coarse
    assert distributed.summary.rough.clusters > 1
    with watch:  # the watch sees a whole field when there is one
        distributed.allgather("pressure")
    assert watch.found and watch.found[0][1] == scene.grid.shape, watch.found


def _vtk_cells(path):
    """Points, cells and cell arrays of a .vtu/.pvtu/.xdmf file read by VTK's own readers."""
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    reader = {
        ".vtu": vtk.vtkXMLUnstructuredGridReader,
        ".pvtu": vtk.vtkXMLPUnstructuredGridReader,
        ".xdmf": vtk.vtkXdmfReader,
    }[os.path.splitext(path)[1]]()
    reader.SetFileName(path)
    reader.Update()
    output = reader.GetOutputDataObject(0)
    if output.IsA("vtkMultiBlockDataSet"):
        output = output.GetBlock(0)
    data = output.GetCellData()
    arrays = {
        data.GetArrayName(k): vtk_to_numpy(data.GetArray(k))
        for k in range(data.GetNumberOfArrays())
    }
    centres = vtk.vtkCellCenters()
    centres.SetInputData(output)
    centres.Update()
    return vtk_to_numpy(centres.GetOutput().GetPoints().GetData()), arrays


def test_files_written_by_several_ranks_equal_one_ranks(tmp_path_factory):
    """Issue 12: each rank writes its rows of the XDMF/HDF5 file and its VTK piece; read back with
    meshio and VTK's readers, the fields equal, bit for bit, the files one rank writes of the same
    result."""
    import dataclasses

    import meshio

    from contactpetsc.builders import RIGID, build, hertz
    from contactpetsc.io import write_result

    root = tmp_path_factory.mktemp("parallel_output") if WORLD.Get_rank() == 0 else None
    root = WORLD.bcast(str(root) if root else None, root=0)
    scene = build(
        hertz(
            36,
            29,
            body2=RIGID,
            solver={"operator": "fft"},
            output={"directory": os.path.join(root, "many")},
            friction={"coefficient": 0.3, "sliding_direction": 40.0, "compare_frictionless": False},
        )
    )
    distributed = solve(scene, comm=WORLD)
    many = write_result(distributed)
    names = list(scene.output.fields)
    whole = {name: distributed.allgather(name) for name in names if name in distributed.fields}
    if WORLD.Get_rank() != 0:
        return
    assert "traction" in whole  # a vector field too
    alone = dataclasses.replace(
        distributed, layout=RowLayout(scene.grid, 0, 1), comm=MPI.COMM_SELF, fields=whole
    )
    one = write_result(
        alone, dataclasses.replace(scene.output, directory=os.path.join(root, "one"))
    )
    vtk_many = "contact.vtu" if WORLD.Get_size() == 1 else "contact.pvtu"
    assert (
        os.path.join(root, "many", vtk_many) in many
        and os.path.join(root, "one", "contact.vtu") in one
    )
    first, second = (
        meshio.read(os.path.join(root, kind, "contact.xdmf")) for kind in ("many", "one")
    )
    assert_allclose(first.points, second.points, rtol=0, atol=0)
    assert all((a.data == b.data).all() for a, b in zip(first.cells, second.cells, strict=True))
    assert sorted(first.cell_data) == sorted(second.cell_data) == sorted(whole)
    for name in whole:
        assert_allclose(
            np.concatenate(first.cell_data[name]),
            np.concatenate(second.cell_data[name]),
            rtol=0,
            atol=0,
            err_msg=name,
        )
    for pair in (
        ("many/contact.xdmf", "one/contact.xdmf"),
        (f"many/{vtk_many}", "one/contact.vtu"),
    ):
        (centres, arrays), (centres_one, arrays_one) = (
            _vtk_cells(os.path.join(root, path)) for path in pair
        )
        assert_allclose(centres, centres_one, rtol=0, atol=0, err_msg=pair[0])
        assert sorted(arrays) == sorted(arrays_one) and len(arrays) >= len(whole), (
            pair,
            sorted(arrays),
        )
        for name in arrays:
            assert_allclose(
                arrays[name], arrays_one[name], rtol=0, atol=0, err_msg=f"{pair[0]}: {name}"
            )
        # and the same as the fields the ranks held (not only consistent between writers)
        for name in whole:
            assert_allclose(
                arrays[name].ravel(),
                whole[name].ravel(),
                rtol=0,
                atol=0,
                err_msg=f"{pair[0]}: {name}",
            )
    # the point-data copies (issue 30, item 5): the ranks' corner means (each rank's edge rows from
    # its neighbours) are one rank's, bit for bit, and the mean of the cells around each corner
    # (numpy, apart)
    vtu_one = meshio.read(os.path.join(root, "one", "contact.vtu"))
    assert (
        sorted(first.point_data)
        == sorted(second.point_data)
        == sorted(vtu_one.point_data)
        == sorted(whole)
    )
    for name in whole:
        assert_allclose(
            first.point_data[name], second.point_data[name], rtol=0, atol=0, err_msg=name
        )
        assert_allclose(
            vtu_one.point_data[name], second.point_data[name], rtol=0, atol=0, err_msg=name
        )
        expected = corner_means(whole[name])
        assert_allclose(
            second.point_data[name].reshape(expected.shape),
            expected,
            rtol=1e-14,
            atol=1e-14 * np.max(np.abs(expected)),
            err_msg=name,
        )


def corner_means(cells):
    """The mean of the (1, 2 or 4) cells around each corner of a ``(nx, ny[, k])`` field:
    ``(nx+1, ny+1[, k])``."""
    nx, ny = cells.shape[:2]
    padded = np.full((nx + 2, ny + 2) + cells.shape[2:], np.nan)
    padded[1:-1, 1:-1] = cells
    around = np.stack([padded[:-1, :-1], padded[1:, :-1], padded[:-1, 1:], padded[1:, 1:]])
    return np.nanmean(around, axis=0)


def test_height_map_file_is_read_by_every_rank_in_part_and_solves_as_one_rank(tmp_path_factory):
    """Issue 12: a ``.npy`` height map is opened as a memory map on every rank (no rank loads it
    whole); the solve equals one rank's solve of the same heights given inline, and a NaN in the
    last rows (another rank's share of the finiteness check) is an error naming the field on every
    rank."""
    from contactpetsc.builders import RIGID, build, rough_surface
    from contactpetsc.errors import SceneError

    root = tmp_path_factory.mktemp("height_map") if WORLD.Get_rank() == 0 else None
    root = WORLD.bcast(str(root) if root else None, root=0)
    inline = rough_surface(40, 2e-4, ny=33, body2=RIGID, solver={"operator": "fft"}, seed=5)
    heights = np.asarray(inline["geometry"]["heights"])
    if WORLD.Get_rank() == 0:
        np.save(os.path.join(root, "surface.npy"), heights)
        poisoned = heights.copy()
        poisoned[-1, 3] = np.nan
        np.save(os.path.join(root, "poisoned.npy"), poisoned)
    WORLD.Barrier()
    from_file = dict(inline, geometry={"type": "height_map", "file": "surface.npy", "scale": 1.5})
    scene = build(from_file, base_dir=root, comm=WORLD)
    assert isinstance(scene.geometry.values, np.memmap)
    distributed = solve(scene, comm=WORLD)
    alone = solve(
        build(dict(inline, geometry={"type": "height_map", "heights": 1.5 * heights})),
        comm=MPI.COMM_SELF,
    )
    error = np.max(np.abs(distributed.allgather("pressure") - alone.pressure)) / np.max(
        alone.pressure
    )
    assert error < 1e-10, f"{WORLD.Get_size()} ranks vs 1: {error:.2e}"
    with pytest.raises(SceneError) as failure:
        build(
            dict(inline, geometry={"type": "height_map", "file": "poisoned.npy"}),
            base_dir=root,
            comm=WORLD,
        )
    assert failure.value.key == "geometry.file" and "NaN" in str(failure.value)


def test_subsurface_volume_on_several_ranks_equals_one_ranks(tmp_path_factory):
    """Issue 13, acceptance 4: the sliding Hertz volume computed and written by 1, 2 and 4 ranks is
    the same to 1e-10 (relative to the largest value of each field), and the file reads with meshio
    and VTK's XDMF reader with the field names and values written."""
    import dataclasses
    import json

    import meshio

    from contactpetsc.builders import RIGID, build, hertz
    from contactpetsc.io import write_result
    from contactpetsc.subsurface.volume import layer_depths

    root = tmp_path_factory.mktemp("subsurface") if WORLD.Get_rank() == 0 else None
    root = WORLD.bcast(str(root) if root else None, root=0)
    data = hertz(
        30,
        27,
        body2=RIGID,
        solver={"operator": "fft"},
        output={"directory": os.path.join(root, "many"), "formats": ["xdmf", "summary"]},
        friction={"coefficient": 0.3, "sliding_direction": 25.0, "compare_frictionless": False},
    )
    data["subsurface"] = {"depth": 2.5, "layers": 6, "spacing": "geometric"}
    scene = build(data)
    distributed = solve(scene, comm=WORLD)
    # the solve kept its volume (small): the writer writes those layers; the one-rank copy below
    # computes its own
    assert len(distributed.subsurface_volume.layers) == len(layer_depths(scene.subsurface))
    whole = {name: distributed.allgather(name) for name in distributed.fields}
    write_result(distributed)
    if WORLD.Get_rank() != 0:
        return
    alone = dataclasses.replace(
        distributed,
        layout=RowLayout(scene.grid, 0, 1),
        comm=MPI.COMM_SELF,
        fields=whole,
        # the one-rank volume computed again as it is written, the distributed one kept
        summary=dataclasses.replace(distributed.summary, subsurface=None),
        subsurface_volume=None,
    )
    write_result(alone, dataclasses.replace(scene.output, directory=os.path.join(root, "one")))
    many, one = (
        meshio.read(os.path.join(root, kind, "contact_subsurface.xdmf")) for kind in ("many", "one")
    )
    grid, depths = scene.grid, layer_depths(scene.subsurface)
    assert many.points.shape == (len(depths) * grid.size, 3)
    assert_allclose(many.points, one.points, rtol=0, atol=0)
    # body 2 is rigid: the stresses are body 1's, above the surface
    assert scene.subsurface.body == 1
    assert_allclose(np.unique(many.points[:, 2]), depths, rtol=0, atol=1e-15)
    assert (many.cells[0].data == one.cells[0].data).all() and many.cells[0].type == "hexahedron"
    names = [
        "von_mises",
        "tresca",
        "max_shear",
        "principal",
        "hydrostatic",
        "orthogonal_shear_xz",
        "orthogonal_shear_yz",
        "stress",
    ]
    assert sorted(many.point_data) == sorted(one.point_data) == sorted(names)
    for name in names:
        scale = np.max(np.abs(one.point_data[name]))
        assert scale > 0, name
        assert_allclose(
            many.point_data[name], one.point_data[name], rtol=0, atol=1e-10 * scale, err_msg=name
        )
    # the maxima of the summaries agree too
    blocks = [
        json.load(open(os.path.join(root, kind, "summary.json")))["subsurface"]
        for kind in ("many", "one")
    ]
    for name, entry in blocks[1]["maxima"].items():
        assert abs(blocks[0]["maxima"][name]["value"] - entry["value"]) <= 1e-10 * abs(
            entry["value"]
        ), name
    # VTK's own reader: the names and the values written
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    reader = vtk.vtkXdmfReader()
    reader.SetFileName(os.path.join(root, "many", "contact_subsurface.xdmf"))
    reader.Update()
    output = reader.GetOutputDataObject(0)
    if output.IsA("vtkMultiBlockDataSet"):
        output = output.GetBlock(0)
    assert output.GetNumberOfPoints() == len(many.points)
    assert output.GetNumberOfCells() == (len(depths) - 1) * (grid.nx - 1) * (grid.ny - 1)
    point_data = output.GetPointData()
    read = {
        point_data.GetArrayName(k): vtk_to_numpy(point_data.GetArray(k))
        for k in range(point_data.GetNumberOfArrays())
    }
    assert sorted(read) == sorted(names)
    for name in names:
        expected = many.point_data[name]
        # VTK expands "Tensor6" (xx xy xz yy yz zz) to 3 x 3
        if name == "stress" and read[name].shape[-1] == 9:
            expected = expected[:, [0, 1, 2, 1, 3, 4, 2, 4, 5]]
        assert_allclose(read[name].reshape(expected.shape), expected, rtol=0, atol=0, err_msg=name)


def test_the_picture_is_drawn_from_the_same_numbers_on_every_rank_count():
    """contact.png (issue 24, item 7): the sampled pressure map, the centre lines and the von Mises
    section that rank 0 draws are the one-rank ones (to 1e-10), with no rank gathering a whole
    field."""
    from contactpetsc.builders import build, hertz
    from contactpetsc.io import picture

    data = hertz(30, 27, solver={"operator": "fft"})
    data["subsurface"] = {"depth": 2.0, "layers": 4, "fields": ["von_mises"]}
    scene = build(data)
    distributed, alone = solve(scene, comm=WORLD), solve(scene, comm=MPI.COMM_SELF)
    drawn = [
        picture._sampled_map(distributed),
        picture._centre_lines(distributed),
        picture._section(distributed),
    ]
    expected = [picture._sampled_map(alone), picture._centre_lines(alone), picture._section(alone)]
    if WORLD.Get_rank() != 0:
        assert drawn == [None, None, None]
        return
    (_, _, sampled), (_, _, sampled1) = drawn[0], expected[0]
    assert_allclose(sampled, sampled1, rtol=1e-10, atol=1e-10 * np.max(sampled1))
    for (_, values, at), (_, values1, at1) in zip(drawn[1], expected[1], strict=True):
        assert at == at1
        assert_allclose(values, values1, rtol=1e-10, atol=1e-10 * np.max(values1))
    (_, _, section), (_, _, section1) = drawn[2], expected[2]
    assert section.shape == (4, 30)
    assert_allclose(section, section1, rtol=1e-10, atol=1e-10 * np.max(section1))


@pytest.mark.parametrize("nx", [7, max(1, WORLD.Get_size() - 1)])
def test_corner_means_from_the_neighbours_rows_alone(nx):
    """io.mesh.CornerField: each rank's corner rows from its own cells and one row of each neighbour
    (ranks without rows skipped, as when nx < ranks) equal the means of the whole field's cells."""
    from contactpetsc.io.mesh import CornerField

    grid = Grid(nx, 5, 3.0, 2.0)
    layout = RowLayout.for_comm(grid, WORLD)
    whole = np.arange(grid.size, dtype=float).reshape(grid.shape) ** 1.5
    field = CornerField(whole[layout.rows], layout, WORLD)
    assert len(field.halo) <= 2
    start, stop = layout.row_start, layout.row_start + layout.row_count
    mine = [values for _, values in field.blocks(start, stop + 1)] if layout.row_count else []
    pieces = WORLD.allgather(
        (start, np.concatenate(mine).reshape(-1, grid.ny + 1) if mine else None)
    )
    expected = corner_means(whole)
    for first, rows in pieces:
        if rows is not None:
            assert_allclose(
                rows, expected[first : first + len(rows)], rtol=1e-14, err_msg=str(first)
            )


@pytest.mark.parametrize("spacing_y", ["uniform", "cosine"])
def test_the_checks_direct_sums_are_those_of_one_rank(spacing_y):
    """The post-solve check's routes (solver/verify.py) on the ranks' rows equal the same sums on
    one rank: the whole product, the sampled sums reduced over the ranks and the lattice over a
    contact mask."""
    from contactpetsc.influence import ContactKernel
    from contactpetsc.solver.verify import contact_lattice, direct_product, sampled_direct

    grid = Grid(11, 6, 4.0, 3.0, spacing_y=spacing_y)
    kernel = ContactKernel(K1, -0.2 * K1)
    layout, serial = RowLayout.for_comm(grid, WORLD), RowLayout.for_comm(grid, MPI.COMM_SELF)
    pressure = random_pressure(grid)
    whole = direct_product(grid, MPI.COMM_SELF, serial, kernel, pressure)
    assert_allclose(
        direct_product(grid, WORLD, layout, kernel, pressure[layout.rows]),
        whole[layout.rows],
        rtol=1e-14,
        atol=0.0,
    )
    contact = np.zeros(grid.shape, dtype=bool)
    contact[3:8, 1:5] = True
    points = contact_lattice(grid, WORLD, layout, contact[layout.rows])
    assert points == contact_lattice(grid, MPI.COMM_SELF, serial, contact)
    assert {i for i, _ in points} == {3, 4, 5, 6, 7} and {j for _, j in points} == {1, 2, 3, 4}
    if grid.is_uniform:
        sampled = sampled_direct(grid, WORLD, layout, kernel, pressure[layout.rows], points)
        assert_allclose(sampled, [whole[i, j] for i, j in points], rtol=1e-13, atol=0.0)


@pytest.mark.parametrize("coupling", ["decoupled", "goodman", "full"])
def test_stick_slip_of_dissimilar_bodies_matches_one_rank(coupling):
    """A shift of dissimilar bodies (each coupling), a force at an angle, nu != 0 (the coupling
    block): the pressure, traction, stick set and shift of several ranks equal one rank's to
    1e-10, and so do the stresses under the surface of the stick-slip traction (the largest von
    Mises stress and its place)."""
    from contactpetsc.builders import build, hertz

    data = hertz(
        40,
        size=1.2,
        radius_x=10.0,
        radius_y=14.0,
        force=100.0,
        body1={"young_modulus": 7.0e4, "poisson_ratio": 0.33},
        body2={"young_modulus": 2.1e5, "poisson_ratio": 0.28},
        solver={"operator": "fft", "method": "cg", "rtol": 1e-12},
        friction={"coefficient": 0.4, "regime": "shift", "coupling": coupling},
    )
    data["tangential"] = {"force": [20.0, 12.0]}
    data["subsurface"] = {"depth": 0.3, "layers": 4, "fields": ["von_mises"]}
    scene = build(data)
    distributed = solve(scene, comm=WORLD)
    alone = solve(scene, comm=MPI.COMM_SELF)
    many, one = (run.summary.subsurface.maxima["von_mises"] for run in (distributed, alone))
    assert_allclose(many.value, one.value, rtol=1e-10)
    assert_allclose(many.location, one.location, rtol=0, atol=1e-12)
    rows = distributed.layout.rows
    for name in ("pressure", "traction_x", "traction_y", "slip_x", "slip_y"):
        scale = np.abs(alone.fields[name]).max()
        difference = np.abs(distributed.fields[name] - alone.fields[name][rows]).max()
        assert WORLD.allreduce(difference, op=MPI.MAX) < 1e-10 * scale, name
    assert_allclose(
        np.nan_to_num(distributed.fields["stick"], nan=-1.0),
        np.nan_to_num(alone.fields["stick"][rows], nan=-1.0),
    )
    first, second = distributed.summary.tangential, alone.summary.tangential
    # solved on the contact's box: the part's rows fetched from and embedded into the ranks' rows
    assert first.part is not None and first.part == second.part
    assert first.coupling_passes == second.coupling_passes
    assert first.stick_patches == second.stick_patches
    assert_allclose(first.shift, second.shift, rtol=1e-10)
    assert_allclose(first.force, [20.0, 12.0], rtol=1e-12)


def test_the_stick_slip_preconditioners_coarse_levels_match_one_rank():
    """Issue 26: a level of the stick-slip preconditioner made on halved blankets (block means
    fetched across ranks, copies back) on several ranks equals one rank's to rounding."""
    from contactpetsc.influence.tangential import TangentialInfluence
    from contactpetsc.solver import stick_slip

    grid = Grid(64, 48, 3.2, 2.4)
    values = np.random.default_rng(5).normal(size=grid.shape)
    answers = []
    for comm in (WORLD, MPI.COMM_SELF):
        operator = TangentialInfluence("fft", grid, comm, 8.0e4, 0.3)
        method = stick_slip.StickSlipCG(
            operator, np.ones(operator.layout.local_size), force=(0.0, 0.0), nested=False
        )
        rows = operator.layout.rows
        out = np.array(values[rows].ravel())
        method._level_inverse(out, 3)
        assert method._level_chain(3), "no coarse level"
        answers.append((rows, out.reshape(-1, grid.ny)))
    (rows, distributed), (_, alone) = answers
    difference = np.abs(distributed - alone[rows]).max()
    assert WORLD.allreduce(difference, op=MPI.MAX) < 1e-13 * np.abs(alone).max()


def test_a_load_historys_time_series_on_several_ranks_equals_one_ranks(tmp_path_factory):
    """Issue 26: a three-state history solved and written as its XDMF time series by several
    ranks (each its rows of every state) holds the fields of the same history solved on one rank
    (to 1e-10 of each field's largest value), and the same series document."""
    import h5py

    from contactpetsc.builders import build, hertz
    from contactpetsc.io import write_result

    root = tmp_path_factory.mktemp("history_series") if WORLD.Get_rank() == 0 else None
    root = WORLD.bcast(str(root) if root else None, root=0)
    data = hertz(30, size=0.4, radius_x=10.0, radius_y=10.0, force=100.0)
    data["friction"] = {"coefficient": 0.5, "regime": "shift"}
    del data["load"]
    data["history"] = [
        {"normal_force": 100.0, "tangential_force": [force, 0.0]} for force in (12.0, 24.0, -6.0)
    ]
    for kind, comm in (("many", WORLD), ("one", MPI.COMM_SELF)):
        if kind == "one" and WORLD.Get_rank() != 0:
            break
        data["output"] = {"directory": os.path.join(root, kind), "formats": ["xdmf"]}
        write_result(solve(build(data), comm=comm))
    WORLD.Barrier()
    if WORLD.Get_rank() != 0:
        return
    texts = [
        open(os.path.join(root, kind, "contact_history.xdmf")).read() for kind in ("many", "one")
    ]
    assert texts[0] == texts[1] and texts[0].count('<Time Value="') == 3
    for k in (1, 2, 3):
        name = f"contact_history_{k:03d}.h5"
        with h5py.File(os.path.join(root, "many", name)) as many:
            with h5py.File(os.path.join(root, "one", name)) as one:
                for field in ("pressure", "traction_x", "traction_y", "slip_x"):
                    expected = one[f"fields/{field}"][()]
                    difference = np.abs(many[f"fields/{field}"][()] - expected).max()
                    assert difference <= 1e-10 * np.abs(expected).max(), (k, field)


def test_steady_rolling_matches_one_rank(nx=130):
    """Issue 27: steady rolling with partial slip and spin (the upwind difference's row from the
    next rank, its inverse's sums from the later ranks, GMRES's inner products, the nested start
    from 65 rows) on several ranks equals one rank's to 1e-10; 130 rows over 4 ranks are shared
    unevenly."""
    from contactpetsc.influence.tangential import TangentialInfluence
    from contactpetsc.solver.rolling import SteadyRolling

    grid = Grid(nx, 128, 2.3, 1.61)
    x, y = grid.x[:, None], grid.y[None, :]
    pressure = np.sqrt(np.clip(1.0 - x**2 - (y / 0.7) ** 2, 0.0, None))
    states = []
    for comm in (WORLD, MPI.COMM_SELF):
        operator = TangentialInfluence("fft", grid, comm, 1.0, 0.3)
        rows = operator.layout.rows
        bound = 0.4 * pressure[rows].ravel()
        states.append(
            (rows, SteadyRolling(operator, bound, (0.05, 0.03), 0.02, rtol=1e-11).solve())
        )
    (rows, distributed), (_, alone) = states
    scale = np.abs(alone.traction).max()
    local = alone.traction.reshape(2, nx, 128)[:, rows].reshape(2, -1)
    difference = WORLD.allreduce(float(np.abs(distributed.traction - local).max()), op=MPI.MAX)
    assert difference <= 1e-10 * scale
    stick = alone.stick.reshape(nx, 128)[rows].ravel()
    assert WORLD.allreduce(bool(np.array_equal(distributed.stick, stick)), op=MPI.LAND)
    assert np.allclose(distributed.force, alone.force, rtol=1e-10, atol=0)
    assert 0 < np.count_nonzero(alone.stick) < np.count_nonzero(pressure)


@pytest.mark.parametrize("nx", [9, 16])
def test_the_upwind_difference_and_its_inverse_match_one_rank(nx):
    """Issue 27: the rolling preconditioner's D^-1 (sums over the rows downstream, across ranks)
    and D (the next rank's first row) on several ranks equal one rank's; 9 rows leave a rank of 4
    with 2."""
    from contactpetsc.solver.rolling import Upwind

    grid = Grid(nx, 5, 0.1 * nx, 0.5)
    values = np.random.default_rng(7).normal(size=(2, nx, 5))
    answers = []
    for comm in (WORLD, MPI.COMM_SELF):
        layout = RowLayout.for_comm(grid, comm)
        upwind = Upwind(layout, comm)
        mine = np.ascontiguousarray(values[:, layout.rows]).reshape(2, -1)
        answers.append((layout.rows, upwind.inverse(mine), upwind.difference(mine)))
    (rows, inverse, difference), (_, inverse_alone, difference_alone) = answers
    for distributed, alone in ((inverse, inverse_alone), (difference, difference_alone)):
        local = alone.reshape(2, nx, 5)[:, rows].reshape(2, -1)
        assert WORLD.allreduce(float(np.abs(distributed - local).max()), op=MPI.MAX) < 1e-12


@pytest.mark.parametrize("nx", [36, 42])
def test_the_nested_interpolation_matches_one_rank(nx):
    """Issue 27: the rolling start's bilinear interpolation fetches its parents' neighbouring
    rows across the ranks: on several ranks the fine field is one rank's, bit for bit."""
    from contactpetsc.solver.nested import coarse_level, interpolate

    grid = Grid(nx, 20, 3.6, 2.0, 0.0, 0.0)
    fields = []
    for comm in (WORLD, MPI.COMM_SELF):
        layout = RowLayout.for_comm(grid, comm)
        coarse_grid, coarse_layout = coarse_level(layout, comm, coarsest=8)
        rows = np.arange(coarse_layout.row_start, coarse_layout.row_start + coarse_layout.row_count)
        coarse = np.sin(rows[:, None] * 0.7) * np.cos(np.arange(coarse_grid.ny)[None, :] * 0.3)
        fields.append((layout, interpolate(layout, coarse_layout, comm, coarse.ravel())))
    (layout, distributed), (_, alone) = fields
    local = alone.reshape(nx, 20)[layout.rows].ravel()
    assert WORLD.allreduce(float(np.abs(distributed - local).max(initial=0.0)), op=MPI.MAX) == 0.0


def test_a_rolling_scene_on_several_ranks_equals_one_ranks():
    """Issue 27 through the pipeline: the normal solve, the contact's part, rolling on it with
    spin, the embedded fields and the summary's reductions: on several ranks as on one, 1e-10."""
    from contactpetsc.solver import solve
    from tests.test_rolling import sphere_scene

    scene = sphere_scene(n=64, creepage=(4e-4, 1e-4), spin=2e-4)
    results = [solve(scene, comm=comm) for comm in (WORLD, MPI.COMM_SELF)]
    distributed, alone = (result.summary.rolling for result in results)
    assert np.allclose(distributed.force, alone.force, rtol=1e-10, atol=0)
    assert np.isclose(distributed.spin_moment, alone.spin_moment, rtol=1e-10)
    assert np.isclose(distributed.frictional_power, alone.frictional_power, rtol=1e-10)
    assert (distributed.stick_patches, distributed.slip_patches) == (
        alone.stick_patches,
        alone.slip_patches,
    )
    rows = results[0].layout.rows
    for name in ("traction_x", "traction_y", "power_density"):
        local = results[1].fields[name][rows]
        difference = np.abs(results[0].fields[name] - local).max(initial=0.0)
        scale = np.abs(results[1].fields[name]).max()
        assert WORLD.allreduce(float(difference), op=MPI.MAX) <= 1e-10 * scale, name


def test_rolling_under_force_control_on_several_ranks_equals_one_ranks():
    """Issue 27: force control (the creepages' Newton steps, the force's derivative by GMRES,
    the warm starts) on several ranks finds one rank's creepages to 1e-10."""
    from contactpetsc.solver import solve
    from tests.test_rolling import sphere_scene

    scene = sphere_scene(n=48, force=(120.0, -40.0), spin=2e-4)
    distributed, alone = (
        solve(scene, comm=comm).summary.rolling for comm in (WORLD, MPI.COMM_SELF)
    )
    assert np.allclose(distributed.creepage, alone.creepage, rtol=1e-10, atol=0)
    assert np.allclose(distributed.force, alone.force, rtol=1e-10, atol=0)
    assert distributed.creepage_steps == alone.creepage_steps


def test_a_tilted_rolling_roller_on_several_ranks_equals_one_ranks():
    """Issue 27, acceptance 3: the crowned roller tilted by 2e-3 with sharp ends, rolling (64 x 128
    patches, uneven rows on 4 ranks' share of the contact's box): its tractions, creep force and
    spin moment on several ranks as on one, 1e-10."""
    from contactpetsc.solver import solve
    from tests.test_rolling import roller_scene

    scene = roller_scene(64, 128)
    results = [solve(scene, comm=comm) for comm in (WORLD, MPI.COMM_SELF)]
    distributed, alone = (result.summary.rolling for result in results)
    assert np.allclose(distributed.force, alone.force, rtol=1e-10, atol=1e-10 * alone.force[0])
    assert np.isclose(distributed.spin_moment, alone.spin_moment, rtol=1e-10)
    assert distributed.stick_patches == alone.stick_patches
    rows = results[0].layout.rows
    scale = np.abs(results[1].fields["traction_x"]).max()
    for name in ("traction_x", "traction_y"):
        local = results[1].fields[name][rows]
        difference = np.abs(results[0].fields[name] - local).max(initial=0.0)
        assert WORLD.allreduce(float(difference), op=MPI.MAX) <= 1e-10 * scale, name


def test_coupled_rolling_of_dissimilar_bodies_on_several_ranks_equals_one_ranks():
    """Issue 27: dissimilar bodies rolling fully coupled (the passes: the normal problem with the
    traction's gap change, rolling with the pressure's tangential displacement upwind-differenced
    across the ranks' rows) with creepages and spin: on several ranks as on one, the passes
    alike, the creep force, the pressures and the tractions 1e-10."""
    from contactpetsc.solver import solve
    from tests.test_rolling import dissimilar_sphere

    results = [solve(dissimilar_sphere("fft", n=32), comm=comm) for comm in (WORLD, MPI.COMM_SELF)]
    distributed, alone = (result.summary.rolling for result in results)
    assert distributed.coupling_passes == alone.coupling_passes
    assert np.allclose(distributed.force, alone.force, rtol=1e-10, atol=0)
    rows = results[0].layout.rows
    for name in ("pressure", "traction_x", "traction_y"):
        local = results[1].fields[name].reshape(results[1].grid.nx, -1)[rows].ravel()
        difference = np.abs(results[0].fields[name].ravel() - local).max(initial=0.0)
        scale = np.abs(results[1].fields[name]).max()
        assert WORLD.allreduce(float(difference), op=MPI.MAX) <= 1e-10 * scale, name


@pytest.mark.parametrize("edge_elements", ["constant", "singular"])
def test_a_bearing_roller_and_its_slices_on_several_ranks_equal_one_ranks(edge_elements):
    """Issue 28: an elastic roller with Fujiwara and Kawase's profile, tilted, on an outer
    raceway, cut into slices (each rank its rows' part of the columns, reduced), with constant or
    singular edge elements: the pressure and every slice quantity as on one rank."""
    from contactpetsc.builders import bearing, build

    scene = build(
        bearing(
            30,
            64,
            profile="fujiwara-kawase",
            design_load=4000.0,
            k1=1.2,
            k2=0.7,
            edge_drop=0.008,
            slope=0.0015,
            raceway="outer",
            raceway_diameter=70.0,
            slices=16,
            blanket={"edge_elements": edge_elements},
            solver={"rtol": 1e-12},
        )
    )
    distributed = solve(scene, comm=WORLD)
    alone = solve(scene, comm=MPI.COMM_SELF)
    reference = alone.pressure
    difference = np.abs(distributed.allgather("pressure") - reference).max() / reference.max()
    assert difference < 1e-10, f"{WORLD.Get_size()} ranks vs 1: {difference:.2e}"
    ours, theirs = distributed.summary.slices, alone.summary.slices
    for name in ("load", "max_pressure", "width", "load_per_length"):
        assert_allclose(getattr(ours, name), getattr(theirs, name), rtol=1e-10, atol=1e-10)
    assert ours.loaded == theirs.loaded and ours.loaded_length == theirs.loaded_length
    assert ours.iso == theirs.iso
    assert ours.edge_stress_ratio == pytest.approx(theirs.edge_stress_ratio, rel=1e-10)


@pytest.mark.parametrize("kernel", ["exact", "spectral"])
def test_a_periodic_rough_contact_on_several_ranks_equals_one_ranks(kernel):
    """Issue 29: a periodic blanket (its circular FFT, each rank its rows and its columns of the
    spectrum; the check's direct circular sums round a ring of the ranks) solves as on one rank."""
    from contactpetsc.scene import scene_from_dict

    rng = np.random.default_rng(11)
    n = 48
    # a smooth random periodic surface: a few low modes
    k = np.fft.fftfreq(n) * n
    spectrum = (rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n))) / (
        1.0 + np.hypot(k[:, None], k[None, :]) ** 2
    )
    heights = np.real(np.fft.ifft2(spectrum))
    heights = 1e-3 * (heights - heights.min()) / np.ptp(heights)
    data = {
        "geometry": {"type": "height_map", "heights": heights.tolist()},
        "materials": {
            "body1": {"rigid": True},
            "body2": {"young_modulus": 1e3, "poisson_ratio": 0.3},
        },
        "load": {"normal_force": 0.2},
        "blanket": {"size_x": 1.0, "size_y": 1.0, "patches_x": n, "patches_y": n, "periodic": True},
        "influence": {"kernel": kernel},
        "solver": {"rtol": 1e-12},
    }
    scene = scene_from_dict(data)
    distributed = solve(scene, comm=WORLD)
    alone = solve(scene, comm=MPI.COMM_SELF)
    difference = np.abs(distributed.allgather("pressure") - alone.pressure).max()
    assert difference < 1e-10 * alone.pressure.max(), f"{WORLD.Get_size()} ranks: {difference:.2e}"
    assert 0.05 < alone.summary.normal.contact_area < 0.9  # partial contact of several spots
    assert distributed.summary.checks.displacement.route == "periodic-sampled"
    # the rough block: the height map's spectral slope from each rank's column slab, the clusters
    many, one = distributed.summary.rough, alone.summary.rough
    assert many.rms_slope == pytest.approx(one.rms_slope, rel=1e-12)
    assert (many.clusters, many.largest_cluster) == (one.clusters, one.largest_cluster)


@pytest.mark.parametrize("shape", [(64, 48), (37, 30)])
def test_a_generated_surface_is_the_same_bit_for_bit_on_any_number_of_ranks(shape):
    """Issue 29: the self-affine generator's columns seeded by their wavenumber, each 1-D transform
    a column or a row at a time, the normalisation summed in a fixed order: the surface is equal
    bit for bit on 1, 2 and 4 ranks, each rank making its own rows."""
    from contactpetsc.surfaces import SelfAffine, generate

    grid = Grid(*shape, 1.0, 0.8)
    surface = SelfAffine(0.7, 0.3, 0.06, seed=9, rms_slope=0.08)
    local = generate(surface, grid, WORLD)
    layout = RowLayout.for_comm(grid, WORLD)
    assert local.shape == layout.local_shape
    gathered = layout.allgather(WORLD, local)
    alone = generate(surface, grid, MPI.COMM_SELF)
    assert np.array_equal(gathered, alone), np.abs(gathered - alone).max()


@pytest.mark.parametrize("kernel", ["exact", "spectral"])
def test_sliding_friction_on_a_periodic_rough_surface_on_several_ranks_equals_one_ranks(kernel):
    """Issue 29: full sliding (mu 0.3, rigid on steel) on a generated periodic surface: the
    Cerruti fixed point on the periodic split operator (each rank its rows and its columns of both
    spectra, the Cerruti one complex) as on one rank, pressure and tangential force."""
    from contactpetsc.builders import periodic_rough
    from contactpetsc.scene import scene_from_dict

    data = periodic_rough(48, 300.0, seed=5)
    data.update(friction={"coefficient": 0.3}, influence={"kernel": kernel})
    data["solver"] = {"rtol": 1e-12}
    scene = scene_from_dict(data, comm=WORLD)
    distributed = solve(scene, comm=WORLD)
    alone = solve(scene, comm=MPI.COMM_SELF)
    assert distributed.summary.solve.method == alone.summary.solve.method == "fixed-point"
    difference = np.abs(distributed.allgather("pressure") - alone.pressure).max()
    assert difference < 1e-10 * alone.pressure.max(), f"{WORLD.Get_size()} ranks: {difference:.2e}"
    assert distributed.summary.friction.tangential_force == pytest.approx(
        alone.summary.friction.tangential_force, rel=1e-12
    )
    assert distributed.summary.checks.displacement.passed


@pytest.mark.parametrize("coupling", ["full", "decoupled"])
def test_stick_and_slip_on_a_periodic_rough_surface_on_several_ranks_equals_one_ranks(coupling):
    """Issue 29: a tangential force (0.5 mu P) on a generated periodic surface, rigid on steel:
    the stick-slip CG on the periodic tangential blocks (each rank its rows and its columns of
    the three spectra, the 2 x 2 symbol combined there), fully coupled the Panagiotopoulos passes
    with the periodic Cerruti operators too (mu 0.2: the passes contract at mu |beta| = 0.06,
    fewer of them), decoupled mu 0.4: the traction, the stick zone and the shift as on one
    rank."""
    from contactpetsc.builders import periodic_rough
    from contactpetsc.scene import scene_from_dict

    mu = 0.2 if coupling == "full" else 0.4
    data = periodic_rough(48, 300.0, seed=5)
    data.update(
        friction={"coefficient": mu, "regime": "shift", "coupling": coupling},
        tangential={"force": [0.5 * mu * 300.0, 0.0]},
        solver={"rtol": 1e-12},
    )
    distributed = solve(scene_from_dict(data, comm=WORLD), comm=WORLD)
    alone = solve(scene_from_dict(data), comm=MPI.COMM_SELF)
    traction = alone.fields["traction_x"]
    for name in ("traction_x", "traction_y", "pressure"):
        difference = np.abs(distributed.allgather(name) - alone.fields[name]).max()
        assert difference < 1e-10 * np.abs(traction).max(), f"{name}: {difference:.2e}"
    assert np.array_equal(distributed.allgather("stick"), alone.fields["stick"], equal_nan=True)
    ours, theirs = distributed.summary.tangential, alone.summary.tangential
    assert ours.shift == pytest.approx(theirs.shift, rel=1e-10, abs=1e-10 * abs(theirs.shift[0]))
    assert ours.stick_patches == theirs.stick_patches > 0 and theirs.slip_patches > 0
    assert ours.displacement_check.route == "periodic-sampled" and ours.displacement_check.passed


def test_an_area_load_sweep_on_several_ranks_equals_one_ranks(tmp_path_factory):
    """Issue 29: a load sweep on a generated periodic surface, each load warm-started from the
    previous one's pressure (each rank its rows), equals the same sweep on one rank."""
    from contactpetsc.builders import periodic_rough, to_toml
    from contactpetsc.studies.sweep import sweep

    folder = WORLD.bcast(str(tmp_path_factory.mktemp("sweep")) if WORLD.Get_rank() == 0 else None)
    path = os.path.join(folder, "scene.toml")
    data = periodic_rough(48, 100.0, seed=7)
    data.update(solver={"rtol": 1e-12}, output={"formats": ["summary"]})
    if WORLD.Get_rank() == 0:
        with open(path, "w") as stream:
            stream.write(to_toml(data))
    WORLD.Barrier()
    settings = [("load.normal_force", [100.0, 300.0, 900.0])]
    many = sweep(path, settings, WORLD, output_directory=os.path.join(folder, "many"))[0]
    alone = sweep(path, settings, MPI.COMM_SELF, output_directory=os.path.join(folder, "one"))[0]
    assert [run["start"] for run in many["runs"]][1:] == ["warm", "warm"]
    for mine, theirs in zip(many["runs"], alone["runs"], strict=True):
        for name, value in theirs["quantities"].items():
            assert mine["quantities"][name] == pytest.approx(value, rel=1e-9, abs=1e-15), name


def test_a_hardness_cap_on_a_periodic_rough_surface_on_several_ranks_equals_one_ranks():
    """Issue 29: the constrained CG's box constraint (p <= H) on a generated periodic surface: the
    pressure, the plastic patches and their load as on one rank."""
    from contactpetsc.builders import periodic_rough
    from contactpetsc.scene import scene_from_dict

    data = periodic_rough(64, 200.0, seed=3, hardness=6000.0)
    data["solver"] = {"rtol": 1e-12}
    scene = scene_from_dict(data, comm=WORLD)
    distributed = solve(scene, comm=WORLD)
    alone = solve(scene_from_dict(data), comm=MPI.COMM_SELF)
    difference = np.abs(distributed.allgather("pressure") - alone.pressure).max()
    assert difference < 1e-10 * 6000.0, f"{WORLD.Get_size()} ranks: {difference:.2e}"
    ours, theirs = distributed.summary.plastic, alone.summary.plastic
    assert ours.plastic_patches == theirs.plastic_patches > 0
    assert ours.plastic_load == pytest.approx(theirs.plastic_load, rel=1e-12)


@pytest.mark.parametrize("periodic", [False, True])
def test_contact_clusters_on_several_ranks_are_one_ranks(periodic):
    """Issue 29: each rank labels its rows, the labels meeting across the ranks' boundaries (and
    the period's edges) joined: the clusters as on one rank."""
    from contactpetsc.clusters import clusters

    grid = Grid(37, 29, 1.0, 1.0)
    mask = np.random.default_rng(4).random(grid.shape) < 0.5
    layout = RowLayout.for_comm(grid, WORLD)
    distributed = clusters(mask[layout.rows], layout, WORLD, periodic)
    alone = clusters(mask, RowLayout(grid, 0, 1), MPI.COMM_SELF, periodic)
    assert distributed == alone
