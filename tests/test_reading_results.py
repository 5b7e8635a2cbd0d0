"""docs/reading-results.md's snippets run as written on the files of a two-rank run (issue 30, item
9)."""

import os
import re
import subprocess
import sys

import pytest

from tests.helpers import LAUNCH, ROOT, mpiexec, to_toml


def snippets():
    with open(os.path.join(ROOT, "docs", "reading-results.md")) as stream:
        return re.findall(r"```python\n(.*?)```", stream.read(), re.S)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    from contactpetsc.builders import hertz

    root = tmp_path_factory.mktemp("reading")
    data = hertz(24, solver={"operator": "fft"}, output={"directory": str(root / "out")})
    data["subsurface"] = {"depth": 2.0, "layers": 3}
    (root / "scene.toml").write_text(to_toml(data))
    completed = subprocess.run(
        [
            *mpiexec(2),
            sys.executable,
            "-m",
            "contactpetsc",
            "run",
            str(root / "scene.toml"),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        **LAUNCH,
    )
    assert completed.returncode == 0, completed.stderr
    return str(root / "out")


def test_the_document_has_its_snippets():
    assert len(snippets()) >= 5


@pytest.mark.parametrize("index", range(5))
def test_each_snippet_runs_on_a_two_rank_run(folder, index):
    code = snippets()[index]
    if "import vtk" in code:
        pytest.importorskip("vtk")
    exec(code, {"folder": folder})  # each on its own: it imports what it uses


def test_meshio_cannot_read_the_parallel_vtk_form_as_the_document_says(folder):
    meshio = pytest.importorskip("meshio")
    with pytest.raises(Exception, match="Could not deduce file format"):
        meshio.read(os.path.join(folder, "contact.pvtu"))
