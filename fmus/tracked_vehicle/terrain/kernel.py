"""Compiled ground-surface functions: height, normal, ray/surface crossing, soil region.

Every formula of the terrain lives here once, as scalar ``@njit(cache=True)`` functions that
other compiled kernels (soil forces, multibody contact) call directly; the vectorised Python
methods of :class:`~fmus.tracked_vehicle.terrain.Terrain` call the same functions in compiled
loops.

Frame: X forward, Y left, Z up [m]. A surface is Z = f(X, Y) described by

``kind``
    int code (``FLAT``, ``PROFILE``, ``BUMP``, ``WASHBOARD``, ``RASTER``);
``params``
    float64[:]: a header shared by every kind, then the kind's own values (layouts below);
``grid``
    float64[nx, ny] heights for ``RASTER`` (a (1, 1) dummy otherwise);
``grid_meta``
    float64[4] = (x0, y0, dx, dy): grid[i, j] is the height at (x0 + i dx, y0 + j dy).

Header (every kind), ``params[0:4]`` = (z0, gx, gy, slope_bound): a base plane
z0 + gx X + gy Y is added to the kind's shape; ``slope_bound`` >= |grad f| everywhere (set by the
constructors) bounds how fast a ray can approach the surface (used for safe steps).

Kind layouts after the header (index 4 on):

``FLAT``
    nothing (the base plane alone: flat ground or a uniform slope).
``PROFILE``
    (m, s_in, then m quadruples (x_i, z_i, s_i, f_i)): a longitudinal polyline through the
    vertices (x_i, z_i), slope s_in before the first and s_i after vertex i, each kink rounded
    by a parabola over |X - x_i| < f_i / 2 (a C1 fillet of horizontal length f_i, which keeps
    the polyline's value outside that interval). Ditches, steps and slope onsets use it.
``BUMP``
    (xc, R, h, rf): a cylindrical bump across the path, circle of radius R centred at
    (xc, h - R), height h <= R (h = R: half-round), joined to the ground by concave fillets of
    radius rf (needed when h = R, where the circle meets the ground vertically).
``WASHBOARD``
    (A, wavelength, xs, xe): shape = A (1 - cos(2 pi (X - xs) / wavelength)) on [xs, xe] with
    xe - xs a whole number of wavelengths, so the corrugation joins the ground with zero slope;
    troughs at ground level, crests 2 A above it.
``RASTER``
    nothing: bilinear interpolation in ``grid``; outside the grid the edge values continue
    (constant extension, zero slope across the border).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

FLAT = 0
PROFILE = 1
BUMP = 2
WASHBOARD = 3
RASTER = 4

HEADER = 4
"""Length of the common parameter header (z0, gx, gy, slope_bound)."""

NO_CONTACT = -1.0e3
"""Sinkage returned by :func:`ray_to_surface` when the ray meets no surface within reach [m]."""

SEARCH_RANGE = 1.0
"""How far along the ray (either way) a crossing is searched for [m]."""

MAX_MARCH_STEP = 0.05
"""Longest march step along the ray when the local Newton step is unusable [m]."""

TOLERANCE = 1.0e-10
"""Convergence tolerance on the vertical gap and on the bracket width [m]."""

MAX_MARCH = 64
MAX_REFINE = 60

# Inlining (Numba-IR level, inline="always"): the surface formulas and the thin public
# wrappers surface_point / ray_to_surface are inlined into their callers, because a plain call
# passes three arrays with reference counting and costs about as much as a flat-ground ray
# (benchmarks/bench_terrain.py: 504 rays 66 -> 31 µs on flat ground). The solver itself,
# ray_crossing, stays one compiled function: inlining it too gives 31 -> 21 µs (flat) and
# 63 -> 47 µs (ISO raster) but adds ~3.5 s of compilation to every caller. It evaluates the
# surface at a single call site so that the inlined surface code exists once (cold compile
# 7.6 -> 2.7 s). Note: numba's cache does not notice edits to called functions; after
# changing this file, clear the __pycache__ of cached callers.


@njit(cache=True, inline="always")
def _fillet(t, f):
    """Parabolic fillet minus the kink, H_f(t) - max(0, t), and its slope; zero for |t| >= f/2."""
    half = 0.5 * f
    if t <= -half or t >= half:
        return 0.0, 0.0
    s = t + half
    if t < 0.0:  # left of the vertex the polyline is the left line, at and after it the right
        return s * s / (2.0 * f), s / f
    return s * s / (2.0 * f) - t, s / f - 1.0


@njit(cache=True, inline="always")
def _profile(x, params):
    # Linear part from the last vertex at or before x (no long sums of hinges: no
    # cancellation), then the fillet of any vertex whose rounding covers x.
    m = int(params[HEADER])
    base = HEADER + 2
    slope_left = params[HEADER + 1]
    z = params[base + 1] + slope_left * (x - params[base])
    dz = slope_left
    for i in range(m):
        xi = params[base + 4 * i]
        if x >= xi:
            z = params[base + 4 * i + 1] + params[base + 4 * i + 2] * (x - xi)
            dz = params[base + 4 * i + 2]
    for i in range(m):
        jump = params[base + 4 * i + 2] - slope_left
        slope_left = params[base + 4 * i + 2]
        v, sv = _fillet(x - params[base + 4 * i], params[base + 4 * i + 3])
        z += jump * v
        dz += jump * sv
    return z, dz


@njit(cache=True, inline="always")
def _bump(x, params):
    xc = params[HEADER]
    r = params[HEADER + 1]
    h = params[HEADER + 2]
    rf = params[HEADER + 3]
    t = abs(x - xc)
    sign = 1.0 if x >= xc else -1.0
    # Fillet circle (radius rf) tangent to the ground and to the bump circle.
    foot = math.sqrt((r + rf) ** 2 - (r + rf - h) ** 2)
    tangent = foot * r / (r + rf)
    if t < tangent:
        root = math.sqrt(r * r - t * t)
        return h - r + root, -sign * t / root
    if t < foot:
        u = t - foot
        root = math.sqrt(rf * rf - u * u)
        return rf - root, sign * u / root
    return 0.0, 0.0


@njit(cache=True, inline="always")
def _washboard(x, params):
    a = params[HEADER]
    wavelength = params[HEADER + 1]
    xs = params[HEADER + 2]
    xe = params[HEADER + 3]
    if x <= xs or x >= xe:
        return 0.0, 0.0
    k = 2.0 * math.pi / wavelength
    phase = k * (x - xs)
    return a * (1.0 - math.cos(phase)), a * k * math.sin(phase)


@njit(cache=True, inline="always")
def _raster(x, y, grid, grid_meta):
    nx = grid.shape[0]
    ny = grid.shape[1]
    u = (x - grid_meta[0]) / grid_meta[2]
    v = (y - grid_meta[1]) / grid_meta[3]
    inside_x = 1.0
    inside_y = 1.0
    if u <= 0.0:
        u = 0.0
        inside_x = 0.0
    elif u >= nx - 1:
        u = nx - 1.0
        inside_x = 0.0
    if v <= 0.0:
        v = 0.0
        inside_y = 0.0
    elif v >= ny - 1:
        v = ny - 1.0
        inside_y = 0.0
    i = min(int(u), nx - 2)
    j = min(int(v), ny - 2)
    tx = u - i
    ty = v - j
    z00 = grid[i, j]
    z10 = grid[i + 1, j]
    z01 = grid[i, j + 1]
    z11 = grid[i + 1, j + 1]
    z = ((1.0 - tx) * (1.0 - ty) * z00 + tx * (1.0 - ty) * z10
         + (1.0 - tx) * ty * z01 + tx * ty * z11)
    dzdx = inside_x * ((1.0 - ty) * (z10 - z00) + ty * (z11 - z01)) / grid_meta[2]
    dzdy = inside_y * ((1.0 - tx) * (z01 - z00) + tx * (z11 - z10)) / grid_meta[3]
    return z, dzdx, dzdy


@njit(cache=True, inline="always")
def height_gradient(x, y, kind, params, grid, grid_meta):
    """Ground height and its gradient at world (x, y).

    Returns
    -------
    (z, dz/dx, dz/dy) : tuple of float
        Height [m] and slopes [-].
    """
    z = params[0] + params[1] * x + params[2] * y
    zx = params[1]
    zy = params[2]
    if kind == PROFILE:
        s, ds = _profile(x, params)
        z += s
        zx += ds
    elif kind == BUMP:
        s, ds = _bump(x, params)
        z += s
        zx += ds
    elif kind == WASHBOARD:
        s, ds = _washboard(x, params)
        z += s
        zx += ds
    elif kind == RASTER:
        s, sx, sy = _raster(x, y, grid, grid_meta)
        z += s
        zx += sx
        zy += sy
    return z, zx, zy


LEVEL_MARGIN = 1.0e-9
"""How far [m] a vertex or fillet must stay outside the span :func:`level_over` is asked
about."""


@njit(cache=True, inline="always")
def level_over(x, half, kind, params):
    """Whether the surface is one horizontal plane over ``x - half <= X <= x + half`` (any Y),
    to the bit: :func:`height_gradient` gives the same height and zero slopes there.

    True on ``FLAT`` ground without a base slope, and on a ``PROFILE`` without one where no
    vertex and no fillet lies within ``half + LEVEL_MARGIN`` of ``x`` and the segment across
    the span is level; False for every other kind (no claim). A solver on such a span works
    on a plane: a ray from a point below it meets it after its vertical gap over the ray's
    vertical component (the soil kernel's bound, :mod:`..soil.link_force`).

    Parameters
    ----------
    x : float
        Centre of the span [m].
    half : float
        Half its length [m], >= 0.
    kind, params
        The terrain, as from :meth:`Terrain.kernel_args`.
    """
    if params[1] != 0.0 or params[2] != 0.0 or not (math.isfinite(x) and half >= 0.0):
        return False
    if kind == FLAT:
        return True
    if kind != PROFILE:
        return False
    m = int(params[HEADER])
    base = HEADER + 2
    slope = params[HEADER + 1]  # before the first vertex
    for i in range(m):
        xi = params[base + 4 * i]
        if abs(xi - x) <= half + 0.5 * params[base + 4 * i + 3] + LEVEL_MARGIN:
            return False
        if xi < x:
            slope = params[base + 4 * i + 2]
    return slope == 0.0


@njit(cache=True, inline="always")
def surface_point(x, y, kind, params, grid, grid_meta):
    """Ground height and upward unit normal at world (x, y).

    Parameters
    ----------
    x, y : float
        World position [m].
    kind, params, grid, grid_meta
        The terrain, as from :meth:`Terrain.kernel_args`.

    Returns
    -------
    (z, nx, ny, nz) : tuple of float
        Height [m]; unit normal, the normalised (-dz/dx, -dz/dy, 1).
    """
    z, zx, zy = height_gradient(x, y, kind, params, grid, grid_meta)
    inv = 1.0 / math.sqrt(zx * zx + zy * zy + 1.0)
    return z, -zx * inv, -zy * inv, inv


@njit(cache=True, inline="always")
def _gap(px, py, pz, ux, uy, uz, s, kind, params, grid, grid_meta):
    """f(s) = Z(p + s u) - (p_z + s u_z), df/ds and the surface slopes at p + s u.

    f is positive while p + s u is below ground.
    """
    z, zx, zy = height_gradient(px + s * ux, py + s * uy, kind, params, grid, grid_meta)
    return z - (pz + s * uz), zx * ux + zy * uy - uz, zx, zy


@njit(cache=True, inline="always")
def _march(a, fa, da, direction, lipschitz, cap):
    """The march's next point from ``a`` [m along the ray], where the gap is ``fa`` [m] and
    its slope ``da`` [-], and the new cap [m] (:func:`ray_crossing`'s method): a Newton step
    when it points the right way and is shorter than the cap (``cap`` or 4 safe steps), else
    the cap, which then doubles (the march accelerates away from p: thin features matter
    less); at least the safe step ``|fa| / lipschitz``; within ``SEARCH_RANGE``."""
    safe = abs(fa) / lipschitz
    limit = max(cap, 4.0 * safe)
    step = limit
    if da != 0.0:
        newton = -fa / da * direction
        if newton > 0.0:
            step = min(newton, limit)
    if step >= limit:
        cap *= 2.0
    step = max(step, safe)
    s = a + direction * step
    if abs(s) > SEARCH_RANGE:
        s = direction * SEARCH_RANGE
    return s, cap


@njit(cache=True)
def ray_crossing(px, py, pz, ux, uy, uz, kind, params, grid, grid_meta):
    """Solve the ray/surface crossing; like :func:`ray_to_surface` plus the evaluation count.

    Method. f(s) = Z(p + s u) - (p_z + s u_z) is positive below ground. Starting at s = 0 the
    search moves towards the surface (up along u when below ground, down when above):
    Newton steps, each at least the safe step |f| / (slope_bound |u_h| + u_z) that cannot
    jump over a crossing, and at most a cap (``MAX_MARCH_STEP`` = 5 cm, or 4 safe steps if
    longer) when Newton points the wrong way or predicts a longer step; the cap doubles after
    each capped step, so a far surface is reached in a few steps. As soon as f changes sign
    the crossing is bracketed and refined by Newton with bisection fallback (bisection when
    Newton leaves the bracket or does not halve the step). On smooth ground this is Newton
    from s = 0 (one step on a plane); at ditch walls, fillets and raster cell borders the
    bracket keeps it convergent. A crossing can only be missed if the ray enters and leaves
    the ground within one step longer than the safe step (a feature thinner than that along
    the ray). At most 1 + ``MAX_MARCH`` + ``MAX_REFINE`` surface evaluations.

    Returns
    -------
    (delta, gx, gy, gz, nx, ny, nz, evaluations) : tuple
        As :func:`ray_to_surface`; ``evaluations`` is the number of surface evaluations used.
    """
    if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(pz)
            and math.isfinite(ux) and math.isfinite(uy) and math.isfinite(uz)):
        nan = math.nan  # a broken pose must not pass as 'not in contact'
        return nan, nan, nan, nan, nan, nan, nan, 0
    norm = math.sqrt(ux * ux + uy * uy + uz * uz)
    if not norm > 0.0 or not uz > 0.0:
        return NO_CONTACT, px, py, pz, 0.0, 0.0, 1.0, 0
    ux /= norm
    uy /= norm
    uz /= norm
    lipschitz = params[3] * math.sqrt(ux * ux + uy * uy) + uz
    # One evaluation site in one loop (the surface code is inlined once: short compile).
    # phase 0: march from s = 0 towards the surface; phase 1: refine inside the bracket.
    phase = 0
    s = 0.0
    direction = 1.0
    cap = MAX_MARCH_STEP
    a = 0.0  # march: last point on p's side of the surface
    fa = 0.0
    lo = 0.0  # refine: bracket ends with f(lo) > 0 > f(hi)
    hi = 0.0
    previous = 0.0
    marches = 0
    refines = 0
    evaluations = 0
    zx = 0.0
    zy = 0.0
    while True:
        f, d, zx, zy = _gap(px, py, pz, ux, uy, uz, s, kind, params, grid, grid_meta)
        evaluations += 1
        if abs(f) <= TOLERANCE:
            break
        if phase == 0:
            if evaluations == 1:
                direction = 1.0 if f > 0.0 else -1.0
                if abs(f) / lipschitz > SEARCH_RANGE:
                    return NO_CONTACT, px, py, pz, 0.0, 0.0, 1.0, evaluations  # out of reach
            elif f * fa < 0.0:
                # Bracketed: refine from here.
                phase = 1
                if fa > 0.0:
                    lo, hi = a, s
                else:
                    lo, hi = s, a
                previous = abs(hi - lo)
            elif abs(s) >= SEARCH_RANGE or marches >= MAX_MARCH:
                return NO_CONTACT, px, py, pz, 0.0, 0.0, 1.0, evaluations
            if phase == 0:
                a = s
                fa = f
                s, cap = _march(a, fa, d, direction, lipschitz, cap)
                marches += 1
                continue
        else:
            if f > 0.0:
                lo = s
            else:
                hi = s
            refines += 1
            if abs(hi - lo) <= TOLERANCE or refines >= MAX_REFINE:
                break
        left = min(lo, hi)
        right = max(lo, hi)
        candidate = s - f / d if d != 0.0 else 0.5 * (lo + hi)
        if not (left < candidate < right) or abs(candidate - s) > 0.5 * previous:
            candidate = 0.5 * (lo + hi)
        previous = abs(candidate - s)
        s = candidate
    inv = 1.0 / math.sqrt(zx * zx + zy * zy + 1.0)
    return s, px + s * ux, py + s * uy, pz + s * uz, -zx * inv, -zy * inv, inv, evaluations


@njit(cache=True, inline="always")
def ray_to_surface(px, py, pz, ux, uy, uz, kind, params, grid, grid_meta):
    """Sinkage along a link's normal axis: where the line p + s u meets the ground.

    Parameters
    ----------
    px, py, pz : float
        The link (or sub-area) point p in world coordinates [m].
    ux, uy, uz : float
        The link's z' axis in world coordinates (unit; normalised here), pointing up out of
        the ground face; ``uz <= 0`` (a link facing away from the ground) gives no contact.
    kind, params, grid, grid_meta
        The terrain, as from :meth:`Terrain.kernel_args`.

    Returns
    -------
    (delta, gx, gy, gz, nx, ny, nz) : tuple of float
        delta [m]: the paper's sinkage z'_g - z'_l (Eq. 8), > 0 when p is below the surface;
        g = p + delta u the crossing [m]; (nx, ny, nz) the upward unit surface normal at g.
        The crossing nearest to p in the direction of the surface is returned; if none lies
        within ``SEARCH_RANGE`` (or uz <= 0) delta = ``NO_CONTACT`` (-1e3) and g = p. A
        non-finite p or u gives NaN everywhere, for the caller to report.
    """
    d, gx, gy, gz, nx, ny, nz, _ = ray_crossing(
        px, py, pz, ux, uy, uz, kind, params, grid, grid_meta
    )
    return d, gx, gy, gz, nx, ny, nz


@njit(cache=True)
def ray_on_level(px, py, pz, ux, uy, uz, z, zx, zy, kind, params):
    """:func:`ray_to_surface` where the surface is level, bit for bit, without its surface
    evaluations; or no answer.

    ``z, zx, zy`` are :func:`height_gradient` at (px, py). This runs :func:`ray_crossing`'s
    own arithmetic (normalisation, march, Newton steps, tolerance test, normal) with that
    height and those slopes at every point of the march, and answers only where that is
    what the solver sees: the march ends by the tolerance test before any bracket, and the
    surface is one level plane (:func:`level_over`, where height and slopes are the same
    bits everywhere) over every X from p to the crossing. Anything else (a bracket to refine,
    no crossing within reach, a march beyond the level span, a ray facing down, a non-finite
    value) gives no answer, for the caller to cast the ray. Returns ``(answered, delta, gx,
    gy, gz, nx, ny, nz)``; ``tests/tracked_vehicle/test_terrain_ray.py`` checks it against
    the ray to the bit.
    """
    no = (False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    if not (math.isfinite(px + py + pz + ux + uy + uz) and math.isfinite(z + zx + zy)):
        return no
    norm = math.sqrt(ux * ux + uy * uy + uz * uz)
    if not norm > 0.0 or not uz > 0.0:
        return no
    ux /= norm
    uy /= norm
    uz /= norm
    lipschitz = params[3] * math.sqrt(ux * ux + uy * uy) + uz
    s = 0.0
    direction = 1.0
    cap = MAX_MARCH_STEP
    fa = 0.0
    marches = 0
    evaluations = 0
    while True:
        f = z - (pz + s * uz)  # _gap on the level plane
        d = zx * ux + zy * uy - uz
        evaluations += 1
        if abs(f) <= TOLERANCE:
            break
        if evaluations == 1:
            direction = 1.0 if f > 0.0 else -1.0
            if abs(f) / lipschitz > SEARCH_RANGE:
                return no
        elif f * fa < 0.0 or abs(s) >= SEARCH_RANGE or marches >= MAX_MARCH:
            return no
        fa = f
        s, cap = _march(s, fa, d, direction, lipschitz, cap)
        marches += 1
    gx = px + s * ux
    half = 0.5 * abs(gx - px)
    if not level_over(0.5 * (px + gx), half, kind, params):
        return no
    inv = 1.0 / math.sqrt(zx * zx + zy * zy + 1.0)
    return True, s, gx, py + s * uy, pz + s * uz, -zx * inv, -zy * inv, inv


@njit(cache=True)
def soil_index_point(x, y, patches):
    """Soil index at world (x, y): 0 (the default soil) unless inside a patch.

    Parameters
    ----------
    x, y : float
        World position [m].
    patches : float64[m, 5]
        Rows (xmin, xmax, ymin, ymax, soil_index); the last matching row wins.

    Returns
    -------
    int
        Index into :attr:`Terrain.soil_names`.
    """
    index = 0
    for k in range(patches.shape[0]):
        if patches[k, 0] <= x <= patches[k, 1] and patches[k, 2] <= y <= patches[k, 3]:
            index = int(patches[k, 4])
    return index


# --- compiled loops behind the vectorised Terrain methods -----------------------------------


@njit(cache=True)
def surface_many(x, y, kind, params, grid, grid_meta, out):
    """Fill out[k] = (z, nx, ny, nz) at (x[k], y[k]); 1-D float64 inputs, out float64[n, 4]."""
    for k in range(x.shape[0]):
        z, nx, ny, nz = surface_point(x[k], y[k], kind, params, grid, grid_meta)
        out[k, 0] = z
        out[k, 1] = nx
        out[k, 2] = ny
        out[k, 3] = nz


@njit(cache=True)
def rays_many(points, directions, kind, params, grid, grid_meta, out):
    """Fill out[k] = ray_crossing(points[k], directions[k]) (8 values) for float64[n, 3] rays."""
    for k in range(points.shape[0]):
        d, gx, gy, gz, nx, ny, nz, evaluations = ray_crossing(
            points[k, 0], points[k, 1], points[k, 2],
            directions[k, 0], directions[k, 1], directions[k, 2],
            kind, params, grid, grid_meta,
        )
        out[k, 0] = d
        out[k, 1] = gx
        out[k, 2] = gy
        out[k, 3] = gz
        out[k, 4] = nx
        out[k, 5] = ny
        out[k, 6] = nz
        out[k, 7] = evaluations


@njit(cache=True)
def soil_index_many(x, y, patches, out):
    """Fill out[k] = soil_index_point(x[k], y[k], patches); out int64[n]."""
    for k in range(x.shape[0]):
        out[k] = soil_index_point(x[k], y[k], patches)


def dummy_grid() -> tuple[np.ndarray, np.ndarray]:
    """The (1, 1) grid and unit grid_meta passed by kinds that use no raster."""
    return np.zeros((1, 1)), np.array([0.0, 0.0, 1.0, 1.0])
