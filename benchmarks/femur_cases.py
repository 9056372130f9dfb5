"""The 20 hand-made femur cases of bench_wrap.py, placed relative to the bone's own landmarks.

Each case imitates a muscle path and is defined by a point M deep inside the
bone and a direction a: O = M + a and I = M - r a, so the segment O-I passes
through M and the cable must wrap.  Offsets are in metres, in the OpenSim
femur frame (x anterior, y along the shaft with the head at the top, z
lateral).  M is the
deepest interior point near a landmark: a cross-section of the shaft at a
given fraction of the length, the femoral head, the neck, the greater
trochanter, the condyles.
"""

from __future__ import annotations

import numpy as np


def deepest_point(surface, guess: np.ndarray, radius: float, plane_normal=None) -> np.ndarray:
    """The grid point within ``radius`` of ``guess`` farthest inside the surface."""
    axes = np.linspace(-radius, radius, 9)
    grid = np.stack(np.meshgrid(axes, axes, axes, indexing="ij"), axis=-1).reshape(-1, 3)
    if plane_normal is not None:  # stay in the plane through guess
        n = np.asarray(plane_normal, float) / np.linalg.norm(plane_normal)
        grid = grid - np.outer(grid @ n, n)
    points = guess + grid
    depth = np.array([-surface.signed_distance(p) for p in points])
    return points[int(np.argmax(depth))]


def femur_cases(surface) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(description, O, I) for the 20 cases on a femur Surface."""
    V = surface.vertices
    top, bottom = V[:, 1].max(), V[:, 1].min()
    length = top - bottom

    def shaft(frac):
        y = top - frac * length
        band = V[np.abs(V[:, 1] - y) < 0.03]
        return deepest_point(surface, np.array([band[:, 0].mean(), y, band[:, 2].mean()]), 0.02, (0, 1, 0))

    head = deepest_point(surface, V[V[:, 1] > top - 0.03].mean(axis=0), 0.02)
    neck = deepest_point(surface, V[(V[:, 1] < top - 0.03) & (V[:, 1] > top - 0.06)].mean(axis=0), 0.015)
    lateral_top = V[V[:, 1] > top - 0.08]
    trochanter = deepest_point(surface, lateral_top[lateral_top[:, 2] > np.quantile(lateral_top[:, 2], 0.8)].mean(axis=0), 0.015)
    knee = V[V[:, 1] < bottom + 0.05]
    condyles = deepest_point(surface, knee.mean(axis=0), 0.02)
    medial = deepest_point(surface, knee[knee[:, 2] < knee[:, 2].mean()].mean(axis=0), 0.015)
    lateral = deepest_point(surface, knee[knee[:, 2] > knee[:, 2].mean()].mean(axis=0), 0.015)
    anterior_distal = deepest_point(surface, V[(V[:, 1] < bottom + 0.08) & (V[:, 1] > bottom + 0.04)].mean(axis=0), 0.015)

    def through(M, a, ratio=1.0):
        """O = M + a and I = M - ratio a: the segment O-I passes through M."""
        a = np.asarray(a, dtype=np.float64)
        return M + a, M - ratio * a

    cases = []
    for frac in (0.35, 0.5, 0.65):
        M = shaft(frac)
        cases.append((f"shaft at {frac:.0%} of the length, front to back", *through(M, [0.06, 0.04, 0.0])))
        cases.append((f"shaft at {frac:.0%}, medial to lateral", *through(M, [0.0, 0.05, 0.06])))
        cases.append((f"shaft at {frac:.0%}, diagonal", *through(M, [0.05, 0.06, 0.04])))
    cases += [
        ("over the femoral head, anterior-medial (iliopsoas-like)", *through(head, [0.05, 0.05, -0.04], 1.2)),
        ("over the femoral head, posterior", *through(head, [-0.05, 0.04, -0.03], 1.3)),
        ("around the greater trochanter (gluteus-medius-like)", *through(trochanter, [-0.05, 0.06, 0.04])),
        ("around the neck, front to back", *through(neck, [0.06, 0.01, 0.0], 1.1)),
        ("over the anterior distal femur (quadriceps-like)", *through(anterior_distal, [0.05, 0.08, 0.0], 0.8)),
        ("over the posterior condyles (gastrocnemius-like)", *through(condyles, [-0.05, 0.08, 0.0], 0.8)),
        ("around the medial condyle", *through(medial, [0.03, 0.06, -0.05])),
        ("around the lateral condyle", *through(lateral, [0.03, 0.06, 0.05])),
        ("distal shaft, oblique", *through(shaft(0.8), [0.06, 0.05, -0.04])),
        ("proximal shaft, oblique", *through(shaft(0.2), [0.06, 0.05, 0.05])),
        ("along the shaft, anterior (rectus-like)", *through(shaft(0.45), [0.03, 0.12, 0.01])),
    ]
    return cases
