"""The README's example scene runs and gives Hertz; every key it uses is in its scene table; it
stays short.

Issue 30, acceptance 2 (the example, read out of the README) and issue 24, item 8 (at most 250
lines).
"""

import os
import re
import tomllib

from mpi4py import MPI

from contactpetsc.scene import scene_from_text
from contactpetsc.solver import solve
from tests.helpers import ROOT


def readme():
    with open(os.path.join(ROOT, "README.md")) as stream:
        return stream.read()


def example_scene(text):
    section = text[text.index("## An example scene") :]
    return re.search(r"```toml\n(.*?)```", section, re.S).group(1)


def scene_table(text):
    return text[text.index("## Scene files (TOML)") : text.index("Scenes in `configs/`")]


def dotted_keys(table, prefix=""):
    for key, value in table.items():
        if isinstance(value, dict):
            yield from dotted_keys(value, f"{prefix}{key}.")
        else:
            yield f"{prefix}{key}"


def test_the_example_scene_runs_and_gives_hertz(tmp_path):
    text = example_scene(readme())
    scene = scene_from_text(text, output_directory=str(tmp_path))
    result = solve(scene, comm=MPI.COMM_SELF)
    reference = result.summary.reference
    assert reference is not None and reference.solution == "hertz"
    assert reference.error_max_pressure < 5e-3, reference
    assert reference.error_approach < 5e-3, reference
    assert result.summary.checks.resolution.passed and result.summary.warnings == ()


def test_every_key_of_the_example_is_in_the_scene_table():
    text = readme()
    table = scene_table(text)
    rows = [line for line in table.splitlines() if line.startswith("| `")]
    missing = []
    for key in dotted_keys(tomllib.loads(example_scene(text))):
        parts = key.split(".")
        head = ".".join(parts[:2])
        row = next((line for line in rows if f"`{head}`" in line), None)
        if row is None or (len(parts) > 2 and parts[2] not in row):
            missing.append(key)
    assert not missing, missing


def test_the_readme_is_short_and_keeps_its_two_commands():
    text = readme()
    assert len(text.splitlines()) <= 250
    assert "    bash scripts/with-env contactpetsc run configs/hertz.toml\n" in text
    assert "    bash scripts/with-env python -m pytest -q tests\n" in text
    with open(os.path.join(ROOT, ".ci", "run")) as stream:
        assert "bash scripts/with-env python -m pytest -q tests" in stream.read()
