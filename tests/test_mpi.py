"""Run tests/mpi under mpiexec -n 2 and -n 4 (the same assertions as serially)."""

import os
import subprocess
import sys

import pytest

from tests.helpers import LAUNCH, ROOT, mpiexec


@pytest.mark.parametrize("ranks", [2, 4])
def test_mpi_suite(ranks):
    command = [
        *mpiexec(ranks),
        sys.executable,
        "-m",
        "pytest",
        "-q",
        "-x",
        "-p",
        "no:cacheprovider",
        os.path.join(ROOT, "tests", "mpi"),
    ]
    # a guard against a hang, not a speed bound: the four-rank suite on two cores under MPICH (the
    # source stack, ranks spinning in their collectives) passed 600 s once with another process
    # sharing the machine
    completed = subprocess.run(
        command, capture_output=True, text=True, timeout=1200, cwd=ROOT, **LAUNCH
    )
    output = completed.stdout + completed.stderr
    assert completed.returncode == 0, output[-5000:]
    assert output.count(" passed") >= ranks, output[-2000:]


@pytest.mark.parametrize("user_setting", [None, "3"])
def test_one_blas_thread_per_rank_unless_the_user_says(user_setting):
    env = {
        key: value
        for key, value in os.environ.items()
        if key
        not in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS")
    }
    if user_setting:
        env["OPENBLAS_NUM_THREADS"] = user_setting
    code = (
        "import os, contactpetsc; print(os.environ.get('OPENBLAS_NUM_THREADS'), "
        "os.environ.get('OMP_NUM_THREADS'))"
    )
    # each rank's values, printed by rank 0 (two ranks printing at once can interleave)
    gathered = (
        "import os, contactpetsc; from mpi4py import MPI; values = "
        "MPI.COMM_WORLD.gather(f\"{os.environ.get('OPENBLAS_NUM_THREADS')} "
        "{os.environ.get('OMP_NUM_THREADS')}\"); MPI.COMM_WORLD.Get_rank() == 0 and "
        "print('|'.join(values))"
    )
    completed = subprocess.run(
        [*mpiexec(2), sys.executable, "-c", gathered],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
        env=env,
    )
    assert completed.returncode == 0, completed.stderr[-2000:]
    expected = "3 None" if user_setting else "1 1"
    assert completed.stdout.strip() == f"{expected}|{expected}", completed.stdout
    # one process alone keeps the BLAS's own choice
    alone = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT, env=env
    )
    assert alone.stdout.strip() == ("3 None" if user_setting else "None None"), alone.stdout
