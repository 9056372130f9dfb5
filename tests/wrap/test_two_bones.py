"""A cable over two bones at a joint: the femur and the tibia as shipped, the tibia placed 1 cm below
the femur's condyles.  Cold solves over both meshes must be valid and as short as the independent
Steiner bound over the two meshes together allows (issue 9: several contacts on several obstacles)."""

from __future__ import annotations

import numpy as np
import pytest

import wrapsim
from conftest import bone_path
from invariants import SteinerBound, shortest_allowance, violations

#: Cables whose cold solve used to fail (Newton, or O-I judged inside) or exceed the bound by 0.8-8.7 %
#: before the global stage ran over both meshes together.
HARD = [
    ([0.05283799065370945, -0.3599633045389254, -0.024543171738019655],
     [-0.04732037472714395, -0.5495339406685462, 0.014852756725984325]),
    ([0.029516052890299762, -0.41731456433469566, -0.04170558555188359],
     [-0.0185248223482576, -0.49298765100061026, 0.04039200026157106]),
    ([-0.010377621845201874, -0.3726956314757881, -0.018911766055825223],
     [0.00506686201743683, -0.42293575619240137, 0.005614277081591141]),
    ([-0.005008346740962832, -0.3800832592395564, -0.02090457344063957],
     [-0.017160018123273155, -0.5028870844018841, -0.030778481756222713]),
    ([0.054529641499880224, -0.3583678335120204, -0.006117522211574905],
     [-0.06672049020060347, -0.4547795558874302, 0.018235131966020213]),
    ([-0.016030983416587256, -0.3616168702059364, -0.001712296820343625],
     [0.05086072939907878, -0.5015467663351229, 0.057455815224578724]),
]


@pytest.fixture(scope="module")
def knee():
    femur = wrapsim.load_surface(bone_path("femur_r"))
    tibia = wrapsim.load_surface(bone_path("tibia_r"))
    gap = femur.vertices[:, 1].min() - tibia.vertices[:, 1].max() - 0.01
    shift = np.array([0.0, gap, 0.0]) + (femur.vertices.mean(0) - tibia.vertices.mean(0)) * [1.0, 0.0, 1.0]
    tibia = wrapsim.Surface(tibia.vertices + shift, tibia.faces, name="tibia_below")
    V = np.vstack([femur.vertices, tibia.vertices])
    F = np.vstack([femur.faces, tibia.faces + len(femur.vertices)])
    return femur, tibia, SteinerBound(wrapsim.Surface(V, F, name="both"))


def _near(surface, rng, k):
    """k points 0.5-4 cm off random surface points along their face normals."""
    f = rng.integers(len(surface.faces), size=k)
    b = rng.dirichlet([1.0, 1.0, 1.0], size=k)
    X = np.einsum("kj,kjc->kc", b, surface.vertices[surface.faces[f]])
    return X + surface.measures.face_normals[f] * rng.uniform(0.005, 0.04, size=(k, 1))


def _cases(femur, tibia, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    top = femur.vertices[:, 1].min()
    for O, I in zip(_near(femur, rng, 4000), _near(tibia, rng, 4000)):
        if O[1] > top + 0.15 or I[1] < top - 0.15:
            continue  # keep to the knee
        if min(s.signed_distance(x) for s in (femur, tibia) for x in (O, I)) < 0.003:
            continue
        if femur.locator.segment_hit_face(O, I) >= 0 or tibia.locator.segment_hit_face(O, I) >= 0:
            out.append((O, I))
        if len(out) == n:
            break
    return out


def test_cold_solves_over_two_bones_are_valid_and_shortest(knee):
    femur, tibia, bound = knee
    cases = [(np.array(O), np.array(I)) for O, I in HARD] + _cases(femur, tibia, 20, seed=5)
    bad = []
    for O, I in cases:
        r = wrapsim.wrap([femur, tibia], O, I)
        if not r.status.ok:
            bad.append(f"{r.status.value}: {r.failure}")
            continue
        assert violations(r, [femur, tibia]) == []
        assert r.length >= np.linalg.norm(I - O)
        b = bound(O, I).length
        if r.length > shortest_allowance(r, b):
            bad.append(f"L {r.length:.5f} vs bound {b:.5f} ({(r.length / b - 1) * 100:+.2f} %)")
    assert not bad, f"{len(bad)} of {len(cases)} cold solves over two bones: " + "; ".join(bad[:4])


def test_the_two_bone_graph_is_built_once(knee):
    from wrapsim.wrap.cache import union_graph_of

    femur, tibia, _ = knee
    graph, offsets = union_graph_of([femur, tibia])
    assert union_graph_of([femur, tibia])[0] is graph and offsets == (0, len(femur.faces))
    assert union_graph_of([tibia, femur])[1] == (0, len(tibia.faces))  # another order: another graph
