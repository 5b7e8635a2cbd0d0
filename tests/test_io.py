"""Write-then-read round trips of the XDMF/HDF5, VTK and JSON outputs."""

import json
import os

import meshio
import numpy as np
import pytest
from mpi4py import MPI
from numpy.testing import assert_allclose, assert_array_equal

from contactpetsc.io import write_result
from contactpetsc.solver import solve
from tests.helpers import hertz_scene

REQUIRED_SUMMARY_KEYS = [
    "max_pressure",
    "approach",
    "total_load",
    "contact_area",
    "semi_axis_x",
    "semi_axis_y",
    "active_set_iterations",
    "ksp_iterations",
    "wall_time",
    "contactpetsc_version",
    "petsc_version",
]


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    directory = tmp_path_factory.mktemp("out")
    scene = hertz_scene(n=12, ny=9, size=10.16, size_y=12.0, output=str(directory))
    monitored = []
    result = solve(
        scene, comm=MPI.COMM_SELF, monitor=lambda record: monitored.append(record.as_dict())
    )
    result.monitored = monitored  # what the monitor saw, while the solve ran
    paths = write_result(result)
    return result, directory, paths


def cell_field(mesh, name):
    return np.concatenate([np.asarray(block) for block in mesh.cell_data[name]]).ravel()


def expected_fields(result):
    return {name: np.asarray(values, dtype=float).ravel() for name, values in result.fields.items()}


def test_files_written(written):
    result, directory, paths = written
    names = sorted(os.path.basename(p) for p in paths)
    # the picture by default where matplotlib is installed (the tests' environments have it)
    assert names == [
        "contact.h5",
        "contact.png",
        "contact.vtu",
        "contact.xdmf",
        "contact_boundary.csv",
        "summary.json",
    ]


def test_boundary_points_read_back(written):
    result, directory, _ = written
    points = np.loadtxt(os.path.join(directory, "contact_boundary.csv"), delimiter=",", skiprows=1)
    assert points.shape == result.boundary_points.shape and points.shape[0] > 0
    assert_allclose(points, result.boundary_points, rtol=1e-9)
    with open(os.path.join(directory, "contact_boundary.csv")) as stream:
        assert stream.readline().strip() == "x_mm,y_mm"


@pytest.mark.parametrize("filename", ["contact.xdmf", "contact.vtu"])
def test_meshio_reads_fields_back(written, filename):
    result, directory, _ = written
    mesh = meshio.read(os.path.join(directory, filename))
    grid = result.grid
    assert len(mesh.points) == (grid.nx + 1) * (grid.ny + 1)
    assert sum(len(block.data) for block in mesh.cells) == grid.nx * grid.ny
    for name, values in expected_fields(result).items():
        assert_allclose(cell_field(mesh, name), values, rtol=0, atol=0, err_msg=name)
    # the first cell is patch (0, 0): its corners are the blanket's lower-left patch
    corners = mesh.points[mesh.cells[0].data[0]]
    assert_allclose(corners[:, 0].min(), grid.x_edges[0])
    assert_allclose(corners[:, 1].max(), grid.y_edges[1])


def _vtk_cell_arrays(output):
    cell_data = output.GetCellData()
    from vtk.util.numpy_support import vtk_to_numpy

    return {
        cell_data.GetArrayName(i): vtk_to_numpy(cell_data.GetArray(i)).ravel()
        for i in range(cell_data.GetNumberOfArrays())
    }


def test_vtk_xdmf_reader_reads_fields_back(written):
    vtk = pytest.importorskip("vtk")
    result, directory, _ = written
    reader = vtk.vtkXdmf3Reader() if hasattr(vtk, "vtkXdmf3Reader") else vtk.vtkXdmfReader()
    reader.SetFileName(os.path.join(directory, "contact.xdmf"))
    reader.Update()
    output = reader.GetOutputDataObject(0)
    if output.IsA("vtkMultiBlockDataSet"):
        output = output.GetBlock(0)
    assert output.GetNumberOfCells() == result.grid.size
    arrays = _vtk_cell_arrays(output)
    for name, values in expected_fields(result).items():
        assert_allclose(arrays[name], values, rtol=0, atol=0, err_msg=name)


def test_vtk_xml_reader_reads_fields_back(written):
    vtk = pytest.importorskip("vtk")
    result, directory, _ = written
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(os.path.join(directory, "contact.vtu"))
    reader.Update()
    arrays = _vtk_cell_arrays(reader.GetOutput())
    for name, values in expected_fields(result).items():
        assert_allclose(arrays[name], values, rtol=0, atol=0, err_msg=name)


def test_summary_json_has_the_documented_keys(written):
    result, directory, _ = written
    with open(os.path.join(directory, "summary.json")) as stream:
        summary = json.load(stream)
    for key in REQUIRED_SUMMARY_KEYS:
        assert key in summary, key
    assert summary["max_pressure"] == result.summary.normal.max_pressure
    assert summary["units"]["fields"]["pressure"] == "MPa" and summary["units"]["length"] == "mm"
    # the history read back is what the monitor saw during the solve, and it ends converged
    assert summary["history"] == result.monitored
    assert summary["active_set_iterations"] == len(result.monitored) >= 2
    assert summary["history"][-1]["converged"] and summary["history"][-1]["left"] == 0
    assert summary["history"][-1]["approach"] == summary["approach"]
    ksp = sum(step["ksp_iterations"] for step in result.monitored)
    assert summary["ksp_iterations"] == ksp > 0
    # independently of the records, from the operator's own counter: GMRES applies the operator once
    # per KSP iteration and at most once for its initial residual, each step once more for the
    # displacement
    steps = len(result.monitored)
    assert ksp + steps <= summary["matvecs"] <= ksp + 2 * steps, (summary["matvecs"], ksp, steps)


def test_only_requested_outputs_are_written(tmp_path):
    from dataclasses import replace

    scene = hertz_scene(n=8, output=str(tmp_path))
    result = solve(scene, comm=MPI.COMM_SELF)
    settings = replace(scene.output, formats=("vtk",), fields=("pressure",))
    paths = write_result(result, settings)
    assert [os.path.basename(p) for p in paths] == ["contact.vtu"]
    mesh = meshio.read(paths[0])
    assert list(mesh.cell_data) == ["pressure"]
    assert_array_equal(sorted(os.listdir(tmp_path)), ["contact.vtu"])


def test_traction_vectors_round_trip(tmp_path):
    from contactpetsc.scene import scene_from_text
    from tests.helpers import small_scene_dict, to_toml

    scene = small_scene_dict(output=str(tmp_path))
    scene["materials"]["body1"] = {"rigid": True}
    scene["friction"] = {
        "coefficient": 0.5,
        "sliding_direction": 30.0,
        "compare_frictionless": False,
    }
    result = solve(scene_from_text(to_toml(scene)), comm=MPI.COMM_SELF)
    write_result(result)
    expected = result.fields["traction"].reshape(-1, 3)
    assert_allclose(
        expected[:, 1], np.tan(np.radians(30.0)) * expected[:, 0], rtol=1e-12, atol=1e-12
    )
    for name in ("contact.xdmf", "contact.vtu"):
        mesh = meshio.read(os.path.join(tmp_path, name))
        traction = np.concatenate(mesh.cell_data["traction"])
        assert traction.shape == (result.grid.size, 3), name
        assert_allclose(traction, expected, rtol=0, atol=0, err_msg=name)
    with open(os.path.join(tmp_path, "summary.json")) as stream:
        friction = json.load(stream)["friction"]
    assert_allclose(friction["tangential_force_magnitude"], 0.5 * 88960.0, rtol=1e-8)


def test_files_streamed_in_many_small_blocks_read_back_exactly(tmp_path, monkeypatch):
    """The writers make their data a few rows at a time and VTK compresses it in fixed-size blocks:
    with blocks far smaller than the fields (several per row, a partial last one), meshio and VTK's
    readers still read back every point, cell and value (a vector field too)."""
    from contactpetsc.io import mesh
    from contactpetsc.io import vtk as vtk_writer
    from contactpetsc.io.mesh import blanket_points, blanket_quads
    from contactpetsc.scene import scene_from_text
    from tests.helpers import small_scene_dict, to_toml

    scene = small_scene_dict(output=str(tmp_path))
    scene["materials"]["body1"] = {"rigid": True}
    scene["friction"] = {
        "coefficient": 0.4,
        "sliding_direction": 20.0,
        "compare_frictionless": False,
    }
    result = solve(scene_from_text(to_toml(scene)), comm=MPI.COMM_SELF)
    monkeypatch.setattr(mesh, "BLOCK_BYTES", 100)  # about one row of points, a few of cells
    monkeypatch.setattr(vtk_writer, "ZLIB_BLOCK", 333)  # not a multiple of any item size
    write_result(result)
    grid = result.grid
    expected = {
        name: np.asarray(values, dtype=float).reshape(grid.size, -1).squeeze()
        for name, values in result.fields.items()
    }
    assert "traction" in expected and grid.nx > 4
    for name in ("contact.xdmf", "contact.vtu"):
        read = meshio.read(os.path.join(tmp_path, name))
        assert_array_equal(read.points, blanket_points(grid), err_msg=name)
        assert_array_equal(
            np.concatenate([block.data for block in read.cells]), blanket_quads(grid), err_msg=name
        )
        for field, values in expected.items():
            assert_array_equal(
                np.concatenate(read.cell_data[field]).squeeze(), values, err_msg=f"{name}: {field}"
            )
    vtk = pytest.importorskip("vtk")
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(os.path.join(tmp_path, "contact.vtu"))
    reader.Update()
    assert reader.GetOutput().GetNumberOfCells() == grid.size
    arrays = _vtk_cell_arrays(reader.GetOutput())
    for field, values in expected.items():
        assert_array_equal(arrays[field], values.ravel(), err_msg=field)


@pytest.mark.parametrize(
    "failure", [OSError("disk full"), KeyboardInterrupt()], ids=["error", "interrupt"]
)
def test_a_failed_or_interrupted_write_leaves_the_earlier_result(tmp_path, monkeypatch, failure):
    """Issue 15: the files go to a staging folder and are moved into place only when all are
    complete; a write that fails (or is interrupted) after some files removes its staging folder,
    leaves no partial file, and the folder keeps the earlier run's files byte for byte."""
    from dataclasses import replace

    import contactpetsc.io as io

    scene = hertz_scene(n=8, output=str(tmp_path))
    result = solve(scene, comm=MPI.COMM_SELF)
    settings = replace(scene.output, formats=("xdmf", "vtk", "summary"))
    write_result(result, settings)
    before = {name: (tmp_path / name).read_bytes() for name in os.listdir(tmp_path)}
    assert sorted(before) == ["contact.h5", "contact.vtu", "contact.xdmf", "summary.json"]

    def broken(directory, *args, **kwargs):
        with open(os.path.join(directory, "contact.vtu"), "w") as stream:
            stream.write("<VTKFile half written")
        raise failure

    monkeypatch.setitem(io.FIELD_WRITERS, "vtk", broken)
    other = replace(
        result,
        summary=replace(result.summary, normal=replace(result.summary.normal, title="second run")),
    )
    with pytest.raises(type(failure)):
        write_result(other, settings)
    assert {name: (tmp_path / name).read_bytes() for name in os.listdir(tmp_path)} == before


def test_the_picture_shows_the_pressure_the_centre_lines_and_the_section(tmp_path):
    """Issue 24, item 7: contact.png (matplotlib, on by default where it is installed) with the
    pressure map sampled from the solved field, the centre lines and, with stresses under the
    surface, a third panel."""
    from dataclasses import replace

    from contactpetsc.io import picture

    scene = hertz_scene(n=12, ny=9, size=10.16, size_y=12.0, output=str(tmp_path))
    assert "png" in scene.output.formats  # the default
    result = solve(scene, comm=MPI.COMM_SELF)
    x, y, sampled = picture._sampled_map(result)
    assert_array_equal(sampled, result.pressure)  # below MAP_CELLS a side: every patch
    (line_x, along_x, at_y), (line_y, along_y, at_x) = picture._centre_lines(result)
    i, j = int(np.argmin(np.abs(result.grid.x))), int(np.argmin(np.abs(result.grid.y)))
    assert_array_equal(along_x, result.pressure[:, j])
    assert_array_equal(along_y, result.pressure[i, :])
    assert (at_x, at_y) == (result.grid.x[i], result.grid.y[j])
    assert picture._section(result) is None  # no [subsurface] table
    paths = write_result(result, replace(scene.output, formats=("png",)))
    assert paths == [str(tmp_path / "contact.png")]
    with open(paths[0], "rb") as stream:
        assert stream.read(8) == b"\x89PNG\r\n\x1a\n"


def test_a_large_blanket_is_pictured_every_stride_th_patch(monkeypatch):
    from contactpetsc.io import picture

    monkeypatch.setattr(picture, "MAP_CELLS", 5)
    result = solve(hertz_scene(n=12, ny=9, size=10.16, size_y=12.0), comm=MPI.COMM_SELF)
    x, y, sampled = picture._sampled_map(result)
    assert_array_equal(sampled, result.pressure[::3, ::2])
    assert_array_equal(x, result.grid.x[::3])
    assert_array_equal(y, result.grid.y[::2])


def test_png_without_matplotlib_is_a_scene_error_naming_the_field(monkeypatch):
    from contactpetsc import scene as scene_module
    from contactpetsc.errors import SceneError
    from tests.helpers import small_scene_dict

    monkeypatch.setattr(scene_module, "HAS_MATPLOTLIB", False)
    data = small_scene_dict()
    data["output"] = {"formats": ["summary", "png"]}
    with pytest.raises(SceneError, match=r"output\.formats.*'png' needs matplotlib"):
        scene_module.scene_from_dict(data)


def test_files_carry_their_units_and_the_summary_what_was_solved(written):
    """Issue 30, item 5: a units attribute on every HDF5 dataset; summary.json echoes the resolved
    scene (its defaults filled in) and the elastic constants, checked against the materials' own
    formulas."""
    import h5py

    from contactpetsc.materials import Material

    result, directory, _ = written
    with h5py.File(os.path.join(directory, "contact.h5"), "r") as h5:
        assert h5["mesh/points"].attrs["units"] == "mm"
        assert (
            h5["fields/pressure"].attrs["units"] == "MPa"
            and h5["fields/gap"].attrs["units"] == "mm"
        )
        assert h5["fields/contact"].attrs["units"] == "1"
    with open(os.path.join(directory, "summary.json")) as stream:
        summary = json.load(stream)
    scene = summary["scene"]
    assert scene["normal_force"] == result.scene.normal_force and scene["grid"]["nx"] == 12
    # a default, filled in
    assert scene["solver"]["gmres_restart"] == result.scene.solver.gmres_restart
    # built in memory
    assert scene["geometry"]["kind"] == "QuadraticGap" and scene["source"] is None
    constants = summary["constants"]
    body1, body2 = (
        Material(**{key: float(value) for key, value in scene[name].items()})
        for name in ("body1", "body2")
    )
    e_star = 1.0 / (
        (1 - body1.poisson_ratio**2) / body1.young_modulus
        + (1 - body2.poisson_ratio**2) / body2.young_modulus
    )
    assert constants["contact_modulus"] == pytest.approx(e_star, rel=1e-12)
    assert constants["k1"] == pytest.approx(1.0 / (np.pi * e_star), rel=1e-12)
    assert constants["k2"] == 0.0  # no friction
    g1, g2 = body1.shear_modulus, body2.shear_modulus
    assert constants["combined_shear_modulus"] == pytest.approx(
        2.0 / (1.0 / g1 + 1.0 / g2), rel=1e-12
    )


def test_the_combined_constants_of_contacts_guide_case():
    """CONTACT's user guide, the Cattaneo case: identical bodies of G = 200 N/mm^2 (E = 2 G (1 +
    nu)), nu 0.42; and an elastic sphere on a rigid plane: G = 2 G1, nu = nu1 (Kalker's
    definitions)."""
    from contactpetsc.materials import Material, combined_poisson_ratio, combined_shear_modulus

    steel = Material(2 * 200.0 * 1.42, 0.42)
    assert combined_shear_modulus(steel, steel) == pytest.approx(200.0, rel=1e-14)
    assert combined_poisson_ratio(steel, steel) == pytest.approx(0.42, rel=1e-14)
    rubber = Material(2 * 0.5 * 1.0, 0.0)
    assert combined_shear_modulus(rubber, Material.rigid()) == pytest.approx(1.0, rel=1e-14)
    assert combined_poisson_ratio(rubber, Material.rigid()) == 0.0


def test_the_vtu_file_carries_the_units_as_field_data(written):
    """Issue 30, item 5: the VTU's field data name each field's unit (ASCII codes: meshio and VTK
    read them)."""
    _, directory, _ = written
    mesh = meshio.read(os.path.join(directory, "contact.vtu"))
    units = {
        name[len("units_") :]: bytes(values.astype(np.uint8)).decode()
        for name, values in mesh.field_data.items()
    }
    assert units["points"] == "mm" and units["pressure"] == "MPa" and units["gap"] == "mm"
    assert units["contact"] == "1"


def test_a_load_historys_states_are_the_summarys_history(tmp_path):
    """summary.json's ``history`` of a scene with [[history]] lists its states (each its normal
    force, dissipated energy and tangential block, as the summary's), and ``solver_history``
    keeps the last normal solve's iteration records; without one both are the records."""
    from contactpetsc.builders import build, hertz

    data = hertz(24, size=0.4, radius_x=10.0, radius_y=10.0, force=100.0)
    data["friction"] = {"coefficient": 0.5, "regime": "shift"}
    data["output"] = {"formats": ["summary"], "directory": str(tmp_path)}
    del data["load"]
    data["history"] = [
        {"normal_force": 100.0, "tangential_force": [force, 0.0]} for force in (10.0, 20.0, 5.0)
    ]
    result = solve(build(data), comm=MPI.COMM_SELF)
    write_result(result)
    with open(tmp_path / "summary.json") as stream:
        summary = json.load(stream)
    states = summary["history"]
    assert [state["tangential"]["force"][0] for state in states] == pytest.approx([10, 20, 5])
    assert states == [state.as_dict() for state in result.summary.history]
    assert states[2]["dissipated_energy"] > 0.0
    assert summary["solver_history"] == [step.as_dict() for step in result.steps]
    assert summary["solver_history"][-1]["converged"]


def test_a_load_history_is_an_xdmf_time_series_and_a_hysteresis_picture(tmp_path):
    """With [[history]] and XDMF output: ``contact_history.xdmf`` is a temporal collection of one
    grid a state at times 1..N, each in its own ``contact_history_<k>.h5`` whose traction sums to
    that state's force (the summary's, summed on another route: the state's outcome); ParaView's
    reader (VTK's, where installed) sees the N time steps. ``contact_hysteresis.png`` is drawn."""
    import re
    import xml.etree.ElementTree as ElementTree

    import h5py

    from contactpetsc.builders import build, hertz

    data = hertz(24, size=0.4, radius_x=10.0, radius_y=10.0, force=100.0)
    data["friction"] = {"coefficient": 0.5, "regime": "shift"}
    data["output"] = {"directory": str(tmp_path), "formats": ["xdmf", "summary", "png"]}
    del data["load"]
    forces = (10.0, 20.0, -5.0)
    data["history"] = [{"normal_force": 100.0, "tangential_force": [f, 0.0]} for f in forces]
    result = solve(build(data), comm=MPI.COMM_SELF)
    write_result(result)
    series = ElementTree.parse(tmp_path / "contact_history.xdmf").getroot()
    collection = series.find("Domain/Grid")
    assert collection.get("CollectionType") == "Temporal"
    grids = collection.findall("Grid")
    assert [float(grid.find("Time").get("Value")) for grid in grids] == [1.0, 2.0, 3.0]
    area = result.grid.patch_area
    for k, (grid, force) in enumerate(zip(grids, forces, strict=True), start=1):
        item = grid.find("Attribute[@Name='traction_x']/DataItem").text.strip()
        h5_name, path = re.match(r"(.+):(.+)", item).groups()
        assert h5_name == f"contact_history_{k:03d}.h5"
        with h5py.File(tmp_path / h5_name, "r") as h5:
            assert float(np.sum(h5[path][()])) * area == pytest.approx(force, rel=1e-10)
            stick = h5["fields/stick"][()]
            assert np.nanmax(stick) == 1.0 and np.nanmin(stick) == 0.0
    assert (tmp_path / "contact_hysteresis.png").stat().st_size > 0
    vtk = pytest.importorskip("vtk")
    reader = vtk.vtkXdmf3Reader() if hasattr(vtk, "vtkXdmf3Reader") else vtk.vtkXdmfReader()
    reader.SetFileName(str(tmp_path / "contact_history.xdmf"))
    reader.UpdateInformation()
    steps = reader.GetOutputInformation(0).Get(vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    assert tuple(steps) == (1.0, 2.0, 3.0)
