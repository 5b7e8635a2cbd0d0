"""The environment check (contactpetsc info): one MPI for every component, which stack, Open MPI as
root."""

import subprocess

import pytest

from contactpetsc import envcheck
from contactpetsc.errors import EnvironmentCheckError

OPEN_MPI_LDD = """\tlinux-vdso.so.1 (0x00007ffd)
\tlibpetsc_real.so.3.18 => /opt/fake/lib/libpetsc_real.so.3.18 (0x00007f)
\tlibmpi.so.40 => /opt/fake/lib/libmpi.so.40 (0x00007f)
\tlibmpi_cxx.so.40 => /opt/fake/lib/libmpi_cxx.so.40 (0x00007f)
\tlibmpi_mpifh.so.40 => /opt/fake/lib/libmpi_mpifh.so.40 (0x00007f)
\tlibopen-pal.so.40 => /opt/fake/lib/libopen-pal.so.40 (0x00007f)
"""
MPICH_LDD = "\tlibmpich.so.12 => /opt/fake/lib/libmpich.so.12 (0x00007f)\n"


def fake_ldd(stdout, returncode=0):
    def run(command, **kwargs):
        assert command[0] == "ldd"
        return subprocess.CompletedProcess(command, returncode, stdout, "")

    return run


def test_open_mpi_bindings_are_not_a_second_mpi(tmp_path):
    maps = tmp_path / "maps"
    maps.write_text(
        "".join(
            f"7f-7f r-xp 0 08:01 1 /usr/lib/x86_64-linux-gnu/{name}\n"
            for name in (
                "libmpi.so.40.30.4",
                "libmpi_cxx.so.40.30.1",
                "libmpi_mpifh.so.40.30.0",
                "libopen-pal.so.40",
            )
        )
    )
    assert envcheck.loaded_mpi_libraries(str(maps)) == [
        "/usr/lib/x86_64-linux-gnu/libmpi.so.40.30.4"
    ]
    maps.write_text(maps.read_text() + "7f-7f r-xp 0 08:01 1 /opt/mpich/lib/libmpich.so.12\n")
    assert len(envcheck.loaded_mpi_libraries(str(maps))) == 2


def test_linked_mpi_is_read_from_ldd():
    assert envcheck.linked_mpi_libraries("x.so", fake_ldd(OPEN_MPI_LDD)) == [
        "/opt/fake/lib/libmpi.so.40"
    ]
    assert (
        envcheck.linked_mpi_libraries("x.so", fake_ldd("\tlibc.so.6 => /lib/libc.so.6 (0x7f)\n"))
        == []
    )
    assert envcheck.linked_mpi_libraries("x.so", fake_ldd("", returncode=1)) is None

    def missing(command, **kwargs):
        raise FileNotFoundError("ldd")

    assert envcheck.linked_mpi_libraries("x.so", missing) is None


def test_components_on_two_mpis_fail_the_check_naming_each(monkeypatch):
    """What the extension modules link, read from ldd (faked: mpi4py's resolves MPICH, PETSc's Open
    MPI), fails the check naming each component and its library; the same stack on one MPI passes.
    Issue 25, item 6: the report goes through component_mpi and linked_check (it was a report the
    test wrote and read back)."""
    mpich = "\tlibmpich.so.12 => /opt/mpich/lib/libmpich.so.12 (0x7f)\n"
    open_mpi = "\tlibmpi.so.40 => /opt/openmpi/lib/libmpi.so.40 (0x7f)\n"

    def ldd(petsc_links):
        def run(command, **kwargs):
            assert command[0] == "ldd"
            linked = (
                petsc_links if "petsc4py" in command[1] else mpich if "mpi4py" in command[1] else ""
            )
            return subprocess.CompletedProcess(command, 0, linked, "")

        return run

    real = envcheck.component_mpi
    monkeypatch.setattr(envcheck, "component_mpi", lambda run=None: real(ldd(open_mpi)))
    with pytest.raises(EnvironmentCheckError) as error:
        envcheck.check_environment()
    message = str(error.value)
    assert "mpi4py -> /opt/mpich/lib/libmpich.so.12" in message
    assert "petsc -> /opt/openmpi/lib/libmpi.so.40" in message
    monkeypatch.setattr(envcheck, "component_mpi", lambda run=None: real(ldd(mpich)))
    report = envcheck.check_environment()  # one MPI for both: no error
    assert report["mpi_of_petsc"] == report["mpi_of_mpi4py"] == "/opt/mpich/lib/libmpich.so.12"


def test_this_environment_links_one_mpi_and_names_its_stack():
    report = envcheck.check_environment()
    assert len(envcheck.distinct_mpis(report)) == 1, report
    assert report["mpi_of_mpi4py"] == report["mpi_of_petsc"], report
    assert report["stack"], report


def test_open_mpi_as_root_says_whether_it_may_run():
    version = "Open MPI v4.1.4, package: Debian OpenMPI"
    allowed = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"}
    assert "are set" in envcheck.root_note(version, allowed, uid=0)
    note = envcheck.root_note(version, {"OMPI_ALLOW_RUN_AS_ROOT": "1"}, uid=0)
    assert "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM" in note and "refuses root" in note
    assert envcheck.root_note(version, {}, uid=1000) is None
    assert envcheck.root_note("MPICH Version: 4.0.2", {}, uid=0) is None


def test_jobs_start_with_pythons_environment(monkeypatch):
    monkeypatch.setenv("CONTACTPETSC_PROBE", "1")
    environment = envcheck.launch_environment()
    assert environment["CONTACTPETSC_PROBE"] == "1"
    environment["CONTACTPETSC_PROBE"] = "2"  # a copy
    assert envcheck.launch_environment()["CONTACTPETSC_PROBE"] == "1"


def test_a_stack_that_does_not_load_is_one_clear_message(tmp_path):
    """A petsc4py that fails to import (another numpy's ABI, say) is exit 5 with one line, no
    traceback."""
    import os
    import sys

    package = tmp_path / "petsc4py"
    package.mkdir()
    (package / "__init__.py").write_text(
        "raise ValueError('numpy.dtype size changed, may indicate binary incompatibility')\n"
    )
    environment = dict(os.environ, PYTHONPATH=str(tmp_path))
    completed = subprocess.run(
        [sys.executable, "-m", "contactpetsc", "info"],
        capture_output=True,
        text=True,
        timeout=120,
        env=environment,
    )
    assert completed.returncode == 5, completed.stderr
    assert "Traceback" not in completed.stderr, completed.stderr
    assert completed.stderr.count("contactpetsc: the PETSc stack does not load") == 1, (
        completed.stderr
    )
    assert "numpy.dtype size changed" in completed.stderr and "scripts/with-env" in completed.stderr


def test_info_refuses_two_mpis_before_loading_either(monkeypatch, capsys):
    """Two MPIs in one process may crash PETSc's initialisation: info reads the links first and
    stops."""
    from contactpetsc import cli

    mixed = {
        "mpi_of_mpi4py": "/opt/mpich/lib/libmpich.so.12",
        "mpi_of_petsc": "/usr/lib/libmpi.so.40",
        "mpi_of_h5py": "none (serial HDF5)",
        "mpi_of_mpi4py_fft": "through mpi4py",
    }
    monkeypatch.setattr(envcheck, "component_mpi", lambda: dict(mixed))

    def loaded(*args):
        raise AssertionError("petsc4py.init must not be reached")

    monkeypatch.setattr("petsc4py.init", loaded)
    assert cli.main(["info"]) == 5
    captured = capsys.readouterr()
    assert "mpi4py -> /opt/mpich/lib/libmpich.so.12" in captured.err
    assert "petsc -> /usr/lib/libmpi.so.40" in captured.err
    assert "mpi_of_petsc" in captured.out
