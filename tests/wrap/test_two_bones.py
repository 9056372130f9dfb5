"""A cable over two bones at a joint: the femur and the tibia as shipped, the tibia placed 1 cm below
the femur's condyles.  Cold solves over both meshes must be valid and as short as the independent
Steiner bound over the two meshes together allows (issue 9: several contacts on several obstacles)."""

from __future__ import annotations

import numpy as np
import pytest

import wrapsim
from invariants import SteinerBound, lipschitz_violations, shortest_allowance, violations
from knee_scene import knee_bones, knee_cables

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
    femur, tibia = knee_bones("below")
    V = np.vstack([femur.vertices, tibia.vertices])
    F = np.vstack([femur.faces, tibia.faces + len(femur.vertices)])
    return femur, tibia, SteinerBound(wrapsim.Surface(V, F, name="both"))


def test_cold_solves_over_two_bones_are_valid_and_shortest(knee):
    femur, tibia, bound = knee
    cases = [(np.array(O), np.array(I)) for O, I in HARD] + knee_cables(femur, tibia, 20, seed=5)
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


#: Warm motions (cable O, I; the moving endpoint; its unit direction, 12 steps of 5 mm) over the two
#: bones whose lengths jumped (Lipschitz violations) and left the Steiner allowance on main at
#: 61536db, when the per-step watch ran on one mesh only (benchmarks/bench_multiwatch.py, seeds 5, 6).
MOTIONS = [
    ([-0.014996989555395674, -0.37482144527212025, -0.029616137509521585],
     [0.04483477978585323, -0.4582838054274125, 0.01380278399143812],
     "origin", [0.5637012993277409, 0.8134083356561946, 0.14355390841504742]),
    ([0.04646887747393978, -0.39963719960511956, -0.04829516356452074],
     [-0.04499982215308281, -0.47653480724708414, 0.022370117281166512],
     "origin", [-0.2943503779243128, 0.8955791903303657, 0.3336102049743399]),
    ([0.04730350228414648, -0.4207866687205083, -0.040797920620009434],
     [-0.04198627289130501, -0.4774195315870039, 0.03612552743065724],
     "origin", [-0.7764494486766069, -0.3730807081658374, 0.5078750228592368]),
    ([0.044931724169917836, -0.38568790232823275, -0.027403510534931667],
     [-0.013757611582976916, -0.5666209441548982, 0.03355296950451035],
     "insertion", [-0.45485385665143524, 0.7231133673089627, -0.5198221110230006]),
    ([0.024912790272861453, -0.3330408391445341, 0.040846924966826015],
     [-0.005624757400391183, -0.49595688765975293, -0.016154420442120614],
     "insertion", [-0.7490340102012819, 0.5672062784179227, -0.3423814967037148]),
    ([0.05005930706339082, -0.3879667762841823, -0.0029902790940752643],
     [-0.03120968358067017, -0.4299269732221256, -0.0338756541438503],
     "insertion", [-0.1541653243805077, 0.5089083613922412, 0.8469033784698919]),
]


@pytest.fixture(scope="module")
def knee_motions(knee):
    """Each motion of MOTIONS run warm-started over [femur, tibia]: (endpoint, results, first included)."""
    femur, tibia, _ = knee
    out = []
    for O, I, moving, direction in MOTIONS:
        O, I, d = np.array(O), np.array(I), np.array(direction)
        results = [wrapsim.wrap([femur, tibia], O, I)]
        assert results[0].status.ok and results[0].segments
        for _ in range(12):
            if moving == "origin":
                O = O + 0.005 * d
            else:
                I = I + 0.005 * d
            results.append(wrapsim.wrap([femur, tibia], O, I, warm_start=results[-1]))
        out.append((moving, results))
    return out


@pytest.mark.parametrize("moving", ["origin", "insertion"])
def test_warm_motions_over_two_bones_are_lipschitz(knee_motions, moving):
    """A shortest path's length is 1-Lipschitz in each endpoint: no warm step over the two bones
    changes it by more than the endpoint moved (plus the checker's slack), and none fails."""
    runs = [results for m, results in knee_motions if m == moving]
    assert runs
    for results in runs:
        assert all(r.status.ok for r in results), [r.failure for r in results if not r.status.ok]
        jumps = lipschitz_violations(results)
        assert not jumps, [f"step {j.step}: dL {j.dL * 1e3:+.2f} mm in {j.bound * 1e3:.1f} mm" for j in jumps]


def test_warm_motions_over_two_bones_are_valid_and_shortest(knee, knee_motions):
    """Every warm step over the two bones is a possible cable and as short as the Steiner bound
    over both meshes allows (it used to keep a followed branch up to several % longer)."""
    femur, tibia, bound = knee
    over = []
    for _, results in knee_motions:
        for r in results[1:]:
            assert violations(r, [femur, tibia]) == []
            b = bound(r.origin, r.insertion).length
            if r.length > shortest_allowance(r, b):
                over.append(f"L {r.length:.5f} vs bound {b:.5f} ({(r.length / b - 1) * 100:+.2f} %)")
    assert not over, f"{len(over)} warm steps over the allowance: " + "; ".join(over[:4])
