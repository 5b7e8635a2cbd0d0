"""``contactpetsc compare``: solve every scene of ``configs/`` and save or compare the summary
numbers.

    contactpetsc compare --save docs/config_summaries.json
    contactpetsc compare --against docs/config_summaries.json [--rtol 1e-12]

The summary is flattened to its leaves (``reference.error_approach``,
``stress_intensity.upper[3]``, ...); times and versions are left out.  A
number matches when the relative difference is at most ``--rtol``, or when
both values are round-off itself (``|v| < --floor``: residuals such as the
relative penetration, whose last bits depend on the order of a sum).  Other
leaves (method names, flags) must be equal.  A leaf that only the new run has
is listed, not a failure; one that it lacks is.  Exit 1 on any mismatch.
Runs on one process (``MPI.COMM_SELF``) so that the numbers do not depend on
the rank count; ``tests/mpi`` checks that.

Between two stacks (``scripts/with-env``: the distribution's PETSc 3.18,
numpy 1.24 and Open MPI against the source build; ``.ci/run`` compares them
at ``--rtol 1e-10``) the last bits of every sum differ, so two kinds of leaf
are compared for what they are:

* relative errors against an exact solution (``error_*``: ``(v - exact) /
  exact``, a difference of nearly equal numbers) match when they differ by
  at most ``--rtol`` in absolute terms, which is what ``v`` agreeing to
  ``--rtol`` relative means;
* convergence diagnostics (:data:`DIAGNOSTICS`: iteration and matvec counts,
  residuals below the solve's tolerance, the checks' measured values, the
  stress intensity's extrapolation error estimate and observed order,
  made of differences of grids)
  say how far an iteration went, not what it found: their differences are
  listed, not counted.  The checks' verdicts (``checks.*.passed``) are
  compared like every other leaf;
* an entry of a profile (:data:`PROFILES`: the stress intensity factor at
  every x-row, the critical-slope search's end measure at every trial)
  matches within ``--rtol`` of the profile's largest magnitude: an entry
  where the profile falls to zero (near the contact's edge, near the
  critical slope) is known to the solve's tolerance times that scale, not
  to its own size;
* a position (:data:`POSITIONS`, mm: a centre, a location, a shift)
  matches within ``--rtol`` times the patch size, the length on which the
  grid locates anything (a symmetric scene's centre is 0 but for round-off);
* a component of a force (:data:`FORCES`: a tangential or creep force) matches
  within ``--rtol`` of the force's largest component or of the contact's
  capacity ``mu Fn`` (its block's ``coefficient`` times its state's normal
  force), whichever is larger, and a moment (:data:`MOMENTS`: rolling's spin
  moment) within ``--rtol`` of that times the contact's larger semi-axis: a
  symmetric rolling contact's lateral force and spin moment are sums of
  tractions that cancel (3e-12 N against a creep force of 4e3 N between the
  stacks), and a force that force control holds at zero is known to the
  solve's tolerance of ``mu Fn``, not to its own size (Bentall and Johnson's
  free rolling: 6.9e-7 N of ``mu Fn`` = 26 N, 1.9e-13 N apart between the
  stacks).
"""

import glob
import math
import os
import re
import time

# leaves that are measurements of the run, not results
SKIPPED = (
    "wall_time",
    "setup_time",
    "solve_time",
    "write_time",
    "time",
    "time_per_layer",
    "versions",
    "warnings",
)
# leaves that say how far an iterative solve went (module doc): listed when they differ, not counted
DIAGNOSTICS = re.compile(
    r"(^|\.)(\w*iterations\w*|matvecs|products|residual|coupling_(passes|change)|preconditioner_applications|error_estimate|observed_order\w*|relative_(penetration|contact_gap|complementarity)|max_(penetration|contact_gap)|checks\.\w+\.value)(\[\d+\])*$"
)
# relative errors against an exact solution: compared in absolute terms (module doc)
RELATIVE_ERRORS = re.compile(r"(^|\.)error_\w+(\[\d+\])*$")
# profiles along a line and positions: compared on their own scale (module doc)
PROFILES = re.compile(
    r"^stress_intensity\.(extrapolated\.)?(lower|upper)\[\d+\]$|^critical_slope\.trials\[\d+\]\.end_measure$"
)
POSITIONS = re.compile(r"(centre|location|shift)\[\d+\]$|range_location\.[yz]$")
FORCES = re.compile(r"(^|\.)(tangential\.|rolling\.)force\[\d+\]$")
MOMENTS = re.compile(r"(^|\.)rolling\.spin_moment$")


def flatten(value, prefix=""):
    """``{dotted.path: leaf}`` of a summary (lists indexed as ``name[i]``)."""
    if isinstance(value, dict):
        leaves = {}
        for key, item in value.items():
            if key in SKIPPED:
                continue
            leaves.update(flatten(item, f"{prefix}.{key}" if prefix else key))
        return leaves
    if isinstance(value, (list, tuple)):
        leaves = {}
        for index, item in enumerate(value):
            leaves.update(flatten(item, f"{prefix}[{index}]"))
        return leaves
    return {prefix: value}


def solve_configs(pattern, report):
    """``{file name: flattened summary}`` of every scene matching ``pattern``, each solved on this
    process."""
    from mpi4py import MPI

    import contactpetsc

    from ..scene import load_scene
    from ..solver import solve

    report(f"contactpetsc from {os.path.dirname(contactpetsc.__file__)}")
    summaries = {}
    for path in sorted(glob.glob(pattern)):
        started = time.perf_counter()
        scene = load_scene(path, comm=MPI.COMM_SELF)
        result = solve(scene, comm=MPI.COMM_SELF)
        name = os.path.basename(path)
        summaries[name] = flatten(result.summary.as_dict())
        report(f"{name}: {len(summaries[name])} values in {time.perf_counter() - started:.1f} s")
    return summaries


def scales(leaves):
    """``{leaf: the scale it is compared on}`` for the profile entries and positions of a flattened
    summary (``leaves``: the JSON's numbers by dotted path, not a
    :class:`~contactpetsc.summary.Summary`)."""
    found = {}
    patch = max((abs(leaves.get(f"patch_size[{k}]", 0.0)) for k in (0, 1)), default=0.0)
    for key in leaves:
        if POSITIONS.search(key) and patch > 0:
            found[key] = patch
        elif FORCES.search(key) or MOMENTS.search(key):
            # the components of this force alone (a history's states each their own), or the
            # capacity of its state's contact
            force = _components(re.sub(r"spin_moment$", "force[0]", key))
            largest = max(
                (abs(item) for name, item in leaves.items() if _components(name) == force),
                default=0.0,
            )
            largest = max(largest, _capacity(leaves, key))
            length = max(abs(leaves.get(name, 0.0)) for name in ("semi_axis_x", "semi_axis_y"))
            found[key] = largest * (length if MOMENTS.search(key) else 1.0)
        elif PROFILES.search(key):
            family = _family(key)
            found[key] = max(
                abs(item)
                for name, item in leaves.items()
                if _family(name) == family and isinstance(item, (int, float))
            )
    return found


def _capacity(leaves, key):
    """``|mu Fn|`` of the force or moment leaf ``key``'s contact: its block's ``coefficient`` and
    its state's ``normal_force`` (``history[k].normal_force``, else the summary's), 0 when either
    is not there."""
    block, state = re.match(r"^((.*?)(?:tangential|rolling)\.)", key).group(1, 2)
    coefficient = leaves.get(block + "coefficient")
    normal = leaves.get(state + "normal_force", leaves.get("normal_force"))
    if not all(isinstance(value, (int, float)) for value in (coefficient, normal)):
        return 0.0
    return abs(coefficient * normal)


def _components(key):
    """A leaf's name with its last list index blanked: the components of one vector."""
    return re.sub(r"\[\d+\]$", "[]", key)


def _family(key):
    """A leaf's name with its list indices blanked: the entries of one profile
    (``stress_intensity.upper[]``, ``critical_slope.trials[].end_measure``) share it."""
    return re.sub(r"\[\d+\]", "[]", key)


def matches(old, new, rtol, floor, key="", scale=None):
    numbers = (int, float)
    if (
        isinstance(old, bool)
        or isinstance(new, bool)
        or not (isinstance(old, numbers) and isinstance(new, numbers))
    ):
        return old == new
    if math.isnan(old) or math.isnan(new):
        return math.isnan(old) and math.isnan(new)
    # round-off on both sides matches whatever the scale (a force that is zero by design: a
    # history's unloaded state, Spence's tangential force)
    if abs(old) < floor and abs(new) < floor:
        return True
    if scale is not None:
        return abs(old - new) <= rtol * scale
    if RELATIVE_ERRORS.search(key):
        return abs(old - new) <= rtol
    return abs(old - new) <= rtol * max(abs(old), abs(new))


def compare(saved, current, rtol, floor, report):
    """Report every difference; returns the number of mismatches."""
    mismatches, diagnostics = 0, 0
    for name in sorted(set(saved) | set(current)):
        if name not in current or name not in saved:
            report(f"{name}: only in the {'saved' if name in saved else 'current'} run")
            mismatches += name in saved
            continue
        old, new = saved[name], current[name]
        worst, compared = 0.0, 0
        scale_of = scales(old)
        for key in sorted(old):
            if key not in new or not matches(
                old[key], new[key], rtol, floor, key, scale_of.get(key)
            ):
                diagnostic = bool(DIAGNOSTICS.search(key))
                difference = (
                    "is missing" if key not in new else f"was {old[key]!r}, now {new[key]!r}"
                )
                report(f"{name}: {key} {difference}" + (" (a diagnostic)" if diagnostic else ""))
                mismatches += not diagnostic
                diagnostics += diagnostic
            else:
                compared += 1
                size = max(abs(old[key]), abs(new[key])) if isinstance(old[key], float) else 0.0
                if (
                    isinstance(new[key], float)
                    and size >= floor
                    and not RELATIVE_ERRORS.search(key)
                    and key not in scale_of
                ):
                    worst = max(worst, abs(old[key] - new[key]) / size)
        added = sorted(set(new) - set(old))
        report(
            f"{name}: {compared} of {len(old)} values match (largest relative difference "
            f"{worst:.1e})"
            + (
                f"; new: {', '.join(sorted({key.split('.')[0].split('[')[0] for key in added}))}"
                if added
                else ""
            )
        )
    if diagnostics:
        report(f"{diagnostics} convergence diagnostics differ (listed, not mismatches)")
    return mismatches
