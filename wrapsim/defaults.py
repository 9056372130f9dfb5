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
#: An edge is convex when the neighbour's far corner is at most this fraction of h above the face's
#: plane (round-off of the plane test on unit-size meshes is ~1e-15; 1e-9 leaves room for coordinates
#: read from float32 files).
CONVEX_EDGE_RTOL = 1e-9
#: File suffixes whose readers return every triangle's corners separately (STL has no shared
#: vertices): exactly coincident vertices are welded on load, and reported.
WELD_SUFFIXES = (".stl",)

#: A surface point's barycentric coordinates may be this far below 0 (round-off of a projection) ...
BARY_NEGATIVE_TOL = 1e-12
#: ... and sum to 1 within this.
BARY_SUM_TOL = 1e-9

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
#: The guarded (numpy) path rescales face gradients by their largest entry before squaring when that
#: entry reaches this (its square would overflow float64, max ~1e308); the compiled pass always
#: divides each field by its largest value instead.
HEAT_GRADIENT_RESCALE = 1e150
#: A squared face-gradient norm at or below this (float64's normal range ends near 1e-308, with
#: margin for the rescaling) has no usable direction: the guarded path takes over.
HEAT_GRADIENT_NORM2_FLOOR = 1e-280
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
#: A precomputation estimated to take longer than this (seconds) says so on one line of stderr.
BUILD_NOTICE_SECONDS = 1.0
#: Columns per batched heat solve (distance table) keep the (3m, k) gradient block under this
#: many bytes: 64 MiB holds 273 columns on the 2562-vertex ellipsoid and stays cache-friendly.
DISTANCE_BATCH_BYTES = 64 * 1024**2

# --- wrapping solver (mesh) -----------------------------------------------
#: Newton stops when |f| (paper eq. 2, dimensionless) is below this ...
NEWTON_TOL = 1e-8
#: ... and gives up after this many iterations.
NEWTON_MAX_ITERATIONS = 100
#: Newton stuck at a kink of the piecewise-smooth residual (no descent along the Newton
#: direction on either side of the edge) accepts the point when |f| is below this: f holds sines of
#: angles, and a kink of 0.01 rad changes the length by ~l * 5e-5 (relative).  Measured stalls on the
#: shipped bones: |f| 0.002-0.008 where Newton used to report newton_failed.
NEWTON_STALL_TOL = 1e-2
#: Below this tolerance |f| is round-off (the residual is a product of unit vectors).
NEWTON_MIN_TOL = 1e-14
#: Backtracking halves the Newton step at most this many times.
NEWTON_MAX_BACKTRACKS = 8
#: Armijo constant of the backtracking line search on |f| (sufficient decrease).
NEWTON_ARMIJO = 1e-4
#: A Newton step moves a point at most this fraction of the surface's length scale.
NEWTON_MAX_STEP = 0.5
#: After a failed line search the Jacobian is re-taken this fraction of an edge along the step
#: (just across the kink of the piecewise-smooth residual).
NEWTON_KINK_PROBE = 0.1
#: Marching step k, tolerance on |e| and iteration limit (paper §2.3; k = 0.2 as in Table 1).
MARCHING_STEP = 0.2
MARCHING_TOL = 0.05
MARCHING_MAX_ITERATIONS = 200
#: A walk crossing more edges than this in one step was an absurd step; it stops there.
WALK_MAX_CROSSINGS = 10_000
#: The silhouette start checks this many of its shortest candidate pairs for visibility.
SILHOUETTE_MAX_CHECKS = 16
#: ... and returns at most this many distinct starts.
SILHOUETTE_STARTS = 3
#: Cold solves on non-convex meshes also start from this many global-stage candidates (pulled taut;
#: the shortest bounds the answer; from a taut start, which is tangent to the flat faces, Newton on the
#: interpolated normals converged in under half of the femur cases, the silhouette start in 80 %).
GLOBAL_STARTS = 1
#: A cold solve keeps Newton's path unless it is longer than the taut global-stage path by more than
#: this fraction (then the taut path is the answer; 0.4 of issue 9's 0.5 % allowance over the bound,
#: which the taut path never exceeds), and stops trying starts once one verifies within it ...
COLD_TAUT_RTOL = 2e-3
#: ... or once this many starts were settled (with a taut path in hand).
COLD_MAX_STARTS = 4
#: A path has at most this many contact segments (over all obstacles).
MAX_CONTACTS = 8
#: Settling a chain (Newton, then lift-off / touch-down) changes its topology at most this often.
MAX_TOPOLOGY_CHANGES = 12
#: A failed warm step is retried from the warm start's endpoints in 2, 4, ... up to this many sub-steps.
WARM_MAX_SUBSTEPS = 16
#: A warm path longer than |O - I| by more than this fraction is compared with a grazing chain ...
WARM_SHORTCUT_RTOL = 1e-3
#: ... when the segment O-I enters the obstacle by at most this many mean edge lengths.
WARM_SHORTCUT_DEPTH = 1.5
#: A warm step (or sub-step) follows its branch only if |L - L_prev| <= (|dO| + |dI|) (1 + this) + ...
#: (a locally shortest path's length is 1-Lipschitz in its endpoints, dL = -e_O.dO + e_I.dI; 1 %
#: leaves room for the stalls at kinks, which change the length by ~l theta**2 / 2) ...
WARM_LIPSCHITZ_RTOL = 1e-2
#: ... + this fraction of L (round-off of the length sums and the heat-interpolated geodesic).
WARM_LIPSCHITZ_LTOL = 1e-7
#: The grazing-chain probe of a warm step runs only while the followed path is within this many
#: step bounds (|dO| + |dI|) of |O - I|: a switch from further away would be a jump in length.
WARM_SHORTCUT_STEPS = 1.0
#: A followed (warm) chain stuck at a kink of the piecewise-smooth residual is accepted up to this |f|
#: (NEWTON_STALL_TOL for cold solves): a kink of angle theta leaves the path longer than the taut one by
#: about l theta**2 / 8 (1e-4 l at 0.03), and a warm step must also continue the length (WARM_LIPSCHITZ_*).
#: Measured stalls of followed grazing contacts over the bones' ridges: |f| 0.010-0.017.
WARM_STALL_TOL = 3e-2
#: Verification: relative slack for round-off (geodesic >= chord, length >= |O - I|, bary >= 0).
VERIFY_RTOL = 1e-9
#: A free segment tangent to the interpolated surface may dip into the flat faces by this many
#: times the local sagitta l theta / 8 of the crossed faces (wrapsim/wrap/verify.py) ...
FREE_SEGMENT_DIP = 1.0
#: ... or this fraction of the mean edge length, whichever is larger (measured tangent dips on
#: the shipped bones: below 0.07 h; tests/invariants counts points inside beyond max(0.1 h, 1.5 s)).
FREE_SEGMENT_DIP_FLOOR = 0.08
#: Lift-off test: a contact with a geodesic longer than this many mean edges is kept when the
#: straight bypass of it crosses its surface at all (it wraps too far to be a tangent dip).
LIFT_OFF_PROBE = 4.0
#: A touch-down contact starts at the deepest of this many samples of the free segment.
TOUCH_DOWN_SAMPLES = 17
#: Depth samples per inside stretch of a free segment between two face crossings.
FREE_SEGMENT_SAMPLES = 9
#: Segment tests clip to the bounding sphere enlarged by this fraction (and one mean edge).
BOUNDS_MARGIN = 1e-6
#: Random cases: endpoints in the shell between these radii, in units of the bounding radius R.
CASE_SHELL = (1.2, 3.0)
#: random_cases gives up after this many drawn pairs.
CASE_MAX_DRAWS = 1_000_000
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
#: An endpoint is inside or on the shape when its value is below this (relative to the length scale);
#: on the surface its free segment would have no direction.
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
#: Continuation: the grazing shift is bracketed up to this many length scales (beyond, no start) ...
ANALYTIC_CONTINUATION_MAX_SHIFT = 1e6
#: ... and bisected this many times (2**-60 of the bracket: round-off) ...
ANALYTIC_CONTINUATION_BISECTIONS = 60
#: ... a shift below this fraction of the length scale is taken as 0 ...
ANALYTIC_CONTINUATION_SNAP_RTOL = 1e-12
#: ... and after a step Newton solved in at most this many iterations the next is this much longer.
ANALYTIC_CONTINUATION_EASY_ITERATIONS = 4
ANALYTIC_CONTINUATION_GROWTH = 1.5

# --- global stage and strip geodesics (wrapsim/geometry/strip_geodesic.py, wrapsim/wrap/global_stage.py)
#: Barycentric coordinates may be this far below 0 (or their sum this far from 1): round-off of a
#: point computed on an edge; below it a coordinate counts as 0 (the point is on the edge).
BARY_TOL = 1e-12
#: Two unfolded points closer than this fraction of the first edge are the same funnel point.
STRIP_POINT_RTOL = 1e-12
#: A bend vertex is re-routed when the angle on the path's other side is below pi - this (radians):
#: acos round-off of the wedge angles is ~1e-8, far below any angle deficit that matters.
STRIP_ANGLE_TOL = 1e-9
#: At most this many re-routes per query (each strictly shortens the path; bones need < 20).
STRIP_MAX_REROUTES = 200
#: Steiner points per mesh edge in the global stage's graph, at most (3 on the femur, 2 on the pelvis;
#: the graph length exceeds the polyhedral shortest path by O(h / (k + 1)) per contact).
GLOBAL_EDGE_POINTS = 3
#: ... unless that would make more than this many edge points in all (then fewer per edge, >= 1):
#: the query time grows with the node count (search and contour moves).
GLOBAL_EDGE_POINT_BUDGET = 4500
#: Segment-versus-face tests work on at most this many (segment, face) pairs at a time (memory).
GLOBAL_CHUNK_ELEMENTS = 2_000_000
#: A face "faces" a viewer when the viewer is above its plane by more than -this fraction of h
#: (round-off for viewers in the plane of a face, e.g. a bridge along a flat region).
GLOBAL_FACING_RTOL = 1e-9
#: A segment from a surface node is tested from this fraction of h along it (so the node's own faces
#: count only if the segment enters the solid there).
GLOBAL_SEGMENT_SHIFT_RTOL = 1e-6
#: The global stage returns at most this many candidates ...
GLOBAL_CANDIDATES = 4
#: ... each at most this fraction longer than the shortest ...
GLOBAL_MAX_EXCESS = 0.15
#: ... and distinct: fewer than GLOBAL_MAX_OVERLAP of its nodes within GLOBAL_SEPARATION_RTOL h
#: of an earlier candidate's nodes; at most GLOBAL_MAX_TRIES via-nodes are tried.
GLOBAL_SEPARATION_RTOL = 3.0
GLOBAL_MAX_OVERLAP = 0.5
GLOBAL_MAX_TRIES = 40
#: Ray direction of the global stage's parity inside test (generic: no mesh edge is parallel to it).
GLOBAL_RAY_DIRECTION = (0.28209479177387814, 0.5772156649015329, 0.7663096393296225)
#: The global stage first tests the free moves from O (and to I) to the GLOBAL_FIRST_MOVES nodes x with the
#: smallest |O - x| + |x - I|, for an upper bound on the shortest path that prunes the rest.
GLOBAL_FIRST_MOVES = 48
#: polish (the graph path pulled taut along its edges): at most this many projected Newton steps
#: (the length is convex in the edge parameters; 3-10 steps measured on the bones), ...
GLOBAL_POLISH_ITERATIONS = 50
#: ... stopped at this relative change of the length (1e-9 of a metre-long cable: far below any
#: length tolerance) ...
GLOBAL_POLISH_RTOL = 1e-9
#: ... and a blocked free move halves the step back to the graph path at most this many times.
GLOBAL_POLISH_HALVINGS = 6

# --- several obstacles, meshes and analytic shapes mixed (wrapsim/wrap/multi.py) -------------------
#: Block Gauss-Seidel over the obstacle groups stops when, at every group's first entry and last exit,
#: the unit direction to the neighbouring contact point changed by less than this in a sweep (with the
#: same groups in contact).  Those directions are what the groups' residuals (paper eq. 2, sines)
#: see: 1e-10 matches ANALYTIC_NEWTON_TOL, which keeps length errors (second order) and rate errors
#: (first order) far below 1e-7.
MULTI_TOL = 1e-10
#: ... at most this many (forward) sweeps.
MULTI_MAX_SWEEPS = 200
#: Anderson acceleration of the sweeps mixes this many recent sweeps (0: plain Gauss-Seidel).
#: Measured on the two-obstacle OpenSim scenes: 11 sweeps median plain, 6-7 with depth 2-6.
MULTI_ANDERSON_DEPTH = 4
#: Its least-squares problem is solved by the normal equations with this fraction of their trace added
#: to the diagonal (columns of recent residual changes become nearly parallel as the sweeps converge).
MULTI_ANDERSON_REGULARIZATION = 1e-12
#: A start whose contact pattern (which groups touch) changes more often than this is given up:
#: the sweeps toggle a contact that lifts off onto a straight piece entering its obstacle, where a
#: warm branch ends (measured: the toggle goes on for all MULTI_MAX_SWEEPS otherwise).
MULTI_MAX_PATTERN_CHANGES = 8
#: A cold start on another side replaces the first one when shorter by more than this fraction.
MULTI_SHORTER_RTOL = 1e-9
#: A shape's other side gets a whole cold start only when, over the span the first start's solve saw,
#: the shape alone wrapped on that side is at most this fraction longer than the first start's part ...
MULTI_SIDE_SCREEN_RTOL = 0.05
#: ... and that start stops after this many sweeps (a side that does not exist for the chain makes the
#: sweeps wander; measured: the two-sphere scene's long ways ran all MULTI_MAX_SWEEPS without settling).
MULTI_SIDE_MAX_SWEEPS = 40
#: A warm step whose length changed by more than the endpoints moved (plus this fraction of that and
#: of the length: the analytic parts are exact to ~1e-10, mesh parts carry the heat method's error,
#: under 1 % of a geodesic's change) has left its branch ...
MULTI_JUMP_RTOL = 1e-6
#: ... and is retried from the warm start's endpoints in 2, 4, ... up to this many sub-steps
#: before the jump is reported (side_switch).
MULTI_WARM_MAX_SUBSTEPS = 8
#: A free segment may reach this far below an analytic shape's surface (relative to its length
#: scale, in the implicit value's unit): its tangent end sits on the surface to round-off and
#: Newton's tolerance tilts it by ~1e-10 rad, which dips ~1e-20 of the scale.
MULTI_SHAPE_CLEAR_RTOL = 1e-9

# --- environment (wrapsim/Wrap-v0) -------------------------------------------
#: The workspace is the ball of this many bounding radii around the obstacle; random starts
#: lie within 3 radii (wrapsim.wrap.cases.OUTER), so an agent has one radius of room beyond them.
ENV_WORKSPACE_RADII = 4.0
#: A step that would leave the workspace stops this fraction of its radius inside the boundary.
ENV_WORKSPACE_MARGIN = 0.999
#: Random starts redrawn at most this many times until the cold solve converges.
ENV_START_DRAWS = 100
#: The default target length L0 (1 + A sin(2 pi t / period)): relative amplitude A ...
ENV_TARGET_AMPLITUDE = 0.05
#: ... and period in seconds (1 Hz, the observation's phase uses the same period).
ENV_TARGET_PERIOD = 1.0
#: The analytic reference solves with this geodesic integrator tolerance: on the paper's three
#: motions it moves the reference length by < 1e-10 m (1e-7 of the mesh's own length error on the
#: 2562-vertex ellipsoid) and takes 0.64x the time of the default 1e-10 (benchmarks/bench_env.py).
ENV_REFERENCE_GEODESIC_TOL = 1e-8

# --- point location (wrapsim/mesh/locate.py) ----------------------------------
#: Faces per leaf of the locator's bounding-box hierarchy.  Results are exact for any value; it only
#: trades box tests against triangle tests (benchmarks/bench_locate.py).
LOCATE_LEAF_FACES = 4
#: Segment queries grow every box by this fraction of the mesh's extent, so that round-off of the
#: slab test (~1e-16 relative) cannot drop a face that Moller-Trumbore, with closed bounds, counts.
LOCATE_BOX_PAD_RTOL = 1e-9

# --- coordinator: endpoints and the analytic Newton's round-off floor ---
#: Cable endpoints further than this from the world origin (m) are refused: a million kilometres is
#: no musculoskeletal scene, and beyond ~1e150 squared distances overflow.
MAX_COORDINATE = 1e9
#: Newton on an analytic shape squares |f| per step near a root; a step that keeps more than this
#: fraction of |f|^2 while max |f| is within the user's tolerance is at round-off: it stops there.
ANALYTIC_NEWTON_ROUNDOFF_RATIO = 0.25
#: A cold analytic solve without hint also tries the other sides (wrapsim.analytic.solver): one wins
#: only when shorter by more than this (the same path found from two sides differs by round-off) ...
ANALYTIC_SIDE_RTOL = 1e-9
#: ... and a side is given up when its continuation needs more than this many Newton iterations in all
#: (the sides that won on 600 random ellipsoid cases took 12-30; the slow ones, up to 2.7 s, thousands).
ANALYTIC_OTHER_SIDE_ITERATIONS = 60
#: A convex mesh stands for a smooth shape (the paper's model: Marching first, heat-method lengths)
#: only if no two neighbouring faces turn by more than this (radians; 30 degrees: the icospheres turn
#: by 2-11 degrees, a box or a capped cylinder by 90).
SMOOTH_TURNING_ANGLE = 0.5235987755982988


# --- lipschitz ---------------------------------------------------------------------------------
#: Warm steps on a non-convex mesh watch for a shorter branch every step (wrapsim/wrap/solver.py,
#: ``_Solver._watch``): the shortest graph path from the moving endpoint to the other one's graph
#: distance field tests its free moves in order of total length, this many at a time (the first
#: clear one is the answer; one to a few tests on the shipped bones).
WATCH_MOVE_CHUNK = 8
#: A followed branch longer than the graph bound by more than this fraction of the step (|dO| + |dI|)
#: ... (a shortest path's length is 1-Lipschitz, so a switch made while the two lengths differ by
#: less than the step's slack is continuous; tests/invariants allow 2 % of the step) ...
WATCH_STEP_RTOL = 1e-2
#: ... plus this fraction of its length (round-off) is left for the graph path pulled taut.
WATCH_LENGTH_RTOL = 1e-7
#: The distance field of an endpoint is rebuilt once that endpoint has moved from where it was
#: computed by more than this share of the allowed lag (the bound then adds the displacement).
WATCH_FIELD_SHARE = 0.25
#: A cold solve also pulls taut this many local variants of the shortest graph path (paths through
#: the nodes of least d_O + d_I off it, wrapsim/wrap/global_stage.py) and keeps the shortest: the
#: Steiner zigzag can rank the taut-shortest path below another (pelvis: 1.6 % over the bound) ...
GLOBAL_VARIANTS = 8
#: ... among the nodes within this fraction of the shortest graph path's length.
GLOBAL_VARIANT_EXCESS = 0.03

# --- heatfactor ---------------------------------------------------------------
#: Nested dissection (wrapsim/geometry/ordering.py) stops cutting parts of at most this many vertices.
#: Measured on the heat matrix of sphere-2562 / 10242 / 40962 (median cuts, 3 searches): nnz(L) 75,116 /
#: 387,634 / 1,884,292 with 8, against 81,385 / 412,444 / 1,983,088 with 32; solves and
#: factorizations within the noise of each other (IQRs overlap) over 8-32.
ORDERING_LEAF_SIZE = 8
#: ... and cuts a part at its narrowest breadth-first level with at least this fraction of the part on
#: either side (0.5: always the median level).  Non-zeros of L, 0.5 / 0.3 / 0.2: sphere-2562 76.3 /
#: 74.2 / 75.9 k (CHOLMOD's METIS order 73.9 k), sphere-40962 1.93 / 1.81 / 1.88 M, femur x16 (7266
#: vertices) 244 / 229 / 228 k (SuperLU's minimum degree 232 k), femur x64 1.24 / 1.15 / 1.16 M.
ORDERING_BALANCE = 0.3
#: Relaxed supernodes of the sparse Cholesky (wrapsim/geometry/factor.py), CHOLMOD's defaults: a
#: supernode merges into its parent when the merged block has at most CHOLESKY_RELAX_COLUMNS[0]
#: columns, or at most [1] columns and a fraction CHOLESKY_RELAX_ZEROS[0] of explicit zeros, or at
#: most [2] columns and [1] zeros, or any size and [2] zeros.  Fewer, wider blocks: faster solves
#: (2.5x against none on sphere-2562); tighter (2, 8, 32) / (0.3, 0.03, 0.01) stores 10 % fewer zeros
#: at the same solve and factor times (sphere-2562 to 40962, femur x16; medians within the IQRs).
CHOLESKY_RELAX_COLUMNS = (4, 16, 48)
CHOLESKY_RELAX_ZEROS = (0.8, 0.1, 0.05)

# --- jointnewton ---
#: Warm steps over chains of analytic shapes only are solved by one joint Newton over all contact
#: points (wrapsim/wrap/joint.py) before the block Gauss-Seidel sweeps (off: the sweeps alone).
JOINT_NEWTON = True
#: Joint Newton iterations per warm step before falling back to the sweeps (measured on the OpenSim
#: two-shape scenes: 2-4 per warm step; a step that needs more is a contact pattern change the sweeps handle).
JOINT_NEWTON_MAX_ITERATIONS = 20
#: Chains whose kernel arrays are kept between warm steps (one per list of obstacles in use).
JOINT_CACHE_SIZE = 64


# --- multiwatch --------------------------------------------------------------------------------
#: Local variants of the shortest graph path a warm step over several meshes pulls taut every step
#: (as GLOBAL_VARIANTS in cold solves): at the knee the graph's shortest path polished up to 0.9 %
#: over such a variant, and a variant found only later is a jump (bench_multiwatch).
MULTIWATCH_VARIANTS = 8
