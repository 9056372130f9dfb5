"""Independent checkers of wrapping results: physical invariants of a taut cable (issue 9).

Nothing here imports wrapsim's solver: the checkers read a result's public
API (status, length, segments, free_segments(), geodesic_points(), rate(),
events) and the obstacles' raw data (mesh vertices and faces; an
ellipsoid's centre, rotation and radii), and use numpy, scipy and
potpourri3d.

Typical use, from a test or a benchmark (``tests/`` on ``sys.path``, as
pytest's rootdir conftest puts it)::

    from invariants import (SteinerBound, exact_geodesic, lipschitz_violations, muscle_cases,
                            shell_cases, shortest_allowance, violations)

    cases = shell_cases(surface, 50, np.random.default_rng(0)) + muscle_cases(surface, 50, rng)
    bound = SteinerBound(surface)                 # once per surface (~0.1 s)
    r = wrapsim.wrap(surface, O, I)
    assert not violations(r, surface)             # [] when the result is a possible cable
    assert r.length <= shortest_allowance(r, bound(O, I).length)
    for s in r.segments:                          # geodesic accuracy (issue 9 §5)
        exact, _ = exact_geodesic(surface, s.entry, s.exit)
    assert not lipschitz_violations(results_along_a_motion)

Modules: :mod:`.geometry` (winding numbers, distances, crossings),
:mod:`.obstacles` (inside tolerance: the sagitta rule), :mod:`.validity`,
:mod:`.bound` (Steiner graph), :mod:`.exact` (edge-flip geodesics),
:mod:`.motion` (Lipschitz, finite-difference rate, contact jumps), :mod:`.cases`
(shell and muscle-like cases, paper motions), :mod:`.runs` (timed cold solves, warm motions).
"""

from .bound import COLD_RTOL, HEAT_RTOL, Bound, SteinerBound, circumscribed_mesh, excess, shortest_allowance
from .cases import MOTIONS, motion_direction, motion_endpoints, muscle_cases, shell_cases, surface_samples
from .exact import exact_geodesic
from .motion import Jump, contact_jumps, largest_jump, lipschitz_slack, lipschitz_violations, rate_errors
from .runs import timed_wrap, warm_motion
from .obstacles import EllipsoidModel, MeshModel, obstacle_model
from .validity import Violation, is_valid, violations

__all__ = [
    "Bound", "COLD_RTOL", "EllipsoidModel", "HEAT_RTOL", "Jump", "MOTIONS", "MeshModel", "SteinerBound",
    "Violation", "circumscribed_mesh", "contact_jumps", "exact_geodesic", "excess", "is_valid", "largest_jump",
    "lipschitz_slack", "lipschitz_violations", "motion_direction", "motion_endpoints", "muscle_cases",
    "obstacle_model", "rate_errors", "shell_cases", "shortest_allowance", "surface_samples", "timed_wrap", "violations", "warm_motion",
]
