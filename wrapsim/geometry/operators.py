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


def gradient_operator(V: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
    """Per-face gradient of a piecewise-linear function, (3m, n) CSR.

    ``(G @ u).reshape(m, 3)`` is the gradient of ``u`` on each face:
    ``grad u = sum_k u_k (N x e_k) / (2A)`` with e_k the edge opposite
    corner k, oriented counter-clockwise.  Row ``3f + c`` holds component c
    on face f, with its three entries in the columns ``F[f]``.
    """
    m, n = len(F), len(V)
    N = face_normals(V, F)
    double_area = 2.0 * face_areas(V, F)
    data = np.empty((m, 3, 3))  # (face, component, corner)
    for k in range(3):
        e = V[F[:, (k + 2) % 3]] - V[F[:, (k + 1) % 3]]
        data[:, :, k] = np.cross(N, e) / double_area[:, None]
    indices = np.repeat(F[:, None, :], 3, axis=1)
    indptr = np.arange(0, 9 * m + 1, 3)
    return sp.csr_matrix((data.ravel(), indices.ravel(), indptr), shape=(3 * m, n))


def divergence_operator(V: np.ndarray, F: np.ndarray, gradient: sp.spmatrix | None = None) -> sp.csr_matrix:
    """Integrated divergence of a per-face vector field, (n, 3m) CSR.

    ``D @ X.ravel()`` with X (m,3) gives ``sum_f A_f grad(phi_i) . X_f`` at
    every vertex i, so that ``L = D @ G`` (the weak form of ``-div grad``).
    Crane et al.'s ``div X`` is ``-D @ X``.  ``gradient`` is
    :func:`gradient_operator` of the same mesh when the caller has it already.
    """
    G = gradient_operator(V, F) if gradient is None else gradient
    A = np.repeat(face_areas(V, F), 3)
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
