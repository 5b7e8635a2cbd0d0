"""Memory a solve needs, estimated before anything large is allocated (no PETSc).

A rank's peak is the process (Python, numpy, scipy, PETSc, MPI: ``PROCESS_BYTES``; matplotlib for
``contact.png`` on top) and the largest of the stages of a solve, each what it holds at once:

* ``solve``: the method's working set on the blanket (or the trimmed part) with its operator: the
  constrained CG ``BYTES_A_PATCH["cg"]`` a patch, the fixed point its split operator and inner CG,
  the active set its GMRES basis, all ``solver.gmres_restart`` vectors (allocated at set-up:
  ``active_set._set_from_options``) and 30 more; the dense matrix twice over (its rows and PETSc's
  copy; five times on a graded blanket, whose kernel is evaluated with temporaries of the matrix's
  size), the singular edge elements' fast operator ``SINGULAR_BYTES_A_PATCH``, their dense table;
* ``comparison`` (the frictionless solve with friction) and ``extrapolation`` (the singular ends'
  solves on half and a quarter of the y-patches): the first result's fields and one more solve;
* ``tangential`` (``friction.regime = "shift"`` or ``"rolling"``): the fields and the stick-slip
  CG (or steady rolling's Newton and GMRES) on the contact's box (the plan's ``tangential_box``:
  Hertz's contact for a quadratic gap, else the whole blanket), or the stick-slip result's fields
  when they are more; dissimilar bodies add the
  Cerruti operators, full coupling the normal operator, a history written to XDMF every state's
  fields;
* ``subsurface``: the fields, the layers' spectra and tables and, when kept for XDMF, the volume;
* ``output``: the fields and the writers' copies of them.

The fallback (the active set after a fixed point that does not converge) is not part of the peak: it
runs only when the plan's method fails, and is checked against the memory available before it starts
(``fallback``; :func:`fallback_fits`, called by ``solver/domains.solve_on``).

The rates were measured on one rank of the machine of ``docs/memory.md`` (GNU time, the packaged
stack), where ``scripts/bench_memory.py`` compares this estimate with the measured peak of every
scene of ``configs/`` and the benchmark sizes. :func:`check_fits` refuses only what cannot fit: the
estimate of the ranks of a node against that node's available memory (``MemAvailable``).
"""

import dataclasses
from dataclasses import dataclass, field

from .errors import SceneError
from .materials import combined_poisson_ratio

MIB = 2**20
PROCESS_BYTES = 102 * MIB
PICTURE_BYTES = 34 * MIB  # matplotlib, imported for contact.png
# a method's working set a patch, its operator and the result's fields included (one rank, FFT
# operator)
BYTES_A_PATCH = {"cg": 115.0, "fixed-point": 160.0}
# on a periodic blanket (influence/periodic.py: no padding, the real spectrum a half-patch, one
# complex buffer a half-patch and operator; the Cerruti spectrum complex); measured 1024^2 rough
# surface, one rank: CG 76 B a patch beyond the process (docs/rough_peers.md)
PERIODIC_BYTES_A_PATCH = {"cg": 80.0, "fixed-point": 115.0}
KRYLOV_EXTRA_VECTORS = (
    30  # the active set's vectors beyond the GMRES restart (system, work, operator)
)
SINGULAR_BYTES_A_PATCH = 215.0  # the fast singular-edge operator's near part and far-field spectra
FIELD_BYTES_A_PATCH = (
    60.0  # the result's fields (pressure, displacement, gap, initial gap, contact, ...)
)
# the stick-slip CG a patch of the contact's box (solver/stick_slip.py at its peak, the Fourier
# inverse of a step): four two-component arrays (traction, direction, residual, the preconditioned
# residual: 64 B), the previous gradient and level 0's weight in single precision (12 B), the
# bound and its inverse (16 B), the padded buffer (32 B), the spectra (nu != 0: three real, 48 B;
# nu = 0: one, 16 B), the nested start's coarse operators (about a third of that) and the slip
# patches' curvature; measured 2048^2 Hertz shift 676 MB peak (docs/bench_stick_slip.md)
TANGENTIAL_BYTES_A_PATCH = {True: 200.0, False: 160.0}
# steady rolling a patch of the contact's box (solver/rolling.py), counted from its arrays: the
# operator's padded buffer, spectra and coarse levels as the stick-slip CG's (about 110 B, 64 at
# nu = 0), GMRES's 41 Krylov vectors of two components in single precision (328 B a contact
# patch) and Newton's ten two-component arrays (160 B) on the contact, taken as 0.6 of the box
# (Hertz's ellipse in its box with the margins), the displacement, its difference and the
# embedded traction on the box (48 B); the Hertz case rolling at 2048^2 peaked at 1361 MB
# (docs/bench_rolling.md)
ROLLING_BYTES_A_PATCH = {True: 450.0, False: 400.0}
# by the plan's tangential method (plan.TANGENTIAL_METHOD, plan.ROLLING_METHOD: a test holds the
# names alike)
TANGENTIAL_METHOD_BYTES = {
    "stick-slip cg": TANGENTIAL_BYTES_A_PATCH,
    "semi-smooth newton": ROLLING_BYTES_A_PATCH,
}
# the stick-slip result's fields on the blanket (the traction as a 3-vector, stick, the embedded
# traction and slip): after the CG's arrays are freed, so the larger of the two counts
TANGENTIAL_FIELD_BYTES_A_PATCH = 65.0
# dissimilar bodies coupled (solver/coupled.py): the two Cerruti operators' complex spectra (32 B
# a patch each) and their shared padded buffer (32 B), the pressure's displacement and the
# traction's gap change (24 B); fully coupled the normal problem's operator is held for every
# pass beside the tangential one
COUPLING_BYTES_A_PATCH = 120.0
# a load history written as an XDMF time series keeps each state's fields until the end: the
# pressure, the traction (3 components), its two components, stick and the two slips
STATE_BYTES_A_PATCH = 72.0
OUTPUT_BYTES_A_PATCH = {"xdmf": 24.0, "vtk": 40.0, "png": 0.0, "summary": 0.0, "boundary": 0.0}
# the dense matrix's copies at assembly: uniform, graded blanket
DENSE_COPIES = {
    True: 2.0,
    False: 5.0,
}


@dataclass(frozen=True)
class MemoryEstimate:
    """A rank's peak (``bytes``): the process and the largest of the ``stages`` (bytes each)."""

    bytes: float
    process: float
    stages: dict = field(default_factory=dict)
    fallback: float = None

    @property
    def peak_stage(self):
        return max(self.stages, key=self.stages.get)


def method_bytes(grid, plan, ranks, method=None, settings=None):
    """A rank's working set of ``method`` (the plan's by default) on ``grid``, its operator
    included, bytes."""
    method = plan.method if method is None else method
    patches = grid.size / ranks
    restart = getattr(settings, "gmres_restart", 200)
    krylov = 8.0 * (restart + KRYLOV_EXTRA_VECTORS)
    if plan.operator == "dense":
        unknowns = grid.size / 2 ** len(plan.symmetry)
        held = DENSE_COPIES[grid.is_uniform] * 8.0 * unknowns * unknowns / ranks
        if plan.singular_edges:
            held += 8.0 * grid.nx * grid.ny * grid.ny  # the F'' table, on every rank
        vectors = (
            krylov * unknowns / ranks
            if method == "active-set"
            else BYTES_A_PATCH.get(method, 0.0) * patches
        )
        return held + vectors + FIELD_BYTES_A_PATCH * patches
    by_method = PERIODIC_BYTES_A_PATCH if grid.periodic is not None else BYTES_A_PATCH
    working = krylov if method == "active-set" else by_method.get(method, krylov)
    if plan.singular_edges:
        working += SINGULAR_BYTES_A_PATCH
    return working * patches


def estimate(scene, plan, ranks):
    """The :class:`MemoryEstimate` of a rank for a solve of ``scene`` as ``plan`` says on ``ranks``
    ranks."""
    grid, settings = scene.grid, scene.solver
    patches = grid.size / ranks
    fields = FIELD_BYTES_A_PATCH * patches
    stages = {"solve": method_bytes(grid, plan, ranks, settings=settings)}
    if plan.frictionless_comparison:
        stages["comparison"] = fields + BYTES_A_PATCH["cg"] * patches
    if plan.edge_extrapolation:
        half = dataclasses.replace(grid, ny=max(1, grid.ny // 2))
        stages["extrapolation"] = fields + method_bytes(half, plan, ranks, settings=settings)
    if getattr(plan, "tangential", None) is not None:
        coupled = combined_poisson_ratio(scene.body1, scene.body2) != 0.0
        per_patch = TANGENTIAL_METHOD_BYTES[plan.tangential]
        box = per_patch[coupled] * getattr(plan, "tangential_box", 1.0)
        stages["tangential"] = fields + max(box, TANGENTIAL_FIELD_BYTES_A_PATCH) * patches
        if getattr(plan, "coupling", None) is not None:
            stages["tangential"] += COUPLING_BYTES_A_PATCH * patches
        if getattr(plan, "coupling", None) == "full":
            stages["tangential"] += method_bytes(grid, plan, ranks, settings=settings)
        history = getattr(scene, "history", None)
        if history and "xdmf" in scene.output.formats:
            stages["tangential"] += len(history) * STATE_BYTES_A_PATCH * patches
    subsurface = getattr(scene, "subsurface", None)
    if subsurface is not None:
        stages["subsurface"] = fields + _subsurface_bytes(scene, ranks)
    formats = scene.output.formats
    stages["output"] = (
        fields + sum(OUTPUT_BYTES_A_PATCH.get(name, 0.0) for name in formats) * patches
    )
    process = PROCESS_BYTES + (PICTURE_BYTES if "png" in formats else 0.0)
    fallback = (
        process + method_bytes(grid, plan, ranks, plan.fallback, settings)
        if plan.fallback
        else None
    )
    return MemoryEstimate(
        bytes=process + max(stages.values()), process=process, stages=stages, fallback=fallback
    )


def _subsurface_bytes(scene, ranks):
    """The layers' transforms, and the volume when it is kept for the XDMF writer
    (``subsurface``)."""
    from .subsurface import KEPT_VOLUME_BYTES
    from .subsurface.volume import (
        TABLES_PER_PASS,
        layer_depths,
        load_fields,
        output_arrays,
        spectra_bytes,
    )

    grid, settings = scene.grid, scene.subsurface
    spectra = spectra_bytes(grid, ranks, load_fields(scene))
    quarters = TABLES_PER_PASS * 8 * (grid.nx + 1) * (grid.ny + 1) / ranks
    layer = 6 * 8 * grid.size / ranks
    volume = (
        len(layer_depths(settings)) * sum(output_arrays(settings).values()) * 8 * grid.size / ranks
    )
    kept = volume if "xdmf" in scene.output.formats and volume <= KEPT_VOLUME_BYTES else 0.0
    return spectra + quarters + layer + kept


def estimated_bytes(scene, plan, ranks):
    """A rank's memory for a solve of ``scene`` with ``plan``, bytes (:func:`estimate`)."""
    return estimate(scene, plan, ranks).bytes


def dense_lower_bound(grid, ranks):
    """The least a rank needs for the dense operator on ``grid`` (its matrix with the largest mirror
    reduction, a quarter of the unknowns), bytes: what can be checked before the plan looks at the
    gap."""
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


def _short(need, comm):
    """``(available, ranks)`` of a node whose ranks' ``need`` exceeds its available memory, or None,
    the same on every rank. Collective."""
    from mpi4py import MPI

    node = comm.Split_type(MPI.COMM_TYPE_SHARED)
    here = node.Get_size()
    node.Free()
    available = available_bytes()
    short = available is not None and need * here > available
    refused = [entry for entry in comm.allgather((available, here) if short else None) if entry]
    return refused[0] if refused else None


def fallback_fits(scene, plan, comm):
    """Whether the plan's fallback method fits on every node (the message if not). Collective."""
    need = estimate(scene, plan, comm.Get_size()).fallback
    short = _short(need, comm) if need is not None else None
    if short is None:
        return None
    available, here = short
    return (
        f"its fallback, {plan.fallback}, would need about {need / 2**30:.3g} GiB a rank ({here} "
        f"rank(s) on a node with {available / 2**30:.3g} GiB available) and was not started"
    )


def check_fits(scene_or_grid, plan, comm, what=None, need=None):
    """Raise a SceneError naming the blanket when the estimate exceeds the memory available.
    Collective.

    ``scene_or_grid``: the scene (its :func:`estimate`), or with ``need``
    (bytes a rank, which then replaces the estimate) its grid; ``plan``
    names the operator and method.  Each node compares its ranks' estimate
    with its own ``MemAvailable``; a refusal on any node is every rank's (so
    that no rank waits for ever).  Returns a rank's estimate, bytes.
    """
    ranks = comm.Get_size()
    grid = getattr(scene_or_grid, "grid", scene_or_grid)
    need = estimated_bytes(scene_or_grid, plan, ranks) if need is None else need
    short = _short(need, comm)
    if short is not None:
        available, here = short
        raise SceneError(
            "blanket",
            f"{what or f'{grid.nx} x {grid.ny} patches'} ({plan.operator} operator, {plan.method}) "
            f"need about {need / 2**30:.3g} GiB a rank; {here} rank(s) on a node with "
            f"{available / 2**30:.3g} GiB available: fewer patches, or more nodes (each rank holds "
            "1/P of the fields)",
        )
    return need
