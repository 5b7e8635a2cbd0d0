"""Output writers behind a small registry keyed by format name.

Under MPI the requested fields are gathered on rank 0, which writes every
file (one writer); the outcome is broadcast so that a failed write raises on
every rank.
"""
import os
import time

from ..errors import ContactPetscError
from ..results import FIELD_UNITS
from .summary import write_boundary, write_summary
from .vtk import write_vtk
from .xdmf import write_xdmf

FIELD_WRITERS = {"xdmf": write_xdmf, "vtk": write_vtk}


class OutputError(ContactPetscError):
    """An output file could not be written."""

    exit_code = 6


def versions():
    """Versions of contactpetsc and its numerical stack (for the summary)."""
    from petsc4py import PETSc

    from .._version import __version__

    major, minor, patch = PETSc.Sys.getVersion()
    return {"contactpetsc": __version__, "petsc": f"{major}.{minor}.{patch}"}


def summary_document(result):
    """The content of ``summary.json``: the summary plus versions and history."""
    document = dict(result.summary)
    document["versions"] = versions()
    document["contactpetsc_version"] = document["versions"]["contactpetsc"]
    document["petsc_version"] = document["versions"]["petsc"]
    document["scene"] = os.path.abspath(result.scene.source) if result.scene.source != "<string>" else None
    document["units"] = {"length": "mm", "force": "N", "stress": "MPa", "fields": FIELD_UNITS}
    document["history"] = [step.as_dict() for step in result.steps]
    return document


def write_result(result, settings=None):
    """Write the outputs that the scene asks for. Collective.

    Returns the list of paths written (the same on every rank).
    """
    settings = settings or result.scene.output
    comm = result.comm
    field_formats = [name for name in settings.formats if name in FIELD_WRITERS]
    fields = {}
    if field_formats:
        # "traction" exists only with friction; the others always
        for name in settings.fields:
            if name in result.fields:
                fields[name] = result.gather(name)
    status = None
    if comm.Get_rank() == 0:
        started = time.perf_counter()
        try:
            os.makedirs(settings.directory, exist_ok=True)
            paths = []
            for name in field_formats:
                paths += FIELD_WRITERS[name](settings.directory, settings.basename, result.grid,
                                             fields, title=result.scene.title)
            write_time = time.perf_counter() - started
            if "boundary" in settings.formats and result.boundary_points is not None:
                paths += write_boundary(settings.directory, settings.basename, result.boundary_points)
            if "summary" in settings.formats:
                document = summary_document(result)
                document["write_time"] = write_time
                paths += write_summary(settings.directory, document)
            status = ("ok", paths)
        except OSError as error:
            status = ("error", f"cannot write the output to {settings.directory!r}: {error}")
    status = comm.bcast(status, root=0)
    if status[0] == "error":
        raise OutputError(status[1])
    return status[1]
