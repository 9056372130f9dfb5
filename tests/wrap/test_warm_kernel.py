"""The compiled warm step (wrapsim/wrap/warm_kernel.py) against the Python path it replaces.

Each motion is run twice from the same cold start: once as shipped (the common
warm step in one kernel, the Python path where the kernel hands over) and once
with the kernel switched off (every step through the Python settle).  The
algorithm is the same, so every number must agree to round-off.
"""

import dataclasses

import numpy as np
import pytest

import wrapsim
from wrapsim import batch as batch_module
from wrapsim.errors import InputError
from wrapsim.result import Event, Status
from wrapsim.wrap import solver, warm_kernel
from wrapsim.wrap.cache import model_of

#: Same algorithm, same inputs: the two paths may differ only in how a few sums are ordered.
TOL = 1e-12


@pytest.fixture(scope="module")
def ellipsoid():
    return wrapsim.load_surface("ellipsoid")


def _motion(surface, O0, I0, velocity, steps, dt=0.02):
    """Warm results along O(t) = O0 + v t, and how many steps the kernel handed to Python."""
    r = wrapsim.wrap(surface, O0, I0)
    out, handed = [], 0
    for k in range(1, steps + 1):
        r = wrapsim.wrap(surface, O0 + velocity * (k * dt), I0, warm_start=r)
        out.append((r, r.rate(velocity, (0.0, 0.0, 0.0))))
        handed += "compiled_step" in r.diagnostics
    return out, handed


def _python_only(monkeypatch):
    monkeypatch.setattr(solver, "_compiled_warm_step", lambda *args: None)
    monkeypatch.setattr(batch_module, "compiled_warm_steps", lambda *args: None)


def _agree(a, b):
    assert a.status is b.status and a.events == b.events and a.iterations == b.iterations
    assert a.converged == b.converged
    np.testing.assert_allclose(a.length, b.length, rtol=0, atol=TOL)
    np.testing.assert_allclose(a.residual, b.residual, rtol=0, atol=TOL)
    assert len(a.segments) == len(b.segments)
    for sa, sb in zip(a.segments, b.segments):
        assert sa.obstacle == sb.obstacle
        np.testing.assert_allclose(sa.geodesic_length, sb.geodesic_length, rtol=0, atol=TOL)
        for pa, pb in ((sa.entry, sb.entry), (sa.exit, sb.exit)):
            assert pa.face == pb.face
            for name in ("xyz", "normal", "tangent", "bary"):
                np.testing.assert_allclose(getattr(pa, name), getattr(pb, name), rtol=0, atol=TOL)
    np.testing.assert_allclose(np.concatenate(a.directions), np.concatenate(b.directions), rtol=0, atol=TOL)
    wa, wb = a.warm, b.warm
    assert wa.surface_keys == wb.surface_keys and wa.segment_hits == wb.segment_hits
    np.testing.assert_allclose(wa.clearance, wb.clearance, rtol=0, atol=TOL)
    assert (wa.previous_contacts is None) == (wb.previous_contacts is None)
    if wa.previous_contacts is not None:
        np.testing.assert_allclose(np.array(wa.previous_contacts), np.array(wb.previous_contacts), rtol=0, atol=TOL)
    keys = lambda r: sorted(set(r.diagnostics) - {"seconds", "compiled_step"})  # noqa: E731
    assert keys(a) == keys(b)
    assert a.diagnostics["newton_iterations"] == b.diagnostics["newton_iterations"]


MOTIONS = {
    # name: (O0, I0, velocity of O, steps)
    "tangent": (np.array([2.0, 0.3, 0.4]), np.array([-2.0, 0.2, -0.3]), np.array([0.0, 1.5, 0.2]), 40),
    "normal, lifting off": (np.array([1.6, 0.0, 0.45]), np.array([-1.6, 0.1, 0.45]), np.array([0.0, 0.0, 0.6]), 30),
    "normal, touching down": (np.array([1.6, 0.0, 0.7]), np.array([-1.6, 0.1, 0.6]), np.array([0.0, 0.0, -0.6]), 30),
    "towards the surface": (np.array([2.5, 0.5, 0.1]), np.array([-2.2, -0.4, 0.0]), np.array([-1.8, 0.0, 0.0]), 40),
}


@pytest.mark.parametrize("name", sorted(MOTIONS))
def test_compiled_warm_steps_equal_the_python_path(name, ellipsoid, monkeypatch):
    O0, I0, v, steps = MOTIONS[name]
    compiled, handed = _motion(ellipsoid, O0, I0, v, steps)
    with monkeypatch.context() as m:
        _python_only(m)
        python, _ = _motion(ellipsoid, O0, I0, v, steps)
    for (a, rate_a), (b, rate_b) in zip(compiled, python):
        _agree(a, b)
        np.testing.assert_allclose(rate_a, rate_b, rtol=0, atol=TOL)
    # The kernel did the work: at most the topology changes went through Python.
    assert handed <= steps // 4, handed
    if name.startswith("normal"):  # the motion does change topology
        assert {r.status for r, _ in compiled} == {Status.NO_CONTACT, Status.CONVERGED}


def test_compiled_batch_equals_the_python_loop(ellipsoid, monkeypatch):
    rng = np.random.default_rng(12)
    n = 24
    O = rng.normal(size=(n, 3))
    O = O / np.linalg.norm(O, axis=1)[:, None] * 1.6
    I = -O + 0.3 * rng.normal(size=(n, 3))
    turn = lambda X, t: X @ np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]]).T  # noqa: E731

    def run():
        b = wrapsim.wrap_many(ellipsoid, O, I)
        out = []
        for k in range(1, 12):
            b = wrapsim.wrap_many(ellipsoid, O, turn(I, 0.03 * k), warm_start=b)
            out.append(b)
        return out

    compiled = run()
    with monkeypatch.context() as m:
        _python_only(m)
        python = run()
    for ba, bb in zip(compiled, python):
        np.testing.assert_array_equal(ba.statuses, bb.statuses)
        for a, b in zip(ba, bb):
            if a.status.ok:
                _agree(a, b)
    assert sum("compiled_step" in r.diagnostics for b in compiled for r in b) < n * len(compiled) // 4


def _warm(ellipsoid):
    O0, I0 = np.array([2.0, 0.3, 0.4]), np.array([-2.0, 0.2, -0.3])
    r = wrapsim.wrap(ellipsoid, O0, I0)
    return wrapsim.wrap(ellipsoid, O0 + [0.0, 0.02, 0.0], I0, warm_start=r)


def _hand_over(surface, warm_start, O, I, **options):
    """What the compiled step says about this warm step (a WrapResult when it did it)."""
    opts = solver.MeshOptions.from_options(options)
    return solver._compiled_warm_step(surface, np.array(O, float), np.array(I, float), warm_start, warm_start.warm,
                                      opts, 0.0)


def test_an_endpoint_moved_inside_is_handed_to_the_python_check(ellipsoid):
    r = _warm(ellipsoid)
    inside = np.array([0.9, 0.0, 0.0])
    assert _hand_over(ellipsoid, r, inside, r.insertion) == warm_kernel.FALLBACK_REASONS[warm_kernel.NEAR_SURFACE]
    with pytest.raises(InputError, match="origin .* inside the surface"):
        wrapsim.wrap(ellipsoid, inside, r.insertion, warm_start=r)


def test_an_endpoint_near_the_surface_gets_the_exact_test(ellipsoid):
    """Past its old clearance bound the endpoint is measured exactly (still outside: the kernel solves)."""
    r = _warm(ellipsoid)
    near = np.array([1.05, 0.0, 0.05])  # outside the ellipsoid (1, 0.75, 0.5), far closer than before
    got = _hand_over(ellipsoid, r, near, r.insertion)
    d = ellipsoid.signed_distance(near)
    if isinstance(got, str):  # the branch may end there; the clearance test itself is what is checked
        assert got != warm_kernel.FALLBACK_REASONS[warm_kernel.NEAR_SURFACE]
    else:
        np.testing.assert_allclose(got.warm.clearance[0][0], d, rtol=0, atol=1e-15)


def test_newton_that_does_not_converge_is_handed_over(ellipsoid):
    r = _warm(ellipsoid)
    got = _hand_over(ellipsoid, r, r.origin + [0.0, 0.4, 0.0], r.insertion, max_iterations=1)
    assert got == warm_kernel.FALLBACK_REASONS[warm_kernel.NEWTON]


def test_the_one_contact_lifting_off_is_the_kernels_with_the_python_paths_result(ellipsoid, monkeypatch):
    r = _warm(ellipsoid)
    # Lift both endpoints far above the ellipsoid: the segment O-I misses it, the contact must go.
    O, I = r.origin + [0.0, 0.0, 1.5], r.insertion + [0.0, 0.0, 1.5]
    got = _hand_over(ellipsoid, r, O, I)
    assert got.status is Status.NO_CONTACT and got.events == (Event.LIFT_OFF,) and not got.segments
    assert got.length == float(np.linalg.norm(I - O)) and got.warm.contacts == () and got.warm.segment_hits == (-1,)
    after = wrapsim.wrap(ellipsoid, O, I, warm_start=r)
    assert "compiled_step" not in after.diagnostics
    with monkeypatch.context() as m:
        _python_only(m)
        python = wrapsim.wrap(ellipsoid, O, I, warm_start=r)
    _agree(after, python)


def test_a_straight_warm_start_stays_straight_or_is_handed_over(ellipsoid):
    O0, I0 = np.array([2.0, 0.0, 1.0]), np.array([-2.0, 0.0, 1.0])
    r = wrapsim.wrap(ellipsoid, O0, I0)
    assert r.status is Status.NO_CONTACT
    still = _hand_over(ellipsoid, r, O0 + [0.0, 0.1, 0.0], I0)
    assert still.status is Status.NO_CONTACT and not still.segments
    np.testing.assert_allclose(still.length, np.linalg.norm(I0 - O0 - [0.0, 0.1, 0.0]), rtol=1e-15)
    assert still.warm.contacts == () and still.warm.segment_hits == (-1,)
    # O-I now crosses the ellipsoid: a touch-down, which the Python path settles.
    down = _hand_over(ellipsoid, r, [2.0, 0.0, 0.1], [-2.0, 0.0, 0.1])
    assert down == warm_kernel.FALLBACK_REASONS[warm_kernel.TOPOLOGY]


def test_row_cache_surfaces_take_the_python_path():
    rows = wrapsim.load_surface("ellipsoid", distance_mode="rows")
    r0 = wrapsim.wrap(rows, [2.0, 0.3, 0.4], [-2.0, 0.2, -0.3])
    assert _hand_over(rows, r0, [2.0, 0.32, 0.4], [-2.0, 0.2, -0.3]) is None
    assert model_of(rows).matrix_rows() is None


def test_the_packed_warm_start_equals_the_one_rebuilt_from_the_contacts(ellipsoid):
    """A compiled step keeps its kernel arrays on its warm state for the next step; rebuilding them from
    the warm state's contacts (what the Python path and other warm states do) gives the same next step."""
    O0, I0 = np.array([-2.0, 0.5, 0.1]), np.array([2.0, 0.3, -0.1])
    r = wrapsim.wrap(ellipsoid, O0, I0)
    for k in range(1, 8):
        O = O0 + np.array([0.1, 0.2, 0.0]) * (0.02 * k)
        packed = wrapsim.wrap(ellipsoid, O, I0, warm_start=r)
        assert (r.warm.packed is not None) == (k > 1)  # the cold result has none
        unpacked = dataclasses.replace(r.warm, packed=None)
        assert unpacked == r.warm  # not compared: the same warm state
        rebuilt = wrapsim.wrap(ellipsoid, O, I0, warm_start=wrapsim.WrapResult._unchecked(
            r.origin, r.insertion, r.status, r.segments, r.length, r.residual, r.iterations, r.converged,
            r.diagnostics, unpacked, r.directions))
        assert packed.length == rebuilt.length and packed.rate([0.1, 0.2, 0.0]) == rebuilt.rate([0.1, 0.2, 0.0])
        assert [s.entry.bary.tolist() for s in packed.segments] == [s.entry.bary.tolist() for s in rebuilt.segments]
        r = packed
