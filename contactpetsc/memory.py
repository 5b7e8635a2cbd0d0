"""Memory a solve needs, estimated before anything large is allocated (no PETSc).

Rates per patch of the blanket, measured (docs/benchmarks.md, docs/scaling.md):
the constrained CG about 110 B a patch at 2048² (535 MB on one rank with the
process), the fixed point about twice that, the active set its GMRES basis
on top (allocated as the iterations need it: about 30 vectors with the
Fourier preconditioner); the dense operator its matrix, twice for a factor
or a work copy.  :func:`check_fits` refuses only what cannot fit: the
estimate of the ranks of a node against that node's available memory
(``MemAvailable``).
"""
from .errors import SceneError

PROCESS_BYTES = 80 * 2 ** 20
BYTES_A_PATCH = {"cg": 120.0, "fixed-point": 240.0, "active-set": 8.0 * (14 + 30)}


def estimated_bytes(grid, plan, ranks):
    """A rank's memory for a solve on ``grid`` with ``plan``, bytes."""
    patches = grid.size
    if plan.operator == "dense":
        reduced = patches / 2 ** len(plan.symmetry)
        return PROCESS_BYTES + 2.0 * 8.0 * reduced * reduced / ranks
    return PROCESS_BYTES + BYTES_A_PATCH.get(plan.method, BYTES_A_PATCH["active-set"]) * patches / ranks


def dense_lower_bound(grid, ranks):
    """The least a rank needs for the dense operator on ``grid`` (its matrix with the largest mirror reduction,
    a quarter of the unknowns), bytes: what can be checked before the plan looks at the gap."""
    reduced = grid.size / 4.0
    return PROCESS_BYTES + 2.0 * 8.0 * reduced * reduced / ranks


def available_bytes():
    """Available memory of this node (``MemAvailable``), bytes, or None where unknown."""
    try:
        with open("/proc/meminfo") as stream:
            for line in stream:
                if line.startswith("MemAvailable:"):
                    return 1024.0 * float(line.split()[1])
    except OSError:
        pass
    return None


def check_fits(grid, plan, comm, what=None, need=None):
    """Raise a SceneError naming the blanket when the estimate exceeds the memory available. Collective.

    Each node compares its ranks' estimate with its own ``MemAvailable``; a
    refusal on any node is every rank's (so that no rank waits for ever).
    ``need`` (bytes a rank) replaces the plan's estimate, ``plan`` then names
    only the operator and method.  Returns a rank's estimate, bytes.
    """
    from mpi4py import MPI

    ranks = comm.Get_size()
    need = estimated_bytes(grid, plan, ranks) if need is None else need
    node = comm.Split_type(MPI.COMM_TYPE_SHARED)
    here = node.Get_size()
    node.Free()
    available = available_bytes()
    short = available is not None and need * here > available
    refused = comm.allgather((available, here) if short else None)
    refused = [entry for entry in refused if entry]
    if refused:
        available, here = refused[0]
        raise SceneError("blanket", f"{what or f'{grid.nx} x {grid.ny} patches'} ({plan.operator} operator, "
                                    f"{plan.method}) need about {need / 2 ** 30:.3g} GiB a rank; {here} rank(s) "
                                    f"on a node with {available / 2 ** 30:.3g} GiB available: fewer patches, or "
                                    f"more nodes (each rank holds 1/P of the fields)")
    return need
