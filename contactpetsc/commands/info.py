"""``contactpetsc info``: versions, and the check that one MPI library is loaded."""

import json
import sys

from ..errors import EnvironmentCheckError

NAME = "info"
HELP = "report versions and check the MPI set-up"


def add_arguments(parser):
    parser.add_argument("--json", action="store_true", help="print the report as JSON")


def run(args, comm):
    from ..envcheck import check_environment, environment_report

    try:
        report = check_environment()
        ok = True
    except Exception as error:  # report what we can, then fail
        report = environment_report()
        report["error"] = str(error)
        ok = False
    if comm.Get_rank() == 0:
        if args.json:
            print(json.dumps(report, indent=2))
        else:
            for key, value in report.items():
                print(f"{key:22s} {value}")
            print("environment check: " + ("ok (one MPI library)" if ok else "FAILED"))
    return 0 if ok else EnvironmentCheckError.exit_code


def two_mpis_linked():
    """Whether the components link two MPIs (reported): checked before anything is loaded, since
    such a process may crash in PETSc's initialisation."""
    from ..envcheck import component_mpi, linked_check

    linked = component_mpi()
    message = linked_check(linked)
    if message:
        for key, value in linked.items():
            print(f"{key:22s} {value}")
        sys.stderr.write(f"contactpetsc: environment check FAILED: {message}\n")
    return message is not None
