"""Gap functions ``f(x, y)`` between the undeformed bodies (mm).

Plain numpy: each geometry evaluates the initial separation at given points.
Only the shape of ``f`` matters; a constant offset is absorbed by the
approach ``delta``.
"""

import math
from dataclasses import dataclass

import numpy as np

from .profiles import CircularCrown


@dataclass(frozen=True)
class QuadraticGap:
    """``f = (x - x0)^2 / (2 Rx) + (y - y0)^2 / (2 Ry)`` (paper, Results).

    ``Rx``, ``Ry`` are the relative radii of curvature of the two bodies,
    ``1/R = 1/R_1 + 1/R_2``, in mm; ``math.inf`` means flat in that direction.
    """

    radius_x: float
    radius_y: float
    origin_x: float = 0.0
    origin_y: float = 0.0

    @property
    def curvature_x(self):
        """``1 / (2 Rx)``, 1/mm."""
        return 0.0 if math.isinf(self.radius_x) else 0.5 / self.radius_x

    @property
    def curvature_y(self):
        """``1 / (2 Ry)``, 1/mm."""
        return 0.0 if math.isinf(self.radius_y) else 0.5 / self.radius_y

    def gap(self, x, y):
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        return (
            self.curvature_x * (x - self.origin_x) ** 2
            + self.curvature_y * (y - self.origin_y) ** 2
        )


@dataclass(frozen=True)
class FiniteCylinderGap:
    """A roller of length ``2l`` along y with flat (sharp) ends at ``y = +-l``.

    ``f = (x - x0)^2 / (2 R(y)) + P(y) + slope * y`` on ``|y| <= l``:

    * ``R(y)`` is the relative radius across the contact line: ``radius`` (the roller's), or for
      a conical roller varying linearly from ``radius`` at ``y = -l`` to ``end_radius`` at
      ``y = +l`` (Fig. 12; the curvature across the contact line of the cone is taken as
      ``1/R(y)``, the small-angle form); on a raceway (``raceway_radius``, signed: > 0 for an
      inner raceway, convex, < 0 for an outer one, concave) ``1/R = 1/R_roller + 1/raceway_radius``;
    * ``P(y)`` is the crown profile's drop (:mod:`contactpetsc.profiles`): ``profile``, or when it
      is None the circular crown ``y^2 / (2 crown_radius)`` (Fig. 6b-c; negative is a hollow
      crown, ``inf`` none);
    * ``slope`` tilts the axis against the half-space (Figs. 10-11): the end
      at ``y = -l`` is the deeper one for ``slope > 0``.

    The blanket must cover exactly the footprint ``|y| <= l`` (no patch where
    the gap is undefined), so its y-edges are the roller's physical edges.
    """

    radius: float
    length: float
    crown_radius: float = math.inf
    slope: float = 0.0
    end_radius: float = None
    origin_x: float = 0.0
    profile: object = None
    raceway_radius: float = math.inf
    physical_edges_y = True

    @property
    def half_length(self):
        return 0.5 * self.length

    @property
    def crown(self):
        """The profile whose drop ``P(y)`` the gap adds."""
        if self.profile is not None:
            return self.profile
        return CircularCrown(self.crown_radius, self.half_length)

    def roller_radius_at(self, y):
        """The roller's own radius at ``y`` (mm)."""
        if self.end_radius is None:
            return np.full(np.shape(y), self.radius, dtype=float)
        fraction = (np.asarray(y, dtype=float) + self.half_length) / self.length
        return self.radius + (self.end_radius - self.radius) * fraction

    def radius_at(self, y):
        """The relative radius across the contact line at ``y``, the raceway's curvature added
        (mm)."""
        roller = self.roller_radius_at(y)
        if math.isinf(self.raceway_radius):
            return roller
        return 1.0 / (1.0 / roller + 1.0 / self.raceway_radius)

    def gap(self, x, y):
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        return (
            (x - self.origin_x) ** 2 / (2.0 * self.radius_at(y))
            + self.crown.drop(y)
            + (self.slope * y)
        )

    def hertz_equivalent(self):
        """``(QuadraticGap, offset)`` with ``gap = quadratic.gap + offset`` when this roller's gap
        is an elliptic paraboloid (a circular crown of positive radius, no cone), else None.

        The tilt moves the ellipse's centre along the axis: ``y0 = -slope Rc``, with
        ``offset = -slope^2 Rc / 2``.  Whether the contact stays clear of the ends is the
        caller's to check.
        """
        if self.profile is not None or self.end_radius is not None:
            return None
        if not (math.isfinite(self.crown_radius) and self.crown_radius > 0):
            return None
        centre = -self.slope * self.crown_radius
        quadratic = QuadraticGap(
            float(self.radius_at(0.0)), self.crown_radius, self.origin_x, centre
        )
        return quadratic, -0.5 * self.slope**2 * self.crown_radius


@dataclass(frozen=True)
class FlatPunchGap:
    """A rigid flat rectangular punch whose face is the whole blanket: ``f = 0``.

    Its four sides are sharp edges (the blanket's edges are the body's), and
    along y it has the flat ends ``y = +-l`` of a roller, so the singular
    edge elements apply: the plane-strain limit of a long punch is the
    closed-form flat-punch pressure ``P' / (pi sqrt(l^2 - y^2))``.
    """

    length: float
    physical_edges_x = True
    physical_edges_y = True

    @property
    def half_length(self):
        return 0.5 * self.length

    def gap(self, x, y):
        return np.zeros(np.broadcast(np.asarray(x, dtype=float), np.asarray(y, dtype=float)).shape)


@dataclass(frozen=True)
class SinusoidGap:
    """``f = amplitude (1 - cos(2 pi x / wavelength_x) cos(2 pi y / wavelength_y))``: a surface
    ``h = amplitude cos cos`` whose crests touch first (issue 29; Westergaard's wavy surface with
    ``wavelength_y = inf``, Johnson, Greenwood and Higginson's with both finite).  On a periodic
    blanket each size must be a whole number of wavelengths."""

    amplitude: float
    wavelength_x: float
    wavelength_y: float = math.inf

    def gap(self, x, y):
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        along_x = np.cos(2.0 * math.pi * x / self.wavelength_x)
        if math.isinf(self.wavelength_y):
            along_y = np.ones(np.shape(y))
        else:
            along_y = np.cos(2.0 * math.pi * y / self.wavelength_y)
        return self.amplitude * (1.0 - along_x * along_y)


@dataclass(frozen=True)
class HeightMapGap:
    """A gap given as values at the patch centres of the blanket, times ``scale``.

    ``values`` has shape ``(nx, ny)`` (axis 0 along x); it is read from a
    file by the scene and its shape is checked against the blanket there.
    A ``.npy`` file is a read-only memory map: each rank reads only the
    blocks it asks for, so that no rank holds the whole map.
    """

    values: np.ndarray
    scale: float = 1.0


@dataclass(frozen=True)
class SelfAffineGap:
    """A generated self-affine surface (:mod:`contactpetsc.surfaces`) pressed on a flat: the gap
    is ``max(h) - h``, first contact at the highest peak.  Its heights are made on the blanket's
    rows of each rank when the gap is asked for (collective), the last ones kept and handed out
    read-only (one array of the local rows, not a copy per caller: 8 bytes a patch)."""

    surface: object

    def gap_rows(self, layout, comm):
        """The gap on ``layout``'s rows. Collective on ``comm``."""
        key = (self, layout.grid, layout.rank, layout.size)
        if _GENERATED.get("key") != key:
            from .surfaces import generate

            heights = generate(self.surface, layout.grid, comm)
            top = comm.allreduce(float(np.max(heights, initial=-np.inf)), op=_max_op())
            _GENERATED.clear()
            gap = np.subtract(top, heights, out=heights)
            gap.flags.writeable = False
            _GENERATED.update(key=key, gap=gap)
        return _GENERATED["gap"]


# the last generated surface's gap (SelfAffineGap.gap_rows)
_GENERATED = {}


def _max_op():
    from mpi4py import MPI

    return MPI.MAX


def gap_on_block(geometry, grid, rows, columns):
    """The initial gap on the patches ``[rows, columns]`` (two slices) of ``grid``. Not
    collective."""
    if isinstance(geometry, HeightMapGap):
        return geometry.scale * np.asarray(geometry.values[rows, columns], dtype=float)
    return geometry.gap(grid.x[rows][:, None], grid.y[columns][None, :])


def gap_on_layout(geometry, layout, comm=None):
    """The initial gap on the rows of ``layout``, shape ``layout.local_shape``. Not collective,
    except for a generated surface (collective on ``comm``, which it needs on several ranks)."""
    if isinstance(geometry, SelfAffineGap):
        if comm is None:
            if layout.size != 1:
                raise ValueError("a generated surface is made collectively: pass its comm")
            from mpi4py import MPI

            comm = MPI.COMM_SELF
        return geometry.gap_rows(layout, comm)
    return gap_on_block(geometry, layout.grid, layout.rows, slice(None))
