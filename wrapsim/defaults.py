"""Every numerical tolerance and default of wrapsim, in one place.

Lengths are relative to a surface's mean edge length ``h`` or its length scale
``ell`` (see :attr:`wrapsim.Surface.length_scale`) so that results are
scale-covariant: a mesh scaled by ``s`` gives lengths scaled by ``s``.
"""

from __future__ import annotations

# --- mesh validation -------------------------------------------------------
#: A face is degenerate when its area is below this fraction of h**2.
ZERO_AREA_RTOL = 1e-12
#: Vertices closer than this fraction of the bounding-box diagonal are merged by repair.
MERGE_RTOL = 1e-9
#: How many offending indices an error message lists.
MAX_REPORTED = 5

# --- heat method -----------------------------------------------------------
#: Heat time t = HEAT_TIME_FACTOR * h**2.  Crane et al. (2013) use 1; 2 measured best over the
#: unit spheres and the femur as shipped and subdivided (docs/results.md, benchmarks/bench_heat.py).
HEAT_TIME_FACTOR = 2.0
#: Shift of the Poisson system, L + eps*M, with eps = POISSON_SHIFT / total area.
POISSON_SHIFT = 1e-8
#: The heat right-hand side is scaled so that u starts near this value (float64 max ~1e308),
#: which doubles the range left for the kernel's exp(-d/sqrt(t)) decay.
HEAT_SCALE = 1e250
#: Faces with a corner's heat below this (or not positive) get X from a larger t.
HEAT_FLOOR = 1e-290
#: Each underflow fallback multiplies t by this (the kernel's decay length doubles) ...
HEAT_FALLBACK_GROWTH = 4.0
#: ... at most this many times.
HEAT_MAX_FALLBACKS = 12
#: Default cap on the all-pairs distance matrix, in bytes (refuse above).
DISTANCE_MATRIX_MAX_BYTES = 2 * 1024**3
#: distance_mode="auto" uses the matrix up to this size, the row cache above (4096 vertices:
#: the 2562-vertex ellipsoid builds its matrix in 2 s, a 7266-vertex femur would take 27 s).
DISTANCE_MATRIX_AUTO_BYTES = 64 * 1024**2
#: Default number of distance rows kept by the on-demand row cache.
ROW_CACHE_SIZE = 4096

# --- wrapping solver -------------------------------------------------------
NEWTON_TOL = 1e-8
NEWTON_MAX_ITERATIONS = 100
MARCHING_STEP = 0.2
MARCHING_TOL = 0.05
MARCHING_MAX_ITERATIONS = 200
#: Geodesics shorter than SHORT_GEODESIC[0] mean edge lengths take their tangents and length
#: from the chord P-Q, longer than SHORT_GEODESIC[1] from the distance fields; smoothstep between.
#: A heat field is smoothed over ~sqrt(t) = 1.4 h around its source; (2, 5) measured best on the
#: ellipsoid and the spheres (docs/results.md).
SHORT_GEODESIC = (2.0, 5.0)
#: An endpoint closer to the surface than this fraction of h counts as on the surface.
ON_SURFACE_RTOL = 1e-6

# --- analytic surfaces -------------------------------------------------------
#: A rotation matrix is accepted when max |R^T R - I| is below this (round-off of a float64 product).
ANALYTIC_ROTATION_TOL = 1e-9
#: Newton on the analytic shapes stops when max |f_i| (paper eq. 2, dimensionless) is below this.
#: Length errors are second order in f, rate errors first order: 1e-10 keeps both far below 1e-7.
ANALYTIC_NEWTON_TOL = 1e-10
ANALYTIC_NEWTON_MAX_ITERATIONS = 40
#: Local error per step of the geodesic integrator (Dormand-Prince 5(4)), on positions relative
#: to the shape's length scale and on the unit tangent.  1e-10 gives about 1e-9 global error on the
#: ellipsoid and torus benchmarks (tests/analytic/test_geodesics.py measures it).
ANALYTIC_GEODESIC_TOL = 1e-10
#: An endpoint is inside the shape when its value is below -this (relative to the length scale).
ANALYTIC_INSIDE_RTOL = 1e-12
#: O, I and the centre count as collinear (the shortest side is not unique) below this
#: distance of the centre from the line O-I, relative to the length scale.
ANALYTIC_COLLINEAR_RTOL = 1e-9
#: Cold start by continuation: the initial shift of the segment is cut in at most this many steps ...
ANALYTIC_CONTINUATION_MAX_STEPS = 200
#: ... starting from this many equal steps.
ANALYTIC_CONTINUATION_STEPS = 8
#: On sphere and cylinder (exact geodesics) Newton goes on to this: the rate is first order in f,
#: and the closed-form comparison asks for 1e-12.
ANALYTIC_CLOSED_FORM_NEWTON_TOL = 1e-14
#: First step of a geodesic shot without a previous step size, relative to the length scale
#: (the Dormand-Prince controller corrects it within a step or two).
ANALYTIC_GEODESIC_FIRST_STEP = 0.05
#: A geodesic shot gives up (its residual becomes NaN) after this many accepted steps; the warm
#: ellipsoid and torus shots take 10-40.
ANALYTIC_GEODESIC_MAX_STEPS = 100000
#: Projection onto the ellipsoid: Newton along the gradient stops at a step below this fraction of
#: the length scale (a few ulps) ...
ANALYTIC_PROJECTION_RTOL = 1e-15
#: ... or after this many steps (from a point in the tangent plane it takes 3-5).
ANALYTIC_PROJECTION_MAX_ITERATIONS = 50
#: Newton steps on the analytic shapes are capped at this fraction of the length scale (positions,
#: length) and at this many radians (the turn of the start direction) ...
ANALYTIC_NEWTON_STEP_CAP = 0.5
#: ... and the line search halves a step at most this many times.
ANALYTIC_LINE_SEARCH_HALVINGS = 6
