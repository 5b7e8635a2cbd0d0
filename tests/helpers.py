"""Shared helpers of the tests: scenes (through contactpetsc.builders) and global norms."""

import dataclasses
import os
import tomllib

import numpy as np
from mpi4py import MPI

from contactpetsc import builders
from contactpetsc.builders import to_toml  # noqa: F401  (the tests write scenes with it)
from contactpetsc.envcheck import launch_environment, mpi_launcher

# the repository's root: the tests' scenes, scripts and docs are found from it
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# the launcher of this environment's MPI for the tests that start jobs (not the plain mpiexec, which
# another MPI's packages may have taken over)
MPIEXEC = mpi_launcher()
# Open MPI's launcher starts no more ranks than there are cores unless told to (the 4-rank runs on 2
# cores)
OVERSUBSCRIBE = ["--oversubscribe"] if "Open MPI" in MPI.Get_library_version() else []
# every job the tests start gets Python's environment, not what MPI_Init left in the C one
# (launch_environment)
LAUNCH = {"env": launch_environment()}


def mpiexec(ranks):
    """The command prefix that starts ``ranks`` ranks of this environment's MPI."""
    return [MPIEXEC, *OVERSUBSCRIBE, "-n", str(ranks)]


def _solver_table(extra_solver, **settings):
    """The solver table: ``settings`` plus ``extra_solver``, TOML lines of more solver fields."""
    table = dict(settings)
    table.update(tomllib.loads(extra_solver) if extra_solver else {})
    return table


def hertz_scene(
    n=20,
    size=10.16,
    operator="dense",
    linear_solver="gmres",
    rtol=1e-12,
    extra_solver="",
    radius_x=50.8,
    radius_y=101.6,
    force=88960.0,
    ny=None,
    size_y=None,
    output="output/test",
    method="active-set",
):
    """The paper's Hertz case on an ``n x ny`` blanket.

    The method defaults to the paper's active set (the reference); pass
    ``method="cg"`` or ``"auto"`` for the constrained CG.
    """
    solver = _solver_table(
        extra_solver, method=method, operator=operator, linear_solver=linear_solver, rtol=rtol
    )
    return builders.build(
        builders.hertz(
            n,
            ny,
            size,
            size_y,
            radius_x,
            radius_y,
            force,
            solver=solver,
            output={"directory": output},
        )
    )


def global_norm(comm, local):
    return float(np.sqrt(comm.allreduce(float(np.sum(np.asarray(local) ** 2)), op=MPI.SUM)))


def small_scene_dict(output="output/test"):
    """A valid 8 x 8 Hertz scene as a dict (tests mutate it)."""
    return builders.hertz(
        8,
        solver={"operator": "dense", "method": "active-set"},
        output={"directory": output},
        title="small",
    )


def roller_scene(
    nx,
    ny,
    size_x=3.2,
    edge_elements="constant",
    spacing_y="uniform",
    operator="auto",
    slope=0.0,
    crown_radius="inf",
    force=26700.0,
    extra_solver="",
):
    """The paper's rigid roller (Rx 50.8 mm, length 12.7 mm) on a steel half-space."""
    solver = _solver_table(extra_solver, operator=operator)
    return builders.build(
        builders.roller(
            nx,
            ny,
            size_x,
            edge_elements=edge_elements,
            spacing_y=spacing_y,
            slope=slope,
            crown_radius=float(crown_radius),
            force=force,
            solver=solver,
        )
    )


def summary_with(summary, **values):
    """``summary`` with some of its top-level values (as summary.json names them) replaced, each in
    its block."""
    changed = {}
    for key, value in values.items():
        for name in ("normal", "residuals", "solve", "discretization"):
            if key in {item.name for item in dataclasses.fields(getattr(summary, name))}:
                changed.setdefault(name, {})[key] = value
                break
        else:
            raise KeyError(f"{key!r} is no top-level value of a summary")
    return dataclasses.replace(
        summary,
        **{
            name: dataclasses.replace(getattr(summary, name), **block)
            for name, block in changed.items()
        },
    )
