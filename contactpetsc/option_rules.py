"""Which PETSc options a solve accepts, decided in one place (no PETSc; the glue that pushes the
options and finds the unread ones is ``solver/petsc_options.py``).

The contact KSP reads options under :data:`PREFIX`.  Four moments ask:
the scene's ``solver.petsc_options`` when the scene is read
(:func:`scene_option_problem`), the same options once the plan knows the
method (:func:`method_problem`), the command line's ``-cs_`` options and
``--flags`` before the solve (:func:`command_line_problem`), and the options
the KSP never read after its first solve (:func:`unread_problem`).  Each
returns what is wrong, or None.
"""

PREFIX = "cs_"
# the families of options of the contact solve; the methods that have a KSP to read them
FAMILIES = ("ksp_", "pc_")
KSP_METHODS = ("active-set",)


def scene_option_problem(name):
    """What is wrong with the scene option ``name`` (a key of ``solver.petsc_options``), or None."""
    if not name.startswith(FAMILIES):
        return (
            "unknown solver option: PETSc options of the contact solve start with 'ksp_' or 'pc_'"
        )
    return None


def method_problem(method, scene_options):
    """``(field, message)`` when the scene gives PETSc options and ``method`` has no KSP to read
    them, or None."""
    if method in KSP_METHODS or not scene_options:
        return None
    first = sorted(scene_options)[0]
    return (
        f"solver.petsc_options.{first}",
        "PETSc options apply to the KSP of the active-set method, but solver.method resolves to "
        f"'{method}' here: set solver.method = 'active-set'",
    )


def command_line_problem(arguments, method):
    """What is wrong with the command line's unparsed ``arguments`` for a solve by ``method``, or
    None: a ``--flag`` is neither contactpetsc's nor PETSc's; ``-cs_`` options need a KSP."""
    flags = [arg for arg in arguments if arg.startswith("--")]
    if flags:
        return (
            f"unknown option {flags[0]} (see contactpetsc run --help; PETSc options start with one "
            "dash)"
        )
    contact = [arg for arg in arguments if arg.startswith("-" + PREFIX)]
    if contact and method not in KSP_METHODS:
        return (
            f"{contact[0]}: the -{PREFIX} options configure the contact KSP of the active-set "
            f"method, and this scene is solved by '{method}', which has none (set solver.method = "
            "'active-set' to use them)"
        )
    return None


def unread_problem(unread, scene_options):
    """``(field or None, message)`` for the first of the ``unread`` option names (without the
    prefix) that the KSP never read: the scene's names its field, the command line's is a usage
    error; None if none."""
    if not unread:
        return None
    from_scene = [name for name in unread if name in scene_options]
    check = "check the name against the KSP/PC manual pages"
    if from_scene:
        return (
            f"solver.petsc_options.{from_scene[0]}",
            f"unknown solver option: PETSc did not use it for the contact KSP ({check})",
        )
    return (
        None,
        f"unknown PETSc option -{PREFIX}{unread[0]}: PETSc did not use it for the contact KSP "
        f"({check})",
    )
