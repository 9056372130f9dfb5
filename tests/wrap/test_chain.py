"""The chain kernels (wrapsim/wrap/chain.py): Newton over any number of contacts, on surfaces
stacked end to end, in matrix and row-cache mode."""

import numpy as np
import pytest

import wrapsim
from wrapsim.wrap import chain
from wrapsim.wrap.cache import model_of
from wrapsim.wrap.chain import Contact, evaluate_chain, newton_chain

O, I = np.array([2.5, 0.4, 0.3]), np.array([-2.5, 0.2, -0.4])


@pytest.fixture(scope="module")
def ellipsoid():
    return wrapsim.load_surface("ellipsoid")


@pytest.fixture(scope="module")
def sphere():
    return wrapsim.load_surface("sphere-642")


def _start(surface, O, I):
    """A contact from the surface points closest to O and I (a poor start: Newton has to work)."""
    P, Q = surface.closest_point(O), surface.closest_point(I)
    return Contact(0, (P.face, P.bary), (Q.face, Q.bary))


def _same(a, b):
    """Two Newton outcomes are the same computation: same faces, bits, iterations."""
    assert (a.converged, a.iterations, a.stalled) == (b.converged, b.iterations, b.stalled)
    for ca, cb in zip(a.chain.contacts, b.chain.contacts):
        assert (ca.P[0], ca.Q[0]) == (cb.P[0], cb.Q[0])
        np.testing.assert_array_equal(ca.P[1], cb.P[1])
        np.testing.assert_array_equal(ca.Q[1], cb.Q[1])
    np.testing.assert_array_equal(a.chain.f, b.chain.f)


def test_newton_converges_and_its_residual_is_the_contact_models(ellipsoid):
    model = model_of(ellipsoid)
    out = newton_chain([model], (_start(ellipsoid, O, I),), O, I, tol=1e-10, max_iterations=100)
    assert out.converged and not out.stalled and out.iterations > 2
    c, = out.chain.contacts
    ev = model.evaluate(c.P, c.Q, O, I, jacobian=False)  # the contact model on its own, from the result
    np.testing.assert_array_equal(ev.f, out.chain.f)
    assert np.linalg.norm(ev.f) < 1e-10
    # Tangency (paper eq. 2): the free segments are orthogonal to the normals at both ends.
    assert abs((ev.P.x - O) @ ev.P.N) < 1e-9 and abs((I - ev.Q.x) @ ev.Q.N) < 1e-9


def test_row_cache_mode_gives_the_matrix_modes_newton(ellipsoid):
    rows = wrapsim.load_surface("ellipsoid", distance_mode="rows")
    assert rows.distance_table.mode == "rows"
    for Ok, Ik in ((O, I), (O + [0.0, 0.8, 0.0], I - [0.0, 0.5, 0.3])):
        start = (_start(ellipsoid, Ok, Ik),)
        a = newton_chain([model_of(ellipsoid)], start, Ok, Ik, tol=1e-10, max_iterations=100)
        # The kernel stops at faces whose rows it was not given; the wrapper fetches them and runs again.
        b = newton_chain([model_of(rows)], start, Ok, Ik, tol=1e-10, max_iterations=100)
        _same(a, b)


def test_stacked_surfaces_give_each_surfaces_own_numbers(ellipsoid, sphere):
    """A contact on obstacle 1 of [sphere, ellipsoid] (arrays stacked with offsets) is the same
    computation as on the ellipsoid alone."""
    start = _start(ellipsoid, O, I)
    alone = newton_chain([model_of(ellipsoid)], (start,), O, I, tol=1e-10, max_iterations=100)
    stacked = newton_chain([model_of(sphere), model_of(ellipsoid)], (Contact(1, start.P, start.Q),), O, I,
                           tol=1e-10, max_iterations=100)
    _same(alone, stacked)
    assert stacked.chain.contacts[0].obstacle == 1


def test_a_chain_over_two_surfaces_meets_both_contact_models(sphere):
    """Two contacts on two shifted spheres: the stacked evaluation equals each surface's own
    contact model with the chain's endpoints, and Newton converges on the joint chain."""
    a = wrapsim.Surface(sphere.vertices + [-1.5, 0.0, 0.0], sphere.faces, name="left")
    b = wrapsim.Surface(sphere.vertices + [1.5, 0.0, 0.0], sphere.faces, name="right")
    Oc, Ic = np.array([-3.0, 1.2, 0.1]), np.array([3.0, 1.1, -0.1])
    pa, qa = a.closest_point([-1.5, 1.0, 0.0]), a.closest_point([-1.2, 1.0, 0.0])
    pb, qb = b.closest_point([1.2, 1.0, 0.0]), b.closest_point([1.5, 1.0, 0.0])
    contacts = (Contact(0, (pa.face, pa.bary), (qa.face, qa.bary)), Contact(1, (pb.face, pb.bary), (qb.face, qb.bary)))
    models = [model_of(a), model_of(b)]
    ev = evaluate_chain(models, contacts, Oc, Ic)
    own0 = models[0].evaluate(contacts[0].P, contacts[0].Q, Oc, pb.xyz, jacobian=False)
    own1 = models[1].evaluate(contacts[1].P, contacts[1].Q, qa.xyz, Ic, jacobian=False)
    # The kernels sum a point's position corner by corner, SurfacePoint.xyz may differ in the last bit.
    np.testing.assert_allclose(ev.f, np.concatenate([own0.f, own1.f]), rtol=0, atol=1e-13)
    out = newton_chain(models, contacts, Oc, Ic, tol=1e-10, max_iterations=100)
    assert out.converged and np.linalg.norm(out.chain.f) < 1e-10
    assert [c.obstacle for c in out.chain.contacts] == [0, 1]
    for c, surface in zip(out.chain.contacts, (a, b)):
        for p in (c.P, c.Q):
            assert 0 <= p[0] < surface.n_faces and np.all(p[1] >= 0) and abs(p[1].sum() - 1) < 1e-12


def test_coincident_contact_points_stop_newton(ellipsoid):
    """Q_1 on P_2: the free segment between them has no direction (a NaN coupling); Newton stops."""
    p = ellipsoid.closest_point(O)
    q = ellipsoid.closest_point(I)
    contacts = (Contact(0, (p.face, p.bary), (q.face, q.bary)), Contact(0, (q.face, q.bary), (p.face, p.bary)))
    out = newton_chain([model_of(ellipsoid)], contacts, O, I, tol=1e-10, max_iterations=10)
    assert not out.converged and out.iterations == 0


def test_no_contacts_is_converged():
    out = newton_chain([], (), O, I, tol=1e-10, max_iterations=10)
    assert out.converged and out.iterations == 0 and len(out.chain.f) == 0


def test_newton_compiles_one_signature(ellipsoid, sphere):
    """Python scalars and arrays of one type whatever the caller passes: one compile serves all."""
    newton_chain([model_of(ellipsoid)], (_start(ellipsoid, O, I),), O, I, tol=1e-10, max_iterations=100)
    newton_chain([model_of(ellipsoid)], (_start(ellipsoid, O, I),), list(O), tuple(I), tol=1e-6, max_iterations=3)
    c = _start(ellipsoid, O, I)
    newton_chain([model_of(sphere), model_of(ellipsoid)], (Contact(1, c.P, c.Q),), O, I,
                 tol=np.float32(1e-6), max_iterations=np.int64(3), stall_tol=0.05)
    assert len(chain.newton_kernel.signatures) == 1


def _kernel_args(surface):
    arrays = chain.chain_arrays([model_of(surface)])
    dists, row_of = arrays.distances(np.zeros(0, np.int64), np.zeros(0, np.int64))
    return arrays, dists, row_of


def test_chain_ends_is_a_whole_evaluation_at_the_new_endpoints(ellipsoid):
    """Two contacts: the inner ends (the neighbours' points) stay, O and I move."""
    arrays, dists, row_of = _kernel_args(ellipsoid)
    a, b = ellipsoid.closest_point(O), ellipsoid.closest_point(I)
    c, d = ellipsoid.closest_point(np.array([0.3, 0.0, 2.0])), ellipsoid.closest_point(np.array([-0.3, 0.1, 2.0]))
    faces = np.array([a.face, c.face, d.face, b.face], np.int64)
    barys = np.array([a.bary, c.bary, d.bary, b.bary])
    surf = np.zeros(2, np.int64)
    args = (arrays.V, arrays.F, arrays.vertex_normals, arrays.face_normals, arrays.bary_inverse, arrays.gv_ptr,
            arrays.gv_idx, arrays.gv_val, dists, row_of, arrays.vertex_base, arrays.blend, surf, faces, barys)
    evals, inputs = np.empty((2, chain.OUT_SIZE)), np.empty((2, chain.IN_SIZE))
    chain.chain_kernel(*args, O, I, chain.NEVER, evals, inputs)
    O2, I2 = O + [0.1, -0.2, 0.3], I + [-0.3, 0.1, 0.2]
    r = chain.chain_ends(arrays.V, arrays.F, faces, barys, O2, I2, evals, inputs)
    whole, whole_in = np.empty((2, chain.OUT_SIZE)), np.empty((2, chain.IN_SIZE))
    r_whole = chain.chain_kernel(*args, O2, I2, chain.NEVER, whole, whole_in)
    assert np.isfinite(r) and r == r_whole
    np.testing.assert_array_equal(inputs, whole_in)
    np.testing.assert_array_equal(evals[:, chain.OUT_F:chain.OUT_J], whole[:, chain.OUT_F:chain.OUT_J])
    np.testing.assert_array_equal(evals[:, chain.OUT_SIDES:], whole[:, chain.OUT_SIDES:])


def test_newton_gives_the_same_numbers_whatever_it_is_handed(ellipsoid):
    """A start Newton evaluates itself, one evaluated without the Jacobian and one with it: the same run."""
    arrays, dists, row_of = _kernel_args(ellipsoid)
    start = _start(ellipsoid, O, I)
    surf0, faces0, barys0 = chain.pack(arrays, (start,))
    runs = []
    for evaluated, jacobian_from in ((0, chain.NEVER), (1, chain.NEVER), (1, chain.ALWAYS)):
        faces, barys = faces0.copy(), barys0.copy()
        evals, inputs, info = np.empty((1, chain.OUT_SIZE)), np.empty((1, chain.IN_SIZE)), np.empty(chain.INFO_SIZE)
        if evaluated:
            chain.chain_kernel(arrays.V, arrays.F, arrays.vertex_normals, arrays.face_normals, arrays.bary_inverse,
                               arrays.gv_ptr, arrays.gv_idx, arrays.gv_val, dists, row_of, arrays.vertex_base,
                               arrays.blend, surf0, faces, barys, O, I, jacobian_from, evals, inputs)
        chain.newton_kernel(arrays.V, arrays.F, arrays.vertex_normals, arrays.face_normals, arrays.adjacency,
                            arrays.bary_inverse, arrays.gv_ptr, arrays.gv_idx, arrays.gv_val, dists, row_of,
                            arrays.vertex_base, arrays.blend, surf0, faces, barys, O, I, 1e-10, 100, 1e-3, 0.5,
                            ellipsoid.mean_edge_length, 1e-4, 30, 0.25, 64, evaluated, evals, inputs, info)
        runs.append((faces, barys, evals[:, chain.OUT_F:chain.OUT_J].copy(), info.copy()))
    assert runs[0][3][chain.INFO_CODE] == chain.CONVERGED and runs[0][3][chain.INFO_ITERATIONS] > 2
    for faces, barys, f, info in runs[1:]:
        np.testing.assert_array_equal(faces, runs[0][0])
        np.testing.assert_array_equal(barys, runs[0][1])
        np.testing.assert_array_equal(f, runs[0][2])
        np.testing.assert_array_equal(info, runs[0][3])


def test_the_jacobian_is_made_only_from_the_asked_residual_on(ellipsoid):
    """Newton asks for a trial contact's Jacobian only when |f_j| >= tol / sqrt(m) (a trial below
    that has converged): the kernel makes it exactly then, says so (OUT_HAS_J), and the rest of
    the evaluation is the same either way."""
    arrays, dists, row_of = _kernel_args(ellipsoid)
    surf, faces, barys = chain.pack(arrays, (_start(ellipsoid, O, I),))
    args = (arrays.V, arrays.F, arrays.vertex_normals, arrays.face_normals, arrays.bary_inverse, arrays.gv_ptr,
            arrays.gv_idx, arrays.gv_val, dists, row_of, arrays.vertex_base, arrays.blend, surf, faces, barys, O, I)
    evals, inputs = np.empty((1, chain.OUT_SIZE)), np.empty((1, chain.IN_SIZE))
    r = chain.chain_kernel(*args, 1e-10, evals, inputs)
    assert r > 1e-3 and evals[0, chain.OUT_HAS_J] == 1.0
    full = evals.copy()
    chain.chain_kernel(*args, chain.ALWAYS, full, inputs)
    np.testing.assert_array_equal(evals, full)
    assert chain.chain_kernel(*args, 2 * r, evals, inputs) == r and evals[0, chain.OUT_HAS_J] == 0.0
    np.testing.assert_array_equal(evals[:, chain.OUT_SIDES:chain.OUT_HAS_J], full[:, chain.OUT_SIDES:chain.OUT_HAS_J])
