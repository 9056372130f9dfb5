"""The same wrapping scene in OpenSim 4.6 (Scholz2015GeometryPath) and in wrapsim.

Used by the agreement tests and by benchmarks/bench_analytic.py.  The origin
sits on a body with a FreeJoint (its translation coordinates are set before
``initSystem()`` so that the default origin is outside the obstacle); the
obstacle is a ContactGeometry on ground; the insertion is fixed on ground.
OpenSim's contact hint is given in the obstacle's frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from wrapsim.analytic import Cylinder, Ellipsoid, Sphere, Torus


@dataclass
class Case:
    """A scene: shape, start of the origin, its velocity, insertion, hint (world)."""

    name: str
    shape: object
    euler: tuple  # OpenSim's body-fixed X-Y-Z angles of the obstacle frame
    origin: np.ndarray
    velocity: np.ndarray
    insertion: np.ndarray
    hint: np.ndarray
    steps: int = 50
    dt: float = 0.02
    extra: dict = field(default_factory=dict)

    def origin_at(self, k: int) -> np.ndarray:
        return self.origin + self.velocity * (k * self.dt)


def rotation_xyz(euler) -> np.ndarray:
    """OpenSim's ContactGeometry orientation: body-fixed X, then Y, then Z."""
    return Rotation.from_euler("XYZ", euler).as_matrix()


def cases() -> list[Case]:
    """Sphere, cylinder (rotated), ellipsoid (axis-aligned and rotated) and torus scenes of the agreement tests."""
    a = np.array
    rot = (0.3, -0.4, 0.5)
    rot_cylinder = (0.2, 0.3, -0.1)
    return [
        Case("sphere", Sphere(1.0, (0.1, -0.2, 0.05)), (0, 0, 0), a([-2.0, 0.5, 0.1]), a([0.1, -0.5, 0.2]),
             a([2.0, 0.3, -0.1]), a([0.1, 0.8, 0.05])),
        Case("cylinder", Cylinder(0.8, (0.1, -0.2, 0.0), rotation_xyz(rot_cylinder)), rot_cylinder,
             a([-2.0, 0.5, 0.3]), a([0.1, -0.4, 0.3]), a([2.0, 0.3, -0.4]), a([0.1, 1.0, 0.0])),
        Case("ellipsoid", Ellipsoid((1.0, 0.75, 0.5)), (0, 0, 0), a([-2.0, 0.5, 0.1]), a([0.1, 0.2, 0.0]),
             a([2.0, 0.3, -0.1]), a([0.0, 1.0, 0.0])),
        Case("ellipsoid_rotated", Ellipsoid((1.0, 0.75, 0.5), (0.2, 0.1, -0.1), rotation_xyz(rot)), rot,
             a([-2.0, 0.4, 0.6]), a([0.2, -0.4, -0.3]), a([1.9, 0.2, 0.3]), a([0.2, 0.9, 0.3])),
        Case("torus", Torus(1.0, 0.4), (0, 0, 0), a([1.2, -2.0, 0.2]), a([0.1, 0.3, -0.2]),
             a([1.15, 2.0, -0.1]), a([1.5, 0.0, 0.0])),
    ]


class OpenSimScene:
    """A Scholz2015GeometryPath from a FreeJoint body point over one obstacle to a ground point."""

    def __init__(self, case: Case):
        import opensim as osim

        self.osim = osim
        model = osim.Model()
        ground = model.getGround()
        body = osim.Body("carrier", 1.0, osim.Vec3(0), osim.Inertia(1))
        model.addBody(body)
        joint = osim.FreeJoint("free", ground, body)
        model.addJoint(joint)
        for k in range(3):
            joint.upd_coordinates(3 + k).setDefaultValue(float(case.origin[k]))
        shape = case.shape
        c = osim.Vec3(*map(float, shape.centre))
        e = osim.Vec3(*map(float, case.euler))
        if isinstance(shape, Sphere):
            geom = osim.ContactSphere(shape.radius, c, ground, "obstacle")
        elif isinstance(shape, Ellipsoid):
            geom = osim.ContactEllipsoid(osim.Vec3(*map(float, shape.radii)), c, e, ground, "obstacle")
        elif isinstance(shape, Torus):
            geom = osim.ContactTorus(shape.major, shape.minor, c, e, ground, "obstacle")
        elif isinstance(shape, Cylinder):
            geom = osim.ContactCylinder(shape.radius, c, e, ground, "obstacle")
        else:
            raise TypeError(type(shape))
        model.addContactGeometry(geom)
        path = osim.Scholz2015GeometryPath()
        path.setName("cable")
        model.addComponent(path)
        path.appendPathPoint(body, osim.Vec3(0))
        hint_local = shape._to_local(case.hint)
        path.appendObstacle(geom, osim.Vec3(*map(float, hint_local)))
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
