"""Command line: ``contactpetsc run SCENE``, ``converge``, ``sweep``, ``stress``, ``compare`` and
``info``.

Each command is a module of :mod:`contactpetsc.commands` (``NAME``, ``HELP``,
``add_arguments(parser)``, ``run(args, comm)``); this module builds the
parser from them, initialises PETSc and dispatches.  Arguments that the
command line does not know and that start with ``-`` are PETSc options
(``-cs_ksp_monitor``, ``-cs_ksp_type fgmres``, ...); PETSc is initialised
with them before anything else imports it.  Errors become one message and
an exit code; progress and the summary are printed on rank 0.
"""

import argparse
import signal
import sys
import traceback
import warnings

from .commands import COMMANDS
from .commands.common import INTERRUPTS, agree_and_exit, interrupted, leave, stopped
from .commands.info import two_mpis_linked
from .errors import EnvironmentCheckError


def _parser():
    parser = argparse.ArgumentParser(
        prog="contactpetsc",
        allow_abbrev=False,
        description="Non-Hertzian elastic contact (units: mm, N, MPa).",
        epilog="Unrecognised options starting with '-' are passed to PETSc, "
        "e.g. -cs_ksp_monitor or -cs_ksp_type fgmres.",
    )
    from ._version import __version__

    parser.add_argument("--version", action="version", version=f"contactpetsc {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_arguments(
            commands.add_parser(command.NAME, help=command.HELP, allow_abbrev=False)
        )
    return parser


def _split_petsc_options(argv):
    """Split ``argv`` into the command line's own arguments and PETSc's.

    PETSc options and their values go after the scene file.
    """
    return _parser().parse_known_args(argv)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    args, petsc_args = _split_petsc_options(argv)
    args.petsc_args = petsc_args
    if args.command == "info" and two_mpis_linked():
        return EnvironmentCheckError.exit_code
    try:
        import petsc4py

        petsc4py.init([sys.argv[0]] + petsc_args)
        from mpi4py import MPI
    # a broken stack (another numpy's ABI, a missing library): no MPI to agree over
    except Exception as error:
        sys.stderr.write(
            f"contactpetsc: the PETSc stack does not load in {sys.prefix}: {type(error).__name__}: "
            f"{error}; rebuild it with scripts/with-env (README, 'Installation')\n"
        )
        return EnvironmentCheckError.exit_code

    from .errors import ContactPetscError, ContactWarning

    # the summary's warnings are printed once, at the end: not also as Python warnings with a source
    # path
    warnings.simplefilter("ignore", ContactWarning)
    comm = MPI.COMM_WORLD
    # Ctrl-C and a batch system's kill stop every rank (mpiexec forwards them) with a message
    signal.signal(signal.SIGINT, interrupted)
    signal.signal(signal.SIGTERM, interrupted)
    command = {command.NAME: command for command in COMMANDS}[args.command]
    try:
        return command.run(args, comm)
    except ContactPetscError as error:
        return agree_and_exit(comm, error.exit_code, str(error))
    except KeyboardInterrupt:
        return stopped(comm)
    except Exception as error:  # a bug: show where, and never leave ranks hanging
        if INTERRUPTS:  # the interrupt, raised inside a PETSc callback, came back as PETSc's error
            return stopped(comm)
        return leave(agree_and_exit(comm, 70, f"internal error: {error!r}", traceback.format_exc()))


if __name__ == "__main__":
    sys.exit(main())
