"""The knee scene of the several-mesh tests and of benchmarks/bench_multiwatch.py: the shipped femur
and tibia, the tibia 1 cm below the femur's condyles (or upside down 1 cm above the femoral head),
and cables near the joint whose segment O-I crosses a bone."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import wrapsim

MESH_DIR = Path(__file__).resolve().parents[1] / "data" / "meshes"


def knee_bones(scene: str = "below") -> tuple[wrapsim.Surface, wrapsim.Surface]:
    """(femur, tibia): the tibia 1 cm below the condyles, or (``"above"``) turned upside down 1 cm above
    the femoral head."""
    femur = wrapsim.load_surface(MESH_DIR / "femur_r.vtp")
    tibia = wrapsim.load_surface(MESH_DIR / "tibia_r.vtp")
    V = tibia.vertices.copy()
    if scene == "above":
        V[:, 1] *= -1.0  # turned upside down: half a turn about z (a rotation: the faces stay outward)
        V[:, 0] *= -1.0
        gap = femur.vertices[:, 1].max() - V[:, 1].min() + 0.01
    else:
        gap = femur.vertices[:, 1].min() - V[:, 1].max() - 0.01
    shift = np.array([0.0, gap, 0.0]) + (femur.vertices.mean(0) - V.mean(0)) * [1.0, 0.0, 1.0]
    return femur, wrapsim.Surface(V + shift, tibia.faces, name=f"tibia_{scene}")


def near(surface: wrapsim.Surface, rng: np.random.Generator, k: int) -> np.ndarray:
    """k points 0.5-4 cm off random surface points along their face normals."""
    f = rng.integers(len(surface.faces), size=k)
    b = rng.dirichlet([1.0, 1.0, 1.0], size=k)
    X = np.einsum("kj,kjc->kc", b, surface.vertices[surface.faces[f]])
    return X + surface.measures.face_normals[f] * rng.uniform(0.005, 0.04, size=(k, 1))


def knee_cables(femur, tibia, n: int, seed: int, scene: str = "below", clearance: float = 0.003) -> list:
    """n cables (O, I) within 15 cm of the joint, both endpoints at least ``clearance`` off both bones,
    whose segment O-I crosses a bone (seeded)."""
    rng = np.random.default_rng(seed)
    out = []
    joint = femur.vertices[:, 1].max() if scene == "above" else femur.vertices[:, 1].min()
    sign = -1.0 if scene == "above" else 1.0
    for O, I in zip(near(femur, rng, 4000), near(tibia, rng, 4000)):
        if sign * (O[1] - joint) > 0.15 or sign * (I[1] - joint) < -0.15:
            continue  # keep to the joint
        if min(s.signed_distance(x) for s in (femur, tibia) for x in (O, I)) < clearance:
            continue
        if femur.locator.segment_hit_face(O, I) >= 0 or tibia.locator.segment_hit_face(O, I) >= 0:
            out.append((O, I))
        if len(out) == n:
            break
    return out
