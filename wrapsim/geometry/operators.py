"""Discrete differential operators on triangle meshes (linear finite elements).

Conventions: V (n,3) float64, F (m,3) int64, operators scipy.sparse CSR.
The Laplacian is the positive semi-definite *stiffness* matrix
``L = G^T diag(A) G`` (so ``L`` is ``-Delta`` in weak form), with the cotan
formula ``L_ij = -(cot a_ij + cot b_ij) / 2`` (MacNeal 1949).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def face_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Triangle areas, (m,) float64."""
    return 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)


def face_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Unit face normals by the right-hand rule on (F[:,0], F[:,1], F[:,2]), (m,3)."""
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def corner_angles(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Interior angle at each corner of each face, (m,3) radians."""
    out = np.empty(F.shape)
    for k in range(3):
        a = V[F[:, (k + 1) % 3]] - V[F[:, k]]
        b = V[F[:, (k + 2) % 3]] - V[F[:, k]]
        out[:, k] = np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b))
    return out


def vertex_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Angle-weighted unit vertex normals (Thürmer & Wüthrich 1998), (n,3)."""
    weights = corner_angles(V, F)
    N = face_normals(V, F)
    out = np.zeros_like(V)
    for k in range(3):
        np.add.at(out, F[:, k], weights[:, k, None] * N)
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def cotangent_laplacian(V: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
    """Cotan stiffness matrix, (n,n) symmetric positive semi-definite, rows sum to zero.

    Entry (i,j) for an edge is ``-(cot a + cot b)/2`` with a, b the angles
    opposite the edge; the diagonal makes every row sum to zero.  Assembled in
    one pass (off-diagonal and diagonal triplets summed together).
    """
    n = len(V)
    i = np.concatenate([F[:, 1], F[:, 2], F[:, 0]])  # edge opposite corner k: (k+1, k+2)
    j = np.concatenate([F[:, 2], F[:, 0], F[:, 1]])
    o = np.concatenate([F[:, 0], F[:, 1], F[:, 2]])
    a, b = V[i] - V[o], V[j] - V[o]
    w = 0.5 * np.einsum("ij,ij->i", a, b) / np.linalg.norm(np.cross(a, b), axis=1)
    rows = np.concatenate([i, j, i, j])
    cols = np.concatenate([j, i, i, j])
    vals = np.concatenate([-w, -w, w, w])
    return sp.csr_matrix((vals, (rows, cols)), shape=(n, n))


def lumped_mass(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Barycentric lumped mass: a third of the area of every incident face, (n,)."""
    A = face_areas(V, F) / 3.0
    return np.bincount(F.ravel(), weights=np.repeat(A, 3), minlength=len(V))


def gradient_basis(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Gradients of the three hat functions on every face, (m, 3, 3): ``[f, c, k]`` is
    component c of ``grad phi_k`` on face f, ``(N x e_k) / (2A)`` with e_k the edge opposite
    corner k, oriented counter-clockwise."""
    N = face_normals(V, F)
    double_area = 2.0 * face_areas(V, F)
    out = np.empty((len(F), 3, 3))
    for k in range(3):
        e = V[F[:, (k + 2) % 3]] - V[F[:, (k + 1) % 3]]
        out[:, :, k] = np.cross(N, e) / double_area[:, None]
    return out


def gradient_operator(V: np.ndarray, F: np.ndarray, basis: np.ndarray | None = None) -> sp.csr_matrix:
    """Per-face gradient of a piecewise-linear function, (3m, n) CSR.

    ``(G @ u).reshape(m, 3)`` is the gradient of ``u`` on each face:
    ``grad u = sum_k u_k (N x e_k) / (2A)`` with e_k the edge opposite
    corner k, oriented counter-clockwise.  Row ``3f + c`` holds component c
    on face f, with its three entries in the columns ``F[f]``.  ``basis`` is
    :func:`gradient_basis` of the same mesh when the caller has it already.
    """
    m, n = len(F), len(V)
    data = gradient_basis(V, F) if basis is None else basis
    indices = np.repeat(F[:, None, :], 3, axis=1)
    indptr = np.arange(0, 9 * m + 1, 3)
    return sp.csr_matrix((data.ravel(), indices.ravel(), indptr), shape=(3 * m, n))


def divergence_operator(V: np.ndarray, F: np.ndarray, gradient: sp.spmatrix | None = None,
                        areas: np.ndarray | None = None) -> sp.csr_matrix:
    """Integrated divergence of a per-face vector field, (n, 3m) CSR.

    ``D @ X.ravel()`` with X (m,3) gives ``sum_f A_f grad(phi_i) . X_f`` at
    every vertex i, so that ``L = D @ G`` (the weak form of ``-div grad``).
    Crane et al.'s ``div X`` is ``-D @ X``.  ``gradient`` is
    :func:`gradient_operator` of the same mesh, ``areas`` its face areas, when the caller has them.
    """
    G = gradient_operator(V, F) if gradient is None else gradient
    A = np.repeat(face_areas(V, F) if areas is None else areas, 3)
    C = sp.csc_matrix(G)  # D = G^T diag(A): the CSC arrays of G are the CSR arrays of G^T
    return sp.csr_matrix((C.data * A[C.indices], C.indices, C.indptr), shape=(G.shape[1], G.shape[0]))


def vertex_gradient_operator(V: np.ndarray, F: np.ndarray, normals: np.ndarray) -> sp.csr_matrix:
    """Per-vertex gradient, (3n, n) CSR: the area-weighted mean of the gradients
    of the faces around each vertex, projected onto the vertex's tangent plane.

    ``(Gv @ u).reshape(n, 3)`` is the gradient of ``u`` at every vertex.
    """
    n, m = len(V), len(F)
    G = gradient_operator(V, F)
    A = face_areas(V, F)
    # Averaging: (3n, 3m) block matrix, weight A_f / sum of A around the vertex.
    total = np.bincount(F.ravel(), weights=np.repeat(A, 3), minlength=n)
    w = (np.repeat(A, 3) / total[F.ravel()])
    vf = F.ravel()
    ff = np.repeat(np.arange(m), 3)
    rows = (3 * vf[:, None] + np.arange(3)).ravel()
    cols = (3 * ff[:, None] + np.arange(3)).ravel()
    avg = sp.csr_matrix((np.repeat(w, 3), (rows, cols)), shape=(3 * n, 3 * m))
    # Projection onto the tangent plane I - n n^T, block diagonal.
    P = np.eye(3)[None] - normals[:, :, None] * normals[:, None, :]
    r = (3 * np.arange(n)[:, None, None] + np.arange(3)[None, :, None]).repeat(3, axis=2)
    c = (3 * np.arange(n)[:, None, None] + np.arange(3)[None, None, :]).repeat(3, axis=1)
    proj = sp.csr_matrix((P.ravel(), (r.ravel(), c.ravel())), shape=(3 * n, 3 * n))
    return (proj @ avg @ G).tocsr()


def heat_operators(V: np.ndarray, F: np.ndarray) -> dict:
    """Everything the heat method needs, assembled in one pass over the faces.

    The same matrices as :func:`cotangent_laplacian`, :func:`lumped_mass`,
    :func:`gradient_operator` and :func:`divergence_operator` (to round-off),
    sharing the per-face edge vectors, normals and areas: a third of the build
    time of the 2562-vertex sphere's heat solver went into recomputing them.

    Returns
    -------
    dict
        ``L`` (n, n) CSR, ``M`` (n,), ``G`` (3m, n) CSR, ``D`` (n, 3m) CSR,
        ``basis`` (m, 3, 3) (:func:`gradient_basis`), ``areas`` (m,).
    """
    n, m = len(V), len(F)
    P0, P1, P2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    e = np.stack([P2 - P1, P0 - P2, P1 - P0], axis=1)  # (m, 3 corners, 3): edge opposite corner k
    cross = np.cross(e[:, 2], -e[:, 1])  # (P1 - P0) x (P2 - P0)
    double_area = np.sqrt(np.einsum("ij,ij->i", cross, cross))
    N = cross / double_area[:, None]
    areas = 0.5 * double_area
    # Corner k: cot = (P_{k+1} - P_k) . (P_{k+2} - P_k) / |cross| = -e_{k+2} . e_{k+1} / (2A).
    w = np.empty((m, 3))
    for k in range(3):
        w[:, k] = -0.5 * np.einsum("ij,ij->i", e[:, (k + 2) % 3], e[:, (k + 1) % 3]) / double_area
    i = F[:, [1, 2, 0]].T.ravel()  # corner k's edge runs (k+1, k+2)
    j = F[:, [2, 0, 1]].T.ravel()
    wk = w.T.ravel()
    L = sp.csr_matrix((np.concatenate([-wk, -wk, wk, wk]),
                       (np.concatenate([i, j, i, j]), np.concatenate([j, i, i, j]))), shape=(n, n))
    M = np.bincount(F.ravel(), weights=np.repeat(areas / 3.0, 3), minlength=n)
    basis = np.cross(N[:, None, :], e) / double_area[:, None, None]  # (m, corner, component)
    basis = np.ascontiguousarray(basis.transpose(0, 2, 1))  # (m, component, corner)
    G = gradient_operator(V, F, basis=basis)
    D = divergence_operator(V, F, gradient=G, areas=areas)
    return dict(L=L, M=M, G=G, D=D, basis=basis, areas=areas)
