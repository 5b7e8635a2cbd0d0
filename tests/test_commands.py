"""The command line's commands as modules (issue 24, items 4 and 5): the parser lists them,
``compare`` saves and compares summaries (what .ci/run does between the stacks), ``stress`` runs the
suite."""

import json
import os

import pytest

from contactpetsc.commands import COMMANDS
from tests.helpers import ROOT
from tests.test_cli import run

HERTZ = os.path.join(ROOT, "configs", "hertz.toml")


def test_the_parser_lists_every_command_module():
    completed = run(["--help"])
    assert completed.returncode == 0
    names = [command.NAME for command in COMMANDS]
    assert names == ["run", "converge", "sweep", "stress", "compare", "surface", "info"]
    for name in names:
        assert name in completed.stdout


def test_compare_saves_and_finds_a_changed_value(tmp_path):
    saved = tmp_path / "saved.json"
    completed = run(["compare", "--configs", HERTZ, "--save", str(saved)])
    assert completed.returncode == 0, completed.stderr
    summaries = json.loads(saved.read_text())
    assert list(summaries) == ["hertz.toml"] and summaries["hertz.toml"]["max_pressure"] > 0
    same = run(["compare", "--configs", HERTZ, "--against", str(saved)])
    assert same.returncode == 0 and "0 mismatches (rtol 1e-12" in same.stdout, (
        same.stdout + same.stderr
    )
    summaries["hertz.toml"]["max_pressure"] *= 1.0 + 1e-9
    saved.write_text(json.dumps(summaries))
    changed = run(["compare", "--configs", HERTZ, "--against", str(saved)])
    assert changed.returncode == 1 and "hertz.toml: max_pressure was" in changed.stdout, (
        changed.stdout
    )


@pytest.mark.parametrize(
    "args, words",
    [
        (["compare", "--configs", "nothing/*.toml", "--save", "x.json"], "matches no scene file"),
        (["compare", "--against", "no-such-file.json"], "cannot read saved summaries"),
    ],
)
def test_compare_names_what_is_wrong(tmp_path, args, words):
    completed = run(args)
    assert completed.returncode == 2 and words in completed.stderr, completed.stderr


@pytest.mark.mpi
def test_compare_and_stress_refuse_mpiexec_on_every_rank():
    for command in (["compare", "--configs", HERTZ, "--save", "x.json"], ["stress", "--reduced"]):
        completed = run(command, ranks=2)
        assert completed.returncode == 2 and "run it without mpiexec" in completed.stderr, (
            completed.stderr
        )


def test_stress_writes_its_table(tmp_path):
    table = tmp_path / "stability.md"
    completed = run(["stress", "--reduced", "--markdown", str(table)], timeout=600)
    assert completed.returncode == 0, completed.stdout[-2000:] + completed.stderr
    text = table.read_text()
    assert "silent wrong answers: 0" in text and "| routes |" in text
    assert "fft/cg vs dense/active-set" in text and "exact: Hertz (elliptic)" in text


def test_compare_takes_a_profile_entry_on_the_profile_scale():
    """An entry where a profile falls to zero (the end measure of a trial near the critical slope, K
    near the contact's edge) matches within rtol of the profile's largest entry, and only that:
    fig10's trial 8 differed by 1.3e-10 of itself, 1.5e-14 of the first trial's measure, between the
    stacks."""
    from contactpetsc.studies.compare import matches, scales

    leaves = {
        "critical_slope.trials[0].end_measure": 3304.38,
        "critical_slope.trials[8].end_measure": 0.37992448853,
        "critical_slope.trials[8].slope": 0.003,
        "patch_size[0]": 0.05,
    }
    scale = scales(leaves)["critical_slope.trials[8].end_measure"]
    assert scale == 3304.38
    key = "critical_slope.trials[8].end_measure"
    assert matches(0.3799244885326063, 0.3799244885820383, 1e-10, 1e-12, key, scale)
    assert not matches(0.3799244885326063, 0.38, 1e-10, 1e-12, key, scale)  # 7.6e-5: beyond 3.3e-7
    # on its own size it fails
    assert not matches(0.3799244885326063, 0.3799244885820383, 1e-10, 1e-12, key)


def test_compare_takes_a_force_component_on_the_forces_scale():
    """A symmetric rolling contact's lateral creep force and spin moment are round-off: they
    match within rtol of the force (times the contact's semi-axis for the moment) and only that;
    rolling_roller.toml's differed by 3.6e-12 vs 3.1e-12 N (creep force 4.2e3 N) and 1.4e-11 vs
    1.5e-11 N mm between the stacks."""
    from contactpetsc.studies.compare import matches, scales

    leaves = {
        "rolling.force[0]": 4185.0,
        "rolling.force[1]": -3.59e-12,
        "rolling.spin_moment": 1.417e-11,
        "semi_axis_x": 0.3,
        "semi_axis_y": 6.35,
        "patch_size[0]": 0.05,
    }
    found = scales(leaves)
    assert found["rolling.force[1]"] == 4185.0 and found["rolling.force[0]"] == 4185.0
    assert found["rolling.spin_moment"] == 4185.0 * 6.35
    key = "rolling.force[1]"
    assert matches(-3.59e-12, -3.10e-12, 1e-10, 1e-12, key, found[key])
    assert not matches(-3.59e-12, 1e-6, 1e-10, 1e-12, key, found[key])  # beyond 4.2e-7
    assert not matches(-3.59e-12, -3.10e-12, 1e-10, 1e-12, key)  # on its own size
    key = "rolling.spin_moment"
    assert matches(1.417e-11, 1.550e-11, 1e-10, 1e-12, key, found[key])
    # a force that is round-off as a whole (Spence's tangential force, 1e-18 N) matches under the
    # floor, as before the force's scale
    spence = {
        "history[10].tangential.force[0]": -3.85e-19,
        "history[10].tangential.force[1]": 2.4e-18,
    }
    key = "history[10].tangential.force[1]"
    assert matches(2.4e-18, -1.7e-18, 1e-10, 1e-12, key, scales(spence)[key])
    # a history's states: each state's force on its own scale
    states = {"history[0].tangential.force[0]": 1.0, "history[1].tangential.force[0]": 50.0}
    assert scales(states)["history[0].tangential.force[0]"] == 1.0


def test_compare_takes_a_force_held_at_zero_on_the_contacts_capacity():
    """Force control at zero (Bentall and Johnson's free rolling, rolling_bentall_johnson.toml):
    the creep force is known to the solve's tolerance of mu Fn, not to its own size; between the
    stacks it was -6.910650952818287e-07 and -6.910652857072818e-07 N (mu Fn = 0.05 x 518.46 N),
    and the spin moment 2.9e-11 and -9.8e-11 N mm.  A difference beyond rtol mu Fn still fails;
    a history's state takes its own normal force."""
    from contactpetsc.studies.compare import matches, scales

    leaves = {
        "normal_force": 518.4608,
        "rolling.coefficient": 0.05,
        "rolling.force[0]": -6.910650952818287e-07,
        "rolling.force[1]": -7.29e-16,
        "rolling.spin_moment": 2.9165531101327247e-11,
        "semi_axis_x": 0.3,
        "semi_axis_y": 16.0,
    }
    found = scales(leaves)
    capacity = 0.05 * 518.4608
    assert found["rolling.force[0]"] == pytest.approx(capacity, rel=1e-15)
    assert found["rolling.spin_moment"] == pytest.approx(capacity * 16.0, rel=1e-15)
    key = "rolling.force[0]"
    assert matches(-6.910650952818287e-07, -6.910652857072818e-07, 1e-10, 1e-12, key, found[key])
    assert not matches(-6.910650952818287e-07, 1e-7, 1e-10, 1e-12, key, found[key])  # 7.9e-7
    assert not matches(-6.910650952818287e-07, -6.910652857072818e-07, 1e-10, 1e-12, key)
    key = "rolling.spin_moment"
    assert matches(2.9165531101327247e-11, -9.818436341735291e-11, 1e-10, 1e-12, key, found[key])
    assert not matches(2.9e-11, 1e-6, 1e-10, 1e-12, key, found[key])
    states = {
        "normal_force": 10.0,
        "history[2].normal_force": 100.0,
        "history[2].tangential.coefficient": 0.5,
        "history[2].tangential.force[0]": 0.0,
    }
    assert scales(states)["history[2].tangential.force[0]"] == 50.0
