"""The :class:`Terrain` value: one ground surface plus its soil regions, ready for kernels."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import kernel


def _frozen(array: np.ndarray, dtype: type = np.float64) -> np.ndarray:
    out = np.ascontiguousarray(array, dtype=dtype).copy()
    out.setflags(write=False)
    return out


BOUND_MARGIN = 1.0e-9
"""Added to :meth:`Terrain.height_bound` so that rounding in the surface formulas cannot
reach above it [m]."""


def _profile_rise(params: np.ndarray) -> float:
    """Highest point of a ``PROFILE`` shape (kernel layout) [m]; ``inf`` if unbounded.

    The polyline's highest vertex or segment end (a segment from vertex i runs at slope s_i
    to the next vertex). A fillet alone does not rise above that: over its span the surface
    is one parabola, convex at a concave kink (highest at the span's ends, on the polyline)
    and below both lines at a convex one. Fillets that overlap (or segments that do not
    meet) add up, so then each concave fillet's largest lift, (s_i − s_(i−1))·f_i/8, is
    added to the bound.
    """
    h = kernel.HEADER
    m = int(params[h])
    slope_in = float(params[h + 1])
    if m == 0:
        return 0.0 if slope_in == 0.0 else math.inf
    x, z, slope, fillet = np.asarray(params[h + 2:h + 2 + 4 * m],
                                     dtype=np.float64).reshape(m, 4).T
    if slope_in < 0.0 or slope[-1] > 0.0:
        return math.inf  # climbs without bound before the first or after the last vertex
    ends = z[:-1] + slope[:-1] * (x[1:] - x[:-1])
    top = float(max(np.max(z), np.max(ends, initial=-math.inf)))
    apart = bool(np.all(x[1:] - 0.5 * fillet[1:] >= x[:-1] + 0.5 * fillet[:-1]))
    if apart and np.allclose(ends, z[1:], rtol=0.0, atol=1e-12):
        return top
    jumps = np.diff(np.concatenate([[slope_in], slope]))
    return top + float(np.sum(np.maximum(jumps, 0.0) * fillet)) / 8.0


@dataclass(frozen=True, eq=False)
class Terrain:
    """A ground surface Z = f(X, Y) with soil regions, in the form compiled kernels take.

    Build one with the constructors (:func:`flat`, :func:`slope`, :func:`ditch`, ...) or
    :func:`load_terrain`; the arrays are read-only.

    Attributes
    ----------
    kind : int
        Surface kind code (see :mod:`.kernel`).
    params : ndarray of float64
        Kind parameters [SI], header first.
    grid : ndarray of float64, shape (nx, ny)
        Raster heights [m] (a (1, 1) dummy for analytic kinds).
    grid_meta : ndarray of float64, shape (4,)
        (x0, y0, dx, dy) of the raster [m].
    patches : ndarray of float64, shape (m, 5)
        Soil patches (xmin, xmax, ymin, ymax, soil_index) [m, m, m, m, -]; the last match wins.
    soil_names : tuple of (str or None)
        Soil per index; index 0 is None: the scenario's soil.
    description : str
        One line saying what the surface is, with its dimensions.
    """

    kind: int
    params: np.ndarray
    grid: np.ndarray
    grid_meta: np.ndarray
    patches: np.ndarray = field(default_factory=lambda: _frozen(np.zeros((0, 5))))
    soil_names: tuple[str | None, ...] = (None,)
    description: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", int(self.kind))
        object.__setattr__(self, "params", _frozen(self.params))
        object.__setattr__(self, "grid", _frozen(np.atleast_2d(self.grid)))
        object.__setattr__(self, "grid_meta", _frozen(self.grid_meta))
        object.__setattr__(self, "patches", _frozen(np.reshape(self.patches, (-1, 5))))
        object.__setattr__(self, "soil_names", tuple(self.soil_names))
        if not self.soil_names or self.soil_names[0] is not None:
            raise ValueError("Terrain.soil_names[0] must be None (the scenario's soil)")
        index = self.patches[:, 4]
        if np.any((index != np.round(index)) | (index < 1) | (index >= len(self.soil_names))):
            raise ValueError(f"Terrain.patches soil indices must be integers 1.."
                             f"{len(self.soil_names) - 1}, got {index.tolist()}")

    def kernel_args(self) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        """(kind, params, grid, grid_meta): the trailing arguments of the compiled functions."""
        return self.kind, self.params, self.grid, self.grid_meta

    def with_patches(self, patches: np.ndarray, soil_names: tuple[str | None, ...]) -> Terrain:
        """The same surface with other soil regions (see :attr:`patches`)."""
        return Terrain(self.kind, self.params, self.grid, self.grid_meta, patches, soil_names,
                       self.description)

    def height_bound(self) -> float:
        """A height the surface nowhere reaches [m]: its highest point plus ``BOUND_MARGIN``.

        Exact for every kind from its parameters (no sampling): the base plane's z0 with the
        kind's largest rise (a profile's highest vertex and segment end plus each concave
        fillet's most, jump·f/8; a bump's crest; a washboard's 2A; a raster's highest
        node, bilinear cells lie between their nodes). ``inf`` when the surface rises without
        bound (a tilted base plane, a profile whose outer slope climbs outward). A kernel can
        skip the ray search for a point above it (no penetration there).
        """
        p = self.params
        if p[1] != 0.0 or p[2] != 0.0:
            return math.inf
        rise = 0.0
        if self.kind == kernel.PROFILE:
            rise = _profile_rise(p)
        elif self.kind == kernel.BUMP:
            rise = max(float(p[kernel.HEADER + 2]), 0.0)
        elif self.kind == kernel.WASHBOARD:
            rise = max(2.0 * float(p[kernel.HEADER]), 0.0)
        elif self.kind == kernel.RASTER:
            rise = float(np.max(self.grid))
        return float(p[0]) + rise + BOUND_MARGIN

    def _surface(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
        xb, yb = np.broadcast_arrays(np.asarray(x, dtype=np.float64),
                                     np.asarray(y, dtype=np.float64))
        out = np.empty((xb.size, 4))
        kernel.surface_many(np.ascontiguousarray(xb).ravel(), np.ascontiguousarray(yb).ravel(),
                            *self.kernel_args(), out)
        return out, xb.shape

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Ground height Z [m] at world (x, y) [m] (broadcast together)."""
        out, shape = self._surface(x, y)
        return out[:, 0].reshape(shape)

    def normal(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Upward unit surface normal at world (x, y) [m]; shape (..., 3)."""
        out, shape = self._surface(x, y)
        return out[:, 1:].reshape(*shape, 3)

    def soil_index(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Index into :attr:`soil_names` at world (x, y) [m] (broadcast together); int64."""
        xb, yb = np.broadcast_arrays(np.asarray(x, dtype=np.float64),
                                     np.asarray(y, dtype=np.float64))
        out = np.empty(xb.size, dtype=np.int64)
        kernel.soil_index_many(np.ascontiguousarray(xb).ravel(),
                               np.ascontiguousarray(yb).ravel(), self.patches, out)
        return out.reshape(xb.shape)

    def _rays(self, points: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, tuple]:
        p, u = np.broadcast_arrays(np.asarray(points, dtype=np.float64),
                                   np.asarray(directions, dtype=np.float64))
        if p.shape[-1] != 3:
            raise ValueError(f"points and directions need a last axis of 3, got {p.shape}")
        shape = p.shape[:-1]
        out = np.empty((int(np.prod(shape, dtype=np.int64)), 8))
        kernel.rays_many(np.ascontiguousarray(p).reshape(-1, 3),
                         np.ascontiguousarray(u).reshape(-1, 3), *self.kernel_args(), out)
        return out, shape

    def sinkage_along(self, points: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """Sinkage Δ [m] along each direction (vectorised :func:`.kernel.ray_to_surface`).

        Parameters
        ----------
        points : array_like, shape (..., 3)
            Link points in world coordinates [m].
        directions : array_like, shape (..., 3)
            Link z' axes (unit, pointing up out of the ground face).

        Returns
        -------
        ndarray, shape (...)
            Δ > 0 below the surface; ``kernel.NO_CONTACT`` where no crossing is within reach.
        """
        out, shape = self._rays(points, directions)
        return out[:, 0].reshape(shape)

    def crossings(self, points: np.ndarray, directions: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sinkage [m], crossing points g (..., 3) [m] and surface normals (..., 3) there."""
        out, shape = self._rays(points, directions)
        return (out[:, 0].reshape(shape), out[:, 1:4].reshape(*shape, 3),
                out[:, 4:7].reshape(*shape, 3))
