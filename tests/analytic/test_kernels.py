"""The compiled kernels against independent computations: numpy's solver, dense sampling,
the unrolled cylinder, the result's own formulas, and settings read at call time."""

import ast
from pathlib import Path

import numpy as np
import pytest

import wrapsim
from wrapsim import defaults
from wrapsim.analytic import Cylinder, Ellipsoid, Sphere, Torus, geodesics, implicit, path, shape_from_description, \
    solver, twin, wrap_shape
from wrapsim.errors import InputError
from wrapsim.mesh.builtin import ELLIPSOID_RADII

ROOT = Path(__file__).resolve().parents[2]


def test_solve4_matches_numpy_and_flags_singular_matrices():
    rng = np.random.default_rng(7)
    for _ in range(50):
        J = rng.normal(size=(4, 4))
        b = rng.normal(size=4)
        x, ok = solver.solve4(J, b)
        assert ok
        np.testing.assert_allclose(x, np.linalg.solve(J, b), rtol=1e-10, atol=1e-12)
    J[:, 2] = 0.0  # an exactly singular column: numpy's LinAlgError case
    _, ok = solver.solve4(J, b)
    assert not ok


@pytest.mark.parametrize("shape", [Sphere(0.7), Cylinder(0.6), Ellipsoid((1.0, 0.75, 0.5)), Torus(1.0, 0.4)],
                         ids=["sphere", "cylinder", "ellipsoid", "torus"])
def test_deepest_point_matches_dense_sampling(shape):
    rng = np.random.default_rng(11)
    s = np.linspace(0.0, 1.0, 20001)
    for _ in range(40):
        o, i = rng.uniform(-2, 2, size=(2, 3))
        sd, vd = implicit.deepest(shape._kind, shape._prm, tuple(o), tuple(i))
        x = o + s[:, None] * (i - o)
        values = shape._value_local(x)
        assert 0.0 <= sd <= 1.0
        assert (vd < 0) == (values.min() < 0)  # the contact test
        if isinstance(shape, Torus):
            # the torus minimises F = (|x|^2 + R^2 - r^2)^2 - 4 R^2 (x^2 + y^2), which has the value's sign
            R, r = shape.major, shape.minor
            F = lambda p: (np.sum(p * p, axis=-1) + R * R - r * r) ** 2 - 4 * R * R * (p[..., 0] ** 2 + p[..., 1] ** 2)  # noqa: E731
            Fs = F(x)
            assert F(o + sd * (i - o)) <= Fs.min() + 1e-12 * max(1.0, np.abs(Fs).max())
        else:
            # sampled minimum within the grid's resolution (1/20000 of the segment, second order near a minimum)
            assert values.min() - 1e-6 <= vd <= values.min() + 1e-12


def test_cylinder_shot_is_a_straight_line_on_the_unrolled_cylinder():
    R = 0.6
    phi0, z0 = 0.4, -0.3
    P = (R * np.cos(phi0), R * np.sin(phi0), z0)
    alpha, beta = np.cos(0.9), np.sin(0.9)  # tangent = alpha e_phi + beta e_z
    t = (-alpha * np.sin(phi0), alpha * np.cos(phi0), beta)
    s = 2.5
    shot = geodesics.shoot(Cylinder(R), P, t, s)
    phi = phi0 + alpha * s / R  # unrolled: arc R phi and height z grow linearly
    np.testing.assert_allclose(shot.Q, (R * np.cos(phi), R * np.sin(phi), z0 + beta * s), atol=1e-14)
    np.testing.assert_allclose(shot.t_end, (-alpha * np.sin(phi), alpha * np.cos(phi), beta), atol=1e-14)
    assert (shot.j1, shot.dj1, shot.j2, shot.dj2) == (1.0, 0.0, s, 1.0)  # K = 0


def test_warm_result_directions_and_length_match_the_result_formulas():
    shape = Ellipsoid((1.0, 0.75, 0.5), (0.2, 0.1, -0.1))
    O, I = np.array([-2.0, 0.5, 0.1]), np.array([2.0, 0.3, -0.1])
    r = wrap_shape(shape, O, I, hint=(0, 1, 0))
    r = wrap_shape(shape, O + [0.0, 0.01, 0.0], I, warm_start=r)
    assert r.diagnostics["init"] == "warm"
    e_o, e_i = r.directions  # filled in by the kernel
    d_o, d_i = r.entry.xyz - r.origin, r.insertion - r.exit.xyz
    np.testing.assert_allclose(e_o, d_o / np.linalg.norm(d_o), atol=1e-15)
    np.testing.assert_allclose(e_i, d_i / np.linalg.norm(d_i), atol=1e-15)
    np.testing.assert_allclose(r.length, np.linalg.norm(d_o) + r.geodesic_length + np.linalg.norm(d_i), rtol=1e-15)
    assert np.linalg.norm(r.entry.normal) == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(r.entry.normal, shape.normal(r.entry.xyz), atol=1e-14)
    with pytest.raises(ValueError):
        r.entry.xyz[0] = 1.0  # the result's arrays are read-only


def test_integrator_step_limit_is_read_at_call_time(monkeypatch):
    shape = Ellipsoid((1.0, 0.75, 0.5))
    P = tuple(shape._project_local(np.array([0.6, 0.4, 0.2])))
    t = tuple(path.tangent(shape, P, np.array([0.3, -0.2, 1.0])))
    assert geodesics.shoot(shape, P, t, 2.0).ok
    monkeypatch.setattr(defaults, "ANALYTIC_GEODESIC_MAX_STEPS", 3)
    shot = geodesics.shoot(shape, P, t, 2.0)
    assert not shot.ok and np.isnan(shot.Q[0])
    # a solve whose every shot gives up fails with a status, not an exception
    res = wrap_shape(shape, (-2.0, 0.5, 0.1), (2.0, 0.3, -0.1), hint=(0, 1, 0))
    assert res.status.value == "newton_failed" and np.isnan(res.length)


@pytest.mark.parametrize("shape", [Sphere(0.7, (0.1, 0, 0)), Cylinder(0.6), Ellipsoid((1.0, 0.75, 0.5)),
                                   Torus(1.0, 0.4, rotation=np.eye(3)[[1, 2, 0]])],
                         ids=["sphere", "cylinder", "ellipsoid", "torus"])
def test_description_round_trip(shape):
    again = shape_from_description(shape.description)
    assert again == shape and again.key == shape.key


@pytest.mark.parametrize("bad", [None, "sphere", {"kind": "cube"}, {"kind": "sphere", "radius": -1.0},
                                 {"kind": "torus", "major": 1.0}])
def test_bad_descriptions(bad):
    with pytest.raises(InputError):
        shape_from_description(bad)


def test_builtin_surfaces_keep_a_plain_description_of_their_twin():
    surface = wrapsim.load_surface("ellipsoid")
    assert surface.analytic == {"kind": "ellipsoid", "radii": ELLIPSOID_RADII}
    assert twin(surface) == Ellipsoid(ELLIPSOID_RADII)
    assert twin(wrapsim.load_surface("sphere-162")) == Sphere(1.0)


def _imports(file: Path) -> set[str]:
    """Modules a file imports (absolute names, relative ones resolved), lazily or not."""
    package = ".".join(file.relative_to(ROOT).with_suffix("").parts[:-1])
    out = set()
    for node in ast.walk(ast.parse(file.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = package.rsplit(".", node.level - 1)[0] if node.level else ""
            mod = ".".join(x for x in (base, node.module or "") if x)
            out.add(mod)
            out |= {f"{mod}.{a.name}" for a in node.names}
    return out


def test_mesh_layer_does_not_import_analytic():
    for file in (ROOT / "wrapsim" / "mesh").glob("*.py"):
        assert not any(m.startswith("wrapsim.analytic") for m in _imports(file)), file


def test_analytic_modules_import_in_one_order():
    order = ["compiled", "implicit", "geodesics", "path", "side", "meshes", "shapes", "closed_form", "solver"]
    for k, name in enumerate(order[1:], start=1):
        file = ROOT / "wrapsim" / "analytic" / f"{name}.py"
        later = {f"wrapsim.analytic.{m}" for m in order[k:]}
        assert not (_imports(file) & later), (name, _imports(file) & later)
