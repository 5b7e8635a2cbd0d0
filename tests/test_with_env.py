"""scripts/with-env's choices that need no build: a bad stack name, an environment of the other
stack."""

import os
import subprocess

from tests.helpers import ROOT

SCRIPT = os.path.join(ROOT, "scripts", "with-env")


def with_env(tmp_path, **settings):
    environment = dict(os.environ, **settings)
    return subprocess.run(
        ["bash", SCRIPT, "true"],
        capture_output=True,
        text=True,
        timeout=60,
        env=environment,
        cwd=tmp_path,
    )


def test_an_unknown_stack_is_refused_naming_the_choices(tmp_path):
    completed = with_env(tmp_path, CONTACTPETSC_STACK="conda")
    assert completed.returncode == 2, completed.stderr
    assert "CONTACTPETSC_STACK must be packaged, source or auto, not 'conda'" in completed.stderr


def test_an_environment_of_the_other_stack_is_refused_before_building(tmp_path):
    """Never install one stack's packages into the other's virtualenv (two MPIs, two numpys)."""
    env_dir = tmp_path / "env"
    env_dir.mkdir()
    (env_dir / "contactpetsc-stack").write_text("packaged: python3-petsc4py 3.18.5-1\n")
    completed = with_env(tmp_path, CONTACTPETSC_STACK="source", CONTACTPETSC_ENV=str(env_dir))
    assert completed.returncode == 2, completed.stderr
    assert "holds the packaged stack, not the source one" in completed.stderr
    assert sorted(os.listdir(env_dir)) == ["contactpetsc-stack"]  # nothing built or written


def test_an_mpi_compiler_that_cannot_compile_is_refused_before_building(tmp_path):
    """Installing openmpi-bin (the packaged stack) leaves Open MPI's mpicc without mpi.h: the source
    stack's build used to start with it and fail minutes later inside mpi4py's build (issue 30, item
    8)."""
    wrapper = tmp_path / "mpicc"
    wrapper.write_text(
        "#!/bin/sh\necho 'probe.c:1:10: fatal error: mpi.h: No such file or directory' >&2\nexit "
        "1\n"
    )
    wrapper.chmod(0o755)
    env_dir = tmp_path / "env"
    completed = with_env(
        tmp_path, CONTACTPETSC_STACK="source", CONTACTPETSC_ENV=str(env_dir), MPICC=str(wrapper)
    )
    assert completed.returncode == 1, completed.stderr
    assert f"{wrapper} cannot compile an MPI program" in completed.stderr
    assert "mpi.h: No such file or directory" in completed.stderr
    assert "libopenmpi-dev" in completed.stderr and "set MPICC" in completed.stderr
    assert not env_dir.exists()  # refused before anything was built
