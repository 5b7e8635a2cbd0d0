"""Checks of a solved state on the whole blanket: what a converged answer must satisfy."""
import warnings

import numpy as np
from mpi4py import MPI

from ..errors import BlanketTooSmallError, ConvergenceError


def edge_patches(layout, physical_edges_x=False, physical_edges_y=False):
    """Local mask of the patches on the blanket's boundary. Not collective.

    With ``physical_edges_y`` the y-edges are the body's own ends (a finite
    roller), where contact is expected, and do not count; likewise x.
    """
    grid = layout.grid
    rows = np.arange(layout.row_start, layout.row_start + layout.row_count)
    mask = np.zeros(layout.local_shape, dtype=bool)
    if not physical_edges_x:
        mask[(rows == 0) | (rows == grid.nx - 1), :] = True
    if not physical_edges_y:
        mask[:, [0, grid.ny - 1]] = True
    return mask


def edge_contact(layout, contact, geometry, comm):
    """Patches in contact on the blanket's boundary (not the body's own edges), summed. Collective."""
    edge = edge_patches(layout, getattr(geometry, "physical_edges_x", False),
                        getattr(geometry, "physical_edges_y", False)) & contact
    return comm.allreduce(int(np.count_nonzero(edge)), op=MPI.SUM)


def check_edge(result, policy):
    """Contact on the blanket's edge: an error (``policy = "error"``) or a warning in the summary. Collective."""
    touching = edge_contact(result.layout, result.contact, result.scene.geometry, result.comm)
    if touching == 0:
        return
    message = (f"the contact region reaches the edge of the blanket ({touching} boundary patches in "
               f"contact): the blanket is too small and the answer would be truncated; enlarge "
               f"blanket.size_x / blanket.size_y, or set solver.on_edge_contact = 'warn' if the "
               f"edge is a physical edge of the body")
    if policy == "error":
        raise BlanketTooSmallError(message)
    result.summary.setdefault("warnings", []).append(message)
    warnings.warn(message, RuntimeWarning, stacklevel=3)


def check_complementarity(result, tolerance):
    """The final state must not penetrate beyond ``tolerance`` (relative). Not collective: uses the summary."""
    summary = result.summary
    if summary["relative_penetration"] > tolerance:
        raise ConvergenceError(
            f"the final state penetrates: max gap violation {summary['max_penetration']:.3e} mm "
            f"(relative {summary['relative_penetration']:.2e} > {tolerance:.1e})", result.steps)


def check_final_state(result, settings):
    """Every check of a solved result, in order. Collective."""
    check_complementarity(result, 10 * settings.gap_tolerance)
    check_edge(result, settings.on_edge_contact)
