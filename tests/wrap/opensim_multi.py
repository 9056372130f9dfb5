"""A cable over two analytic obstacles in OpenSim 4.6 (Scholz2015GeometryPath) and in wrapsim.

Used by tests/wrap/test_multi_obstacle.py and benchmarks/bench_multi.py.  As in
tests/analytic/opensim_scene.py: the origin sits on a body with a FreeJoint
(its default translation is the first origin), the obstacles are
ContactGeometry on ground, met in the order they are appended (OpenSim's
CableSpan takes any number of obstacles, each with a contact hint in its own
frame), and the insertion is fixed on ground.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from wrapsim.analytic import Cylinder, Ellipsoid, Sphere, Torus


@dataclass
class TwoCase:
    """A scene: obstacles (with OpenSim's X-Y-Z angles and hints, world), origin motion, insertion."""

    name: str
    shapes: tuple
    eulers: tuple
    hints: tuple
    origin: np.ndarray
    velocity: np.ndarray
    insertion: np.ndarray
    steps: int = 50
    dt: float = 0.02

    def origin_at(self, k: int) -> np.ndarray:
        return self.origin + self.velocity * (k * self.dt)


def rotation_xyz(euler) -> np.ndarray:
    """OpenSim's ContactGeometry orientation: body-fixed X, then Y, then Z."""
    return Rotation.from_euler("XYZ", euler).as_matrix()


def two_cases() -> list[TwoCase]:
    """Two-obstacle scenes: two spheres, sphere + ellipsoid (rotated), cylinder + ellipsoid, ellipsoid + torus."""
    a = np.array
    r1, r2 = (0.3, -0.2, 0.4), (0.2, 0.3, -0.1)
    return [
        TwoCase("sphere_sphere", (Sphere(0.5, (-0.8, 0.0, 0.0)), Sphere(0.4, (0.7, 0.1, 0.05))),
                ((0, 0, 0), (0, 0, 0)), (a([-0.8, 0.6, 0.0]), a([0.7, 0.6, 0.0])),
                a([-2.0, 0.3, 0.1]), a([0.1, -0.4, 0.2]), a([2.0, 0.35, -0.1])),
        TwoCase("sphere_ellipsoid", (Sphere(0.5, (-0.9, 0.0, 0.0)),
                                     Ellipsoid((0.6, 0.4, 0.3), (0.7, -0.05, 0.0), rotation_xyz(r1))),
                ((0, 0, 0), r1), (a([-0.9, 0.6, 0.0]), a([0.7, 0.6, 0.0])),
                a([-2.2, 0.4, 0.1]), a([0.1, -0.3, 0.2]), a([2.1, 0.3, -0.1])),
        TwoCase("cylinder_ellipsoid", (Cylinder(0.4, (-0.9, 0.0, 0.0), rotation_xyz(r2)),
                                       Ellipsoid((0.5, 0.4, 0.35), (0.8, 0.0, 0.1))),
                (r2, (0, 0, 0)), (a([-0.9, 0.6, 0.0]), a([0.8, 0.6, 0.0])),
                a([-2.2, 0.3, 0.2]), a([0.1, -0.3, 0.3]), a([2.2, 0.25, -0.2])),
        TwoCase("ellipsoid_torus", (Ellipsoid((0.5, 0.4, 0.35), (-1.0, 0.0, 0.0)), Torus(0.5, 0.2, (1.0, 0.0, 0.0))),
                ((0, 0, 0), (0, 0, 0)), (a([-1.0, 0.6, 0.0]), a([1.0, 0.75, 0.0])),
                a([-2.3, 0.3, 0.1]), a([0.1, -0.2, 0.2]), a([2.3, 0.5, -0.1])),
    ]


class OpenSimTwo:
    """A Scholz2015GeometryPath from a FreeJoint body point over several obstacles to a ground point."""

    def __init__(self, case: TwoCase):
        import opensim as osim

        model = osim.Model()
        ground = model.getGround()
        body = osim.Body("carrier", 1.0, osim.Vec3(0), osim.Inertia(1))
        model.addBody(body)
        joint = osim.FreeJoint("free", ground, body)
        model.addJoint(joint)
        for k in range(3):
            joint.upd_coordinates(3 + k).setDefaultValue(float(case.origin[k]))
        geoms = []
        for n, (shape, euler) in enumerate(zip(case.shapes, case.eulers)):
            if not isinstance(shape, (Sphere, Ellipsoid, Torus, Cylinder)):
                raise TypeError(f"no OpenSim ContactGeometry for {type(shape).__name__}")
            c = osim.Vec3(*map(float, shape.centre))
            e = osim.Vec3(*map(float, euler))
            name = f"obstacle{n}"
            if isinstance(shape, Sphere):
                geom = osim.ContactSphere(shape.radius, c, ground, name)
            elif isinstance(shape, Ellipsoid):
                geom = osim.ContactEllipsoid(osim.Vec3(*map(float, shape.radii)), c, e, ground, name)
            elif isinstance(shape, Torus):
                geom = osim.ContactTorus(shape.major, shape.minor, c, e, ground, name)
            else:
                geom = osim.ContactCylinder(shape.radius, c, e, ground, name)
            model.addContactGeometry(geom)
            geoms.append(geom)
        path = osim.Scholz2015GeometryPath()
        path.setName("cable")
        model.addComponent(path)
        path.appendPathPoint(body, osim.Vec3(0))
        for shape, geom, hint in zip(case.shapes, geoms, case.hints):
            path.appendObstacle(geom, osim.Vec3(*map(float, shape._to_local(hint))))
        path.appendPathPoint(ground, osim.Vec3(*map(float, case.insertion)))
        self.state = model.initSystem()
        self.model, self.path = model, path

    def evaluate(self, origin, velocity) -> tuple[float, float]:
        """Length and lengthening speed with the origin at ``origin`` moving at ``velocity``."""
        q = self.state.updQ()
        for k in range(3):
            q.set(3 + k, float(origin[k]))
        u = self.state.updU()
        for k in range(3):
            u.set(3 + k, float(velocity[k]))
        self.model.realizeVelocity(self.state)
        return self.path.getLength(self.state), self.path.getLengtheningSpeed(self.state)
