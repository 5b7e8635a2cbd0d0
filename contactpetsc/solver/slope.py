"""The critical slope of a misaligned roller (paper, "Misaligned cylinder", Figs. 10-11).

Tilting the roller's axis by a slope ``theta`` (``f = ... + theta y``)
unloads the end ``y = +l``.  At the critical slope ``theta_0`` that end's
``p'`` (its stress intensity factor) reaches zero; beyond it the contact
recedes from that end.  ``theta_0`` is found by solving the scene at trial
slopes: below ``theta_0`` the end's load measure is positive and smooth in
``theta``, so secant steps through the two largest such slopes converge
fast; a trial at which the end is out of contact bounds ``theta_0`` from
above, and a secant step outside the bracket is replaced by bisection.  The
search stops when the bracket is narrower than ``rtol * theta_0``.

The end's load measure is the integral along the end of its stress
intensity factor (singular edge elements, MPa mm^1.5) or of the end
patches' pressure (constant elements, N/mm).
"""

import dataclasses
import math

import numpy as np

from ..errors import ConvergenceError
from ..summary import CriticalSlope, SlopeTrial

MAX_TRIALS = 40


def end_measure(result):
    """``(measure, in_contact, extent)`` of the end ``y = +l``. Collective (uses the summary)."""
    grid = result.grid
    intensity = result.summary.stress_intensity
    if intensity is not None:
        measure = float(np.sum(intensity.upper) * grid.patch_size_x)
    else:
        column = result.pressure[:, -1] * grid.sides_x[result.layout.rows]
        measure = result.comm.allreduce(float(np.sum(column)))
    touching = result.comm.allreduce(int(np.count_nonzero(result.contact[:, -1])))
    boundary_y = result.grid.y_edges[-1]
    columns = np.flatnonzero(result.comm.allreduce(result.contact.any(axis=0).astype(int)) > 0)
    extent = float(grid.y_edges[columns[-1] + 1]) if columns.size else -math.inf
    return measure, touching > 0 and measure > 0.0, boundary_y - extent


def critical_slope(scene, comm, solve_at, rtol=1e-3, progress=None):
    """Find ``theta_0`` for ``scene``'s roller. Collective.

    Parameters
    ----------
    solve_at : callable
        ``solve_at(scene) -> Result`` for a scene with another slope.
    progress : callable, optional
        Called with a line of text after each trial (on every rank).

    Returns
    -------
    CriticalSlope
        ``value`` (``theta_0``, positive: the end ``y = +l`` unloads for
        positive slopes, ``y = -l`` symmetrically for negative ones),
        ``bracket``, ``trials``.
    """
    search = _SlopeSearch(scene, solve_at, progress)
    start = search.trial(0.0)
    if start is None:
        raise ConvergenceError(
            "critical slope: the aligned roller's end y = +l is not in contact, so no tilt is "
            "needed to unload it (analysis.critical_slope)",
            [],
        )
    below = [(0.0, start)]
    above = math.inf
    # first guess: the tilt that lifts the end by the aligned approach
    theta = abs(scene.geometry.slope) or search.trials[0].approach / scene.geometry.half_length
    for _ in range(MAX_TRIALS):
        measure = search.trial(theta)
        if measure is None:
            above = min(above, theta)
        else:
            below.append((theta, measure))
            below.sort()
        low = below[-1][0]
        if math.isfinite(above) and above - low <= rtol * above:
            return search.report(low, above, rtol)
        theta = _next_slope(below, above, rtol)
    raise ConvergenceError(
        f"critical slope: no bracket narrower than rtol = {rtol:g} after {MAX_TRIALS} trials (last "
        f"bracket [{below[-1][0]:.6g}, {above:.6g}])",
        [],
    )


def _next_slope(below, above, rtol):
    """The next trial: a secant step through the two largest loaded slopes, kept inside the
    bracket."""
    low = below[-1][0]
    if len(below) >= 2:
        (t1, m1), (t2, m2) = below[-2], below[-1]
        proposal = t2 - m2 * (t2 - t1) / (m2 - m1) if m2 != m1 else math.inf
    else:
        proposal = math.inf
    if not math.isfinite(proposal) or proposal <= low:
        proposal = 2.0 * low if not math.isfinite(above) else 0.5 * (low + above)
    if math.isfinite(above) and not low < proposal < above:
        proposal = 0.5 * (low + above)
    elif proposal - low < rtol * low:
        # the secant has settled: confirm with a trial just beyond it
        proposal = low * (1.0 + rtol)
    return proposal


class _SlopeSearch:
    """The trials of one search: each solves the tilted scene and records the end's state."""

    def __init__(self, scene, solve_at, progress):
        self.scene, self.solve_at, self.progress = scene, solve_at, progress
        self.trials = []

    def trial(self, theta):
        """The end's load measure at slope ``theta``, or None when the end is out of contact.
        Collective."""
        tilted = dataclasses.replace(
            self.scene, geometry=dataclasses.replace(self.scene.geometry, slope=theta)
        )
        result = self.solve_at(tilted)
        measure, touching, recession = end_measure(result)
        self.trials.append(
            SlopeTrial(
                slope=theta,
                end_measure=measure,
                end_in_contact=touching,
                recession=recession,
                approach=result.approach,
            )
        )
        if self.progress is not None:
            state = (
                f"end load measure {measure:.6g}"
                if touching
                else f"end unloaded (contact ends {recession:.4g} mm from it)"
            )
            self.progress(
                f"  critical slope: trial {len(self.trials):2d}  slope {theta:.6g}  {state}"
            )
        return measure if touching else None

    def report(self, low, above, rtol):
        return CriticalSlope(
            value=0.5 * (low + above),
            bracket=[low, above],
            rtol=rtol,
            trials=list(self.trials),
            unloaded_end="y = +l for slope > 0 (y = -l for slope < 0)",
            end_measure="integral of K along the end (MPa mm^1.5)"
            if self.scene.singular_edges
            else "integral of the end patches' pressure along the end (N/mm)",
        )
