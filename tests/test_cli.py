"""The command line end to end: run a scene, read its summary; info."""

import json
import os
import subprocess
import sys

import pytest
from mpi4py import MPI

from tests.helpers import LAUNCH, ROOT, mpiexec, small_scene_dict, to_toml


def run(args, ranks=None, timeout=300):
    command = [sys.executable, "-m", "contactpetsc", *args]
    if ranks:
        command = [*mpiexec(ranks), *command]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, **LAUNCH)


def test_info_reports_one_mpi_library():
    completed = run(["info", "--json"])
    assert completed.returncode == 0, completed.stderr
    report = json.loads(completed.stdout)
    assert len(report["mpi_libraries_loaded"]) == 1, report["mpi_libraries_loaded"]
    assert report["petsc"].startswith("3.")


@pytest.mark.parametrize("ranks", [None, 2])
def test_run_paper_hertz_scene(tmp_path, ranks):
    completed = run(
        ["run", os.path.join(ROOT, "configs", "hertz.toml"), "--output", str(tmp_path)], ranks=ranks
    )
    assert completed.returncode == 0, completed.stderr
    with open(tmp_path / "summary.json") as stream:
        summary = json.load(stream)
    assert summary["mpi_ranks"] == (ranks or 1)
    assert summary["reference"]["error_max_pressure"] < 5e-3
    # the scene is symmetric and dense: the quarter blanket's 100 unknowns, by the active set
    assert "step   1" in completed.stdout and "max pressure" in completed.stdout
    # the step lines count the quarter's patches and say so (issue 30, item 7): 100 of the 400 are
    # solved
    assert "step   1  contact       100 (quarter)" in completed.stdout, completed.stdout
    assert summary["method"] == "active-set"
    assert summary["symmetry"] == {"axes": ["x", "y"], "unknowns": 100, "patches": 400}
    # progress is printed once, by rank 0
    assert completed.stdout.count("max pressure") == 1
    # several ranks write the parallel VTK form: a .pvtu and one piece a rank
    vtk = (
        ["contact.vtu"]
        if ranks is None
        else ["contact.pvtu"] + [f"contact_{r}.vtu" for r in range(ranks)]
    )
    for name in ["contact.xdmf", "contact.h5"] + vtk:
        assert (tmp_path / name).exists(), name
    # the picture (issue 24, acceptance 5), and the command line says where it is
    with open(tmp_path / "contact.png", "rb") as stream:
        assert stream.read(8) == b"\x89PNG\r\n\x1a\n"
    assert f"wrote {tmp_path / 'contact.png'}" in completed.stdout


def test_petsc_options_reach_the_contact_ksp(tmp_path):
    scene = small_scene_dict(output=str(tmp_path))
    # ksp_converged_reason is read only when the KSP solves: still a known option
    scene["solver"]["petsc_options"] = {"ksp_type": "fgmres", "ksp_converged_reason": True}
    path = tmp_path / "scene.toml"
    path.write_text(to_toml(scene))
    completed = run(["run", str(path), "--quiet", "-cs_ksp_monitor", "-cs_ksp_view"])
    assert completed.returncode == 0, completed.stderr
    assert "Residual norm" in completed.stdout
    assert "type: fgmres" in completed.stdout
    assert "Linear cs_ solve converged" in completed.stdout
    # the command line wins over the scene
    completed = run(["run", str(path), "--quiet", "-cs_ksp_type", "bcgs", "-cs_ksp_view"])
    assert completed.returncode == 0, completed.stderr
    assert "type: bcgs" in completed.stdout


def test_quiet_prints_nothing_on_success(tmp_path):
    scene = small_scene_dict(output=str(tmp_path))
    path = tmp_path / "scene.toml"
    path.write_text(to_toml(scene))
    completed = run(["run", str(path), "--quiet"])
    assert completed.returncode == 0 and completed.stdout == ""


def test_edge_contact_is_reported(tmp_path):
    scene = small_scene_dict(output=str(tmp_path))
    scene["blanket"].update(size_x=4.0, size_y=4.0)  # smaller than the contact ellipse
    path = tmp_path / "scene.toml"
    path.write_text(to_toml(scene))
    completed = run(["run", str(path)])
    assert completed.returncode == 4
    assert "reaches the edge of the blanket" in completed.stderr
    # issue 30, item 2: the edges named, the field to change, the summary written with the error
    assert "at x = -2 mm (" in completed.stderr and "y = 2 mm (" in completed.stderr, (
        completed.stderr
    )
    assert "enlarge blanket.size_x and blanket.size_y (now 4 x 4 mm)" in completed.stderr, (
        completed.stderr
    )
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert "reaches the edge" in summary["error"] and summary["checks"]["load_error"]["passed"]
    scene["solver"]["on_edge_contact"] = "warn"
    path.write_text(to_toml(scene))
    completed = run(["run", str(path)])
    assert completed.returncode == 0
    assert "warning: the contact region reaches the edge" in completed.stdout
    # what was assumed, and no advice to set what is set
    assert "solved as a physical edge of the body" in completed.stdout, completed.stdout
    assert "or set solver.on_edge_contact" not in completed.stdout
    assert "enlarge blanket.size_x and blanket.size_y (now 4 x 4 mm)" in completed.stdout
    # printed once, by the command line: not also as a Python warning with a source path
    assert (
        completed.stdout.count("reaches the edge") == 1
        and "reaches the edge" not in completed.stderr
    )
    assert "RuntimeWarning" not in completed.stderr and "ContactWarning" not in completed.stderr


def test_an_edge_contact_error_names_only_the_field_that_can_change(tmp_path):
    """A roller's y-edges are its own ends: the edge error of a too narrow blanket names
    blanket.size_x alone (issue 30, item 2: it suggested blanket.size_y, which must be the roller's
    length)."""
    scene = small_scene_dict(output=str(tmp_path))
    scene["geometry"] = {"type": "cylinder", "radius": 50.8, "length": 10.16}
    scene["materials"]["body1"] = {"rigid": True}
    scene["blanket"].update(size_x=0.3, size_y=10.16)
    path = tmp_path / "scene.toml"
    path.write_text(to_toml(scene))
    completed = run(["run", str(path)])
    assert completed.returncode == 4, completed.stderr
    assert "enlarge blanket.size_x (now 0.3 x 10.16 mm)" in completed.stderr, completed.stderr
    assert "blanket.size_y" not in completed.stderr and "x = -0.15 mm" in completed.stderr


@pytest.mark.parametrize("ranks", [None, 2])
def test_run_subsurface_scene(tmp_path, ranks):
    """configs/hertz_subsurface.toml end to end: progress lines, the volume file, the summary block
    and its lines; the elliptic Hertz case's maximum shear below the centre (Thomas & Hoersch: about
    0.3 p0 at depth of the order of the smaller semi-axis)."""
    import meshio

    completed = run(
        ["run", os.path.join(ROOT, "configs", "hertz_subsurface.toml"), "--output", str(tmp_path)],
        ranks=ranks,
    )
    assert completed.returncode == 0, completed.stderr
    assert "subsurface: layer 48/48" in completed.stdout and "max von mises" in completed.stdout
    with open(tmp_path / "summary.json") as stream:
        summary = json.load(stream)
    block = summary["subsurface"]
    assert block["layers"] == 48 and block["body"] == 2 and len(block["depths"]) == 48
    assert sorted(block["maxima"]) == [
        "hydrostatic",
        "max_shear",
        "orthogonal_shear",
        "tresca",
        "von_mises",
    ]
    p0, b = summary["max_pressure"], summary["reference"]["semi_axis_x"]
    shear = block["maxima"]["max_shear"]
    assert 0.28 * p0 < shear["value"] < 0.33 * p0 and 0.5 * b < shear["location"][2] < 1.0 * b, (
        shear,
        p0,
        b,
    )
    # most compressive at the surface
    assert abs(block["maxima"]["hydrostatic"]["location"][2]) == 0.0
    mesh = meshio.read(tmp_path / "contact_subsurface.xdmf")
    assert len(mesh.points) == 48 * 128 * 128 and "von_mises" in mesh.point_data
    assert (
        abs(mesh.point_data["von_mises"].max() - block["maxima"]["von_mises"]["value"]) < 1e-9 * p0
    )


def test_a_dense_blanket_that_cannot_fit_is_refused_before_its_gap_is_made(tmp_path):
    """Issue 25, item 3: with operator = "dense" the plan's symmetry test made the whole blanket's
    gap on every rank before the memory check (a 20000^2 dense scene reached 10.4 GB before it was
    refused). Now the smallest dense matrix is checked first: refused with the estimate, the
    process's peak small."""
    data = small_scene_dict(output=str(tmp_path / "out"))
    data["blanket"].update(patches_x=20000, patches_y=20000)
    data["solver"] = {"operator": "dense"}
    path = tmp_path / "huge.toml"
    path.write_text(to_toml(data))
    # the peak of the command alone: a wrapper process whose only child it is
    measure = (
        "import resource, subprocess, sys; completed = subprocess.run(sys.argv[1:], "
        "capture_output=True, text=True); sys.stderr.write(completed.stderr); "
        "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); "
        "sys.exit(completed.returncode)"
    )
    completed = subprocess.run(
        [sys.executable, "-c", measure, sys.executable, "-m", "contactpetsc", "run", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
        **LAUNCH,
    )
    assert completed.returncode == 2, completed.stderr
    assert "scene field 'blanket'" in completed.stderr and "dense operator" in completed.stderr, (
        completed.stderr
    )
    peak_mb = int(completed.stdout.split()[-1]) / 1024
    assert peak_mb < 1000, f"{peak_mb:.0f} MB before the refusal"  # the 20000^2 gap alone is 3.2 GB


@pytest.mark.parametrize("ranks", [None, 2])
def test_a_blanket_that_cannot_fit_is_refused_before_allocating(tmp_path, ranks):
    """Issue 15's first item: 100000 x 100000 patches end with the estimate and what the node has
    (exit 2), on every rank, no traceback, nothing written."""
    data = small_scene_dict(output=str(tmp_path / "out"))
    data["blanket"].update(patches_x=100000, patches_y=100000)
    data["solver"] = {"operator": "fft"}
    path = tmp_path / "huge.toml"
    path.write_text(to_toml(data))
    completed = run(["run", str(path)], ranks=ranks, timeout=120)
    assert completed.returncode == 2, completed.stderr
    assert "scene field 'blanket'" in completed.stderr and "GiB" in completed.stderr
    assert "Traceback" not in completed.stderr and not (tmp_path / "out").exists()


@pytest.mark.parametrize("ranks", [None, 2])
@pytest.mark.parametrize(
    "config, extra, expected",
    [
        ("hertz_fine.toml", ["--frobnicate"], "unknown option --frobnicate"),
        ("hertz_fine.toml", ["-cs_ksp_typo", "gmres"], "solved by 'cg', which has none"),
        ("hertz.toml", ["-cs_ksp_typo", "gmres"], "unknown PETSc option -cs_ksp_typo"),
        # a value that PETSc refuses: its reason, not an internal error with PETSc's traceback
        ("hertz.toml", ["-cs_ksp_type", "nosuch"], "Unable to find requested KSP type nosuch"),
    ],
)
def test_unknown_command_line_options_are_errors_with_every_method(
    tmp_path, config, extra, expected, ranks
):
    """Issue 15: an unknown flag, or a contact-KSP option that nothing reads, is an error (exit 2)
    whatever the method, on one rank and two (one message), and nothing is written; before, the
    constrained CG only let PETSc warn at exit and returned 0. So is a KSP type that PETSc does not
    know (it was an internal error, exit 70, with PETSc's traceback)."""
    completed = run(
        ["run", os.path.join(ROOT, "configs", config), "--output", str(tmp_path / "out"), *extra],
        ranks=ranks,
    )
    assert completed.returncode == 2, completed.stderr
    assert expected in completed.stderr and "Traceback" not in completed.stderr
    assert completed.stderr.count("contactpetsc: error") == 1, completed.stderr
    assert not (tmp_path / "out" / "summary.json").exists()


@pytest.mark.parametrize("ranks, name", [(None, "SIGINT"), (None, "SIGTERM"), (2, "SIGINT")])
def test_an_interrupted_run_stops_every_rank_with_a_message(tmp_path, ranks, name):
    """Issue 15: Ctrl-C (SIGINT, which mpiexec forwards to every rank) or SIGTERM during a long
    solve ends the run with exit 130 and one message, no traceback, and writes nothing. A rank that
    the signal reaches inside a collective would wait there: the ranks agree within a deadline or
    the job is aborted."""
    import signal
    import time

    from contactpetsc.builders import hertz

    scene = tmp_path / "long.toml"
    scene.write_text(to_toml(hertz(512, solver={"method": "active-set", "operator": "fft"})))
    output = tmp_path / "out"
    command = [sys.executable, "-m", "contactpetsc", "run", str(scene), "--output", str(output)]
    if ranks:
        command = [*mpiexec(ranks), *command]
    open_mpi = bool(ranks) and "Open MPI" in MPI.Get_library_version()
    # in a session of its own, so that nothing of it outlives a failed test
    process = subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **LAUNCH,
        start_new_session=True,
    )
    try:
        for line in process.stdout:  # the solve has started: its first step is printed
            if "step" in line:
                break
        time.sleep(0.3)
        if open_mpi:
            # a terminal's Ctrl-C goes to the whole foreground group; Open MPI's mpiexec stops the
            # job by sending its ranks SIGTERM (then SIGKILL after a second) and returns 1
            os.killpg(process.pid, getattr(signal, name))
        else:
            process.send_signal(getattr(signal, name))
        _, stderr = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    # every rank exits 130; MPICH's mpiexec, itself signalled, returns 130 or 0 depending on when
    # its ranks end (not ours to decide), Open MPI's 1
    assert process.returncode in ((130,) if ranks is None else (1,) if open_mpi else (130, 0)), (
        stderr
    )
    assert stderr.count(f"contactpetsc: interrupted ({'SIGTERM' if open_mpi else name})") == 1, (
        stderr
    )
    assert "Traceback" not in stderr and "internal error" not in stderr, stderr
    assert not output.exists() or os.listdir(output) == []


def test_version_is_printed_without_starting_petsc():
    from contactpetsc import __version__

    completed = run(["--version"])
    assert (
        completed.returncode == 0 and completed.stdout.strip() == f"contactpetsc {__version__}"
    ), completed
