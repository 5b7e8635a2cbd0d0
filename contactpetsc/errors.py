"""The error hierarchy of contactpetsc.

Library code raises these; the command line turns them into one message on
rank 0 and a non-zero exit code.  Under MPI every error that can depend on
data is raised on all ranks alike (the inputs are broadcast before they are
checked, and solver decisions use reduced quantities), so no rank is left
waiting in a collective call.
"""


class ContactPetscError(Exception):
    """Base class of every error contactpetsc raises on purpose."""

    exit_code = 1


class SceneError(ContactPetscError):
    """A scene field is missing, unknown, of the wrong type or out of range.

    Parameters
    ----------
    key : str
        Dotted name of the offending field, e.g. ``"load.normal_force"``.
    message : str
        What is wrong and what is allowed.
    """

    exit_code = 2

    def __init__(self, key, message):
        self.key = key
        self.message = message
        super().__init__(f"scene field '{key}': {message}")


class ConvergenceError(ContactPetscError):
    """An iterative solve did not converge.

    Parameters
    ----------
    message : str
        What failed and why (the PETSc converged reason, or the active-set
        state).
    history : list, optional
        Residual or active-set history up to the failure.
    """

    exit_code = 3

    def __init__(self, message, history=None):
        self.history = list(history or [])
        super().__init__(message)


class BlanketTooSmallError(ContactPetscError):
    """The contact region reaches the edge of the blanket.

    The answer would be truncated by the blanket: enlarge it (the message
    names the edges and the field, ``blanket.size_x`` or ``blanket.size_y``)
    or, when the edge is a physical edge of the body, set
    ``solver.on_edge_contact = "warn"``.  ``result`` is the solved (and
    truncated) result, for its summary.
    """

    exit_code = 4

    def __init__(self, message, result=None):
        super().__init__(message)
        self.result = result


class UnderResolvedError(ContactPetscError):
    """The contact spans too few patches to be resolved, and the scene asks for strictness
    (``solver.on_underresolved = "error"``); the message names the blanket fields to refine."""

    exit_code = 8

    def __init__(self, message, result=None):
        super().__init__(message)
        self.result = result


class ContactWarning(RuntimeWarning):
    """A solved state that holds but deserves a look (contact on the blanket's edge, a fallback's
    penetration); the summary's ``warnings`` lists it too (the command line prints those, once)."""


class EnvironmentCheckError(ContactPetscError):
    """The software environment is inconsistent (e.g. two MPI libraries)."""

    exit_code = 5


class UsageError(ContactPetscError):
    """A command-line option has a value that is not allowed (the message names it)."""

    exit_code = 2
