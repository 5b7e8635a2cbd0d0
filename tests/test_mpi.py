"""Run tests/mpi under mpiexec -n 2 and -n 4 (the same assertions as serially)."""
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.mark.parametrize("ranks", [2, 4])
def test_mpi_suite(ranks):
    command = ["mpiexec", "-n", str(ranks), sys.executable, "-m", "pytest", "-q", "-x",
               "-p", "no:cacheprovider", os.path.join(ROOT, "tests", "mpi")]
    completed = subprocess.run(command, capture_output=True, text=True, timeout=600, cwd=ROOT)
    output = completed.stdout + completed.stderr
    assert completed.returncode == 0, output[-5000:]
    assert output.count(" passed") >= ranks, output[-2000:]
