"""wrapsim.wrap_many: many cables over one obstacle, each equal to wrapsim.wrap on its own."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from numpy.testing import assert_allclose

import wrapsim
from wrapsim import BatchResult, ConvergenceError, Ellipsoid, InputError, Sphere, wrap, wrap_many
from wrapsim.mesh import tables as mesh_tables
from wrapsim.wrap import cache
from wrapsim.wrap.cases import random_cases

SHAPE = Ellipsoid((1.0, 0.75, 0.5))
#: Two cables whose segment O-I misses the unit-size obstacles (status no_contact whatever the options).
MISSES = (np.array([[3.0, 3.0, 3.0], [3.0, -3.0, 3.0]]), np.array([[3.0, 3.0, -3.0], [-3.0, -3.0, 3.0]]))


@pytest.fixture(scope="session")
def cables(ellipsoid):
    """Six cables over the ellipsoid: four crossing it (random, seeded), two missing it, interleaved."""
    cases = random_cases(ellipsoid, 4, np.random.default_rng(3))
    O = np.array([cases[0][0], MISSES[0][0], cases[1][0], MISSES[0][1], cases[2][0], cases[3][0]])
    I = np.array([cases[0][1], MISSES[1][0], cases[1][1], MISSES[1][1], cases[2][1], cases[3][1]])
    return O, I


def _motion(O, k):
    """The origins after k steps of a small, steady motion (1 cm per step along a fixed direction)."""
    return O + 0.01 * k * np.array([0.3, -0.8, 0.52])


def _same(a: wrapsim.WrapResult, b: wrapsim.WrapResult) -> None:
    """Two results of the same solve: bit-identical lengths, statuses, events and contact points."""
    assert a.status is b.status
    assert (a.length == b.length) or (np.isnan(a.length) and np.isnan(b.length))
    assert a.events == b.events
    assert len(a.segments) == len(b.segments)
    for s, t in zip(a.segments, b.segments):
        assert np.array_equal(s.entry.xyz, t.entry.xyz) and np.array_equal(s.exit.xyz, t.exit.xyz)


# --- validation ------------------------------------------------------------------------------
@pytest.mark.parametrize("origins, insertions, match", [
    (np.zeros(3), np.zeros((1, 3)), r"origins must have shape \(n, 3\); got \(3,\)"),
    (np.full((2, 3), 2.0), np.full((2, 2), 2.0), r"insertions must have shape \(n, 3\); got \(2, 2\)"),
    (np.full((2, 3), 2.0), np.full((3, 3), 2.0), "same number of rows; got 2 origins and 3 insertions"),
    ([[2.0, 2.0, 2.0], [2.0, np.nan, 2.0], [2.0, 2.0, np.inf]], np.full((3, 3), -2.0),
     r"origins must be finite; rows \[1, 2\] are not"),
    (np.full((1, 3), 2.0), [[-2.0, "x", 0.0]], "insertions must be an"),
    (np.full((3, 3), 2.0), [[-2.0, 0.0, 0.0], [-2.0, 0.0, 0.0], [-2.0, 0.0, 2e9]],
     r"insertions must lie within 1e\+09 m of the world origin \(coordinates in metres\); rows \[2\] do not"),
])
def test_bad_endpoints_are_refused(origins, insertions, match):
    with pytest.raises(InputError, match=match):
        wrap_many(SHAPE, origins, insertions)


def test_no_cables_give_an_empty_batch():
    batch = wrap_many(SHAPE, np.zeros((0, 3)), np.zeros((0, 3)))
    assert len(batch) == 0 and list(batch) == []
    assert batch.lengths.shape == (0,) and batch.statuses.shape == (0,)
    assert batch.rates().shape == (0,) and batch.rates(np.zeros((0, 3)), np.zeros((0, 3))).shape == (0,)
    again = wrap_many(SHAPE, np.zeros((0, 3)), np.zeros((0, 3)), warm_start=batch)
    assert len(again) == 0


@pytest.mark.parametrize("obstacle", [None, "ellipsoid", [], [SHAPE, 3]])
def test_an_obstacle_wrap_does_not_take_is_refused_even_without_cables(obstacle):
    with pytest.raises(InputError, match="obstacle must be"):
        wrap_many(obstacle, np.zeros((0, 3)), np.zeros((0, 3)))


def test_a_cable_that_wrap_refuses_is_named():
    O = np.array([[-2.0, 0.5, 0.1], [0.1, 0.0, 0.0]])  # the second origin is inside the ellipsoid
    I = np.array([[2.0, 0.3, -0.1], [2.0, 0.3, -0.1]])
    with pytest.raises(InputError, match="cable 1: origin must be outside"):
        wrap_many(SHAPE, O, I)
    with pytest.raises(InputError, match="cable 0: .*max_iterations"):
        wrap_many(SHAPE, O[:1], I[:1], max_iterations=0)


def test_raise_on_failure_names_the_first_failed_cable(cables, ellipsoid):
    O, I = cables
    with pytest.raises(ConvergenceError, match="cable 0: "):
        wrap_many(SHAPE, O, I, max_iterations=1, raise_on_failure=True)


# --- equality with wrap, warm-start chaining -------------------------------------------------
@pytest.mark.parametrize("kind", ["mesh", "shape"])
def test_every_cable_equals_wrap_along_a_warm_chain(kind, cables, ellipsoid):
    obstacle = ellipsoid if kind == "mesh" else SHAPE
    O, I = cables
    batch = wrap_many(obstacle, O, I)
    single = [wrap(obstacle, O[k], I[k]) for k in range(len(O))]
    for step in range(3):
        assert isinstance(batch, BatchResult) and len(batch) == len(O)
        for k, r in enumerate(batch):
            _same(r, single[k])
            assert batch.lengths[k] == r.length or np.isnan(r.length)
            assert batch.statuses[k] == r.status.value
        moved = _motion(O, step + 1)
        batch = wrap_many(obstacle, moved, I, warm_start=batch)
        single = [wrap(obstacle, moved[k], I[k], warm_start=single[k]) for k in range(len(O))]
    assert np.all(batch.ok), batch  # the chosen cables stay solvable along the motion


def test_failed_cables_are_nan_and_do_not_stop_the_batch(cables, ellipsoid, no_taut_fallback):
    # No global-stage taut path to fall back on when Newton is crippled: the contact cables fail.
    O, I = cables
    for obstacle in (ellipsoid, SHAPE):
        batch = wrap_many(obstacle, O, I, max_iterations=1)  # one Newton iteration: the contact cables fail
        failed = batch.failed
        assert failed.tolist() == [0, 2, 4, 5]
        assert np.all(np.isnan(batch.lengths[failed]))
        assert batch.statuses[[1, 3]].tolist() == ["no_contact"] * 2  # solved after a failure
        assert_allclose(batch.lengths[[1, 3]], np.linalg.norm(I[[1, 3]] - O[[1, 3]], axis=1), rtol=1e-15)
        assert np.all(np.isnan(batch.rates(np.ones((6, 3)))[failed]))
        for k in range(len(O)):
            _same(batch[k], wrap(obstacle, O[k], I[k], max_iterations=1))
        # a batch with failed cables still warm-starts the next step, cable by cable as wrap does
        nxt = wrap_many(obstacle, _motion(O, 1), I, warm_start=batch)
        for k in range(len(O)):
            _same(nxt[k], wrap(obstacle, _motion(O, 1)[k], I[k], warm_start=batch[k]))


def test_warm_start_must_be_a_batch_of_this_size_on_this_obstacle(cables, ellipsoid):
    O, I = cables
    batch = wrap_many(SHAPE, O, I)
    with pytest.raises(InputError, match="BatchResult from wrap_many or None .for one cable use wrapsim.wrap"):
        wrap_many(SHAPE, O, I, warm_start=batch[0])
    with pytest.raises(InputError, match="BatchResult from wrap_many or None; got list"):
        wrap_many(SHAPE, O, I, warm_start=list(batch))
    with pytest.raises(InputError, match=r"one result per cable \(5\); got a batch of 6"):
        wrap_many(SHAPE, O[:5], I[:5], warm_start=batch)
    with pytest.raises(InputError, match="from a batch on this obstacle.*Ellipsoid.*surface"):
        wrap_many(ellipsoid, O, I, warm_start=batch)
    other = Ellipsoid((1.0, 0.75, 0.51))
    with pytest.raises(InputError, match="from a batch on this obstacle"):
        wrap_many(other, O, I, warm_start=batch)
    # a one-element list is the obstacle itself, as for wrap
    listed = wrap_many([SHAPE], O, I, warm_start=batch)
    assert np.array_equal(listed.lengths, wrap_many(SHAPE, O, I, warm_start=batch).lengths)


def test_hints_shared_or_per_cable():
    O = np.array([[-2.0, 0.0, 0.0], [-2.0, 0.1, 0.0]])
    I = np.array([[2.0, 0.0, 0.0], [2.0, 0.1, 0.0]])
    hints = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]])  # opposite sides of the ellipsoid
    batch = wrap_many(SHAPE, O, I, hint=hints)
    for k in range(2):
        _same(batch[k], wrap(SHAPE, O[k], I[k], hint=hints[k]))
    assert batch[0].entry.xyz[1] > 0.0 > batch[1].entry.xyz[1]
    shared = wrap_many(SHAPE, O, I, hint=(0.0, -1.0, 0.0))
    assert all(r.entry.xyz[1] < 0.0 for r in shared)
    with pytest.raises(InputError, match=r"hint must be one point \(3,\) or one per cable \(2, 3\); got \(3, 3\)"):
        wrap_many(SHAPE, O, I, hint=np.ones((3, 3)))
    with pytest.raises(InputError, match="hint must have shape"):
        wrap_many(SHAPE, O, I, hint=np.ones(4))


# --- several obstacles -------------------------------------------------------------------
def test_two_meshes_equal_wrap_per_cable():
    sphere = wrapsim.load_surface("sphere-162")
    left = wrapsim.load_surface((sphere.vertices * 0.5 + [-0.7, 0.0, 0.0], sphere.faces))
    right = wrapsim.load_surface((sphere.vertices * 0.5 + [0.7, 0.0, 0.0], sphere.faces))
    O = np.array([[-2.0, 0.05, 0.02], [-2.0, -0.1, 0.3], [0.0, 3.0, 0.0]])
    I = np.array([[2.0, -0.05, 0.01], [2.0, 0.1, -0.2], [0.0, 3.0, 1.0]])
    batch = wrap_many([left, right], O, I)
    for k in range(3):
        _same(batch[k], wrap([left, right], O[k], I[k]))
    assert {s.obstacle for s in batch[0].segments} == {0, 1}
    with pytest.raises(InputError, match="from a batch on this obstacle"):
        wrap_many([right, left], O, I, warm_start=batch)


def test_a_mixed_list_behaves_as_wrap_does(cables, ellipsoid):
    # analytic + mesh lists are being added to wrap; the batch routes through wrap, so it follows
    mixed = [Sphere(0.3, (0.0, 0.0, 2.0)), ellipsoid]
    O, I = np.array([[-2.0, 0.3, 0.1]]), np.array([[2.0, 0.2, -0.1]])
    try:
        expected = wrap(mixed, O[0], I[0])
    except InputError as exc:
        with pytest.raises(InputError, match="cable 0: ") as got:
            wrap_many(mixed, O, I)
        assert str(exc) in str(got.value)
        return
    _same(wrap_many(mixed, O, I)[0], expected)


# --- shared precompute -------------------------------------------------------------------
def test_cables_share_the_surface_precompute(monkeypatch):
    sphere = wrapsim.load_surface("sphere-162")
    fresh = wrapsim.load_surface((sphere.vertices.copy(), sphere.faces.copy()))  # a Surface nothing has solved on
    models, tables = [], []

    class Counting(cache.ContactModel):
        def __init__(self, *args, **kwargs):
            models.append(1)
            super().__init__(*args, **kwargs)

    def counting_table(*args, **kwargs):
        tables.append(1)
        return build_table(*args, **kwargs)

    build_table = mesh_tables.distance_table
    monkeypatch.setattr(cache, "ContactModel", Counting)
    monkeypatch.setattr(mesh_tables, "distance_table", counting_table)
    O = np.array([[-2.0, 0.1 * k, 0.05] for k in range(5)])
    I = np.array([[2.0, -0.1 * k, 0.0] for k in range(5)])
    batch = wrap_many(fresh, O, I)
    batch = wrap_many(fresh, O + 0.01, I, warm_start=batch)
    assert np.all(batch.statuses == "converged")
    assert (len(models), len(tables)) == (1, 1)  # one contact model, one distance table for 10 solves


# --- the batch result ----------------------------------------------------------------------
def test_rates_equal_each_cables_rate():
    rng = np.random.default_rng(7)
    O = np.vstack([rng.normal(size=(5, 3)) * 0.3 + [-2.0, 0.0, 0.0], [[2.0, 2.0, 2.0]]])
    I = np.vstack([rng.normal(size=(5, 3)) * 0.3 + [2.0, 0.0, 0.0], [[2.0, 2.0, -2.0]]])
    batch = wrap_many(SHAPE, O, I)
    assert np.all(batch.ok)
    vo, vi = rng.normal(size=(6, 3)), rng.normal(size=(6, 3))
    expected = [batch[k].rate(vo[k], vi[k]) for k in range(6)]
    # the same three products and two sums per term as the 3-vector dot products: round-off only
    assert_allclose(batch.rates(vo, vi), expected, rtol=1e-14, atol=1e-15)
    assert_allclose(batch.rates(vo), [batch[k].rate(vo[k]) for k in range(6)], rtol=1e-14, atol=1e-15)
    assert_allclose(batch.rates(None, vi), [batch[k].rate((0, 0, 0), vi[k]) for k in range(6)], rtol=1e-14,
                    atol=1e-15)
    with pytest.raises(InputError, match=r"v_origins must have one row per cable, shape \(6, 3\); got \(5, 3\)"):
        batch.rates(vo[:5], vi)
    with pytest.raises(InputError, match=r"v_insertions must have shape \(n, 3\); got \(6,\)"):
        batch.rates(vo, vi[:, 0])
    bad = vi.copy()
    bad[4, 1] = np.nan
    with pytest.raises(InputError, match=r"v_insertions must be finite; rows \[4\]"):
        batch.rates(vo, bad)


def test_coincident_endpoints_rate_is_the_relative_speed():
    O = np.array([[2.0, 2.0, 2.0]])
    batch = wrap_many(wrapsim.load_surface("sphere-162"), O, O)
    assert batch.statuses[0] == "no_contact" and batch.lengths[0] == 0.0
    assert batch.rates([[1.0, 0.0, 0.0]], [[0.0, 2.0, 0.0]])[0] == pytest.approx(np.sqrt(5.0), rel=1e-15)


def test_indexing_iteration_and_pickle(cables):
    O, I = cables
    batch = wrap_many(SHAPE, O, I)
    assert batch[-1] is batch[5] and batch[np.int64(2)] is batch.results[2]
    assert [r.length for r in batch] == [batch[k].length for k in range(6)]
    with pytest.raises(IndexError, match="cable index 6 is out of range for a batch of 6"):
        batch[6]
    with pytest.raises(IndexError):
        batch[-7]
    for bad in (slice(0, 2), 1.0, True, "0"):
        with pytest.raises(InputError, match="indexed by a cable number"):
            batch[bad]
    with pytest.raises(ValueError):
        batch.lengths[0] = 1.0  # read-only
    assert "6 cables: converged 4, no_contact 2" in repr(batch)
    again = pickle.loads(pickle.dumps(batch))
    assert np.array_equal(again.lengths, batch.lengths) and again.obstacle_key == batch.obstacle_key
    nxt = wrap_many(SHAPE, _motion(O, 1), I, warm_start=again)
    assert np.array_equal(nxt.lengths, wrap_many(SHAPE, _motion(O, 1), I, warm_start=batch).lengths)
    with pytest.raises(InputError, match="holds WrapResults"):
        BatchResult((batch[0], "x"), batch.obstacle_key)


def test_a_compiled_batch_builds_its_cables_when_read(ellipsoid):
    """A warm batch on one convex mesh keeps the kernel's arrays: no per-cable result exists until one
    is read, its lengths, statuses and rates are those of the results, and the next step from it is
    the next step from the same batch with every result built (pickled and back)."""
    rng = np.random.default_rng(21)
    cases = random_cases(ellipsoid, 12, rng)
    O = np.vstack([[c[0] for c in cases], MISSES[0]])
    I = np.vstack([[c[1] for c in cases], MISSES[1]])
    b0 = wrap_many(ellipsoid, O, I)
    lazy = wrap_many(ellipsoid, _motion(O, 1), I, warm_start=b0)
    assert "results" not in lazy.__dict__ and sum(p is not None for p in lazy._parts) < 3
    v = rng.normal(size=I.shape)
    rates = lazy.rates(None, v)
    assert sum(p is not None for p in lazy._parts) < 3  # the rates came from the kernel's arrays
    nxt_lazy = wrap_many(ellipsoid, _motion(O, 2), I, warm_start=lazy)
    assert "results" not in lazy.__dict__
    eager = pickle.loads(pickle.dumps(lazy))  # builds every result, then drops the arrays
    assert "_compiled" not in eager.__dict__ and len(eager.results) == len(O)
    assert list(lazy.statuses) == [r.status.value for r in eager] and list(lazy.statuses).count("no_contact") >= 2
    assert np.array_equal(lazy.lengths, [r.length for r in eager])
    assert_allclose(rates, [r.rate((0.0, 0.0, 0.0), v[k]) for k, r in enumerate(eager)], rtol=1e-14, atol=1e-15)
    nxt_eager = wrap_many(ellipsoid, _motion(O, 2), I, warm_start=eager)
    for a, b in zip(nxt_lazy, nxt_eager):
        _same(a, b)
        assert a.rate(v[0]) == b.rate(v[0])
    for k in range(len(O)):  # and each is the cable's own wrap
        _same(lazy[k], wrap(ellipsoid, _motion(O, 1)[k], I[k], warm_start=b0[k]))
    assert lazy[3] is lazy[3] and repr(lazy).startswith(f"BatchResult({len(O)} cables: converged")
