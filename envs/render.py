"""Pictures of a wrapping scene for ``render_mode="rgb_array"``: the obstacle, the cable on it,
the contact points and the endpoints, as an (H, W, 3) uint8 array.

A small z-buffer rasteriser in numpy (orthographic camera, Lambert shading),
so rendering needs no plotting library and the cable is hidden exactly where
the surface is in front of it (drawn faintly there), visible where it lies on
the surface or in front of it.  The camera looks at the contact region from
outside, fixed at the first frame; the shaded obstacle is rasterised once
and kept in the cache.
"""

from __future__ import annotations

import numpy as np

from wrapsim.mesh import Surface

BACKGROUND = np.array([255, 255, 255], np.float64)
BONE = np.array([222, 205, 170], np.float64)
CABLE = np.array([214, 39, 40], np.float64)
CONTACT = np.array([31, 90, 200], np.float64)
ENDPOINT = np.array([20, 20, 20], np.float64)
#: Light direction in camera coordinates (right, up, towards the viewer).
LIGHT = np.array([0.35, 0.45, 0.82]) / np.linalg.norm([0.35, 0.45, 0.82])


def _obstacle_triangles(obstacle):
    surface = obstacle if isinstance(obstacle, Surface) else obstacle.to_mesh(3)
    return surface.vertices, surface.faces, surface.face_normals


def _unit(v: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else fallback


def _camera(V: np.ndarray, result) -> dict:
    """An orthographic camera looking at the contact region (or at the segment's middle) from outside."""
    centre = V.mean(axis=0)
    # Mostly square to the plane of O, centre and I (the cable bends around the obstacle in view),
    # tilted towards the contact region so the geodesic on the near side shows.
    plane = np.cross(result.origin - centre, result.insertion - centre)
    near = (result.entry.normal + result.exit.normal if result.in_contact
            else 0.5 * (result.origin + result.insertion) - centre)
    plane = _unit(plane, np.array([0.0, 0.0, 1.0]))
    near = _unit(near, np.array([1.0, 0.0, 0.0]))
    if plane @ near < 0:
        plane = -plane
    view = _unit(plane + 0.8 * near, near)
    world_up = np.array([0.0, 0.0, 1.0]) if abs(view[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    right = np.cross(world_up, view)
    right /= np.linalg.norm(right)
    up = np.cross(view, right)
    basis = np.stack([right, up, view])  # rows: screen x, screen y, depth (towards the viewer)
    ends = np.stack([result.origin, result.insertion]) - centre
    radius = max(1.1 * np.linalg.norm(V - centre, axis=1).max(), 1.08 * np.abs(ends @ basis[:2].T).max())
    return {"centre": centre, "basis": basis, "radius": radius}


def _project(cam: dict, size: tuple[int, int], X: np.ndarray) -> np.ndarray:
    """(k, 3) world points -> (k, 3) pixel x, pixel y (row) and depth."""
    h, w = size
    q = (X - cam["centre"]) @ cam["basis"].T
    s = 0.5 * min(h, w) / cam["radius"]
    return np.column_stack([0.5 * w + s * q[:, 0], 0.5 * h - s * q[:, 1], q[:, 2]])


def _rasterise(cam: dict, size: tuple[int, int], V, F, N) -> tuple[np.ndarray, np.ndarray]:
    """Shaded obstacle: (h, w, 3) colour and (h, w) depth buffer (-inf where empty)."""
    h, w = size
    image = np.empty((h, w, 3))
    image[:] = BACKGROUND
    depth = np.full((h, w), -np.inf)
    P = _project(cam, size, V)
    n_cam = N @ cam["basis"].T
    shade = 0.3 + 0.7 * np.clip(n_cam @ LIGHT, 0.0, 1.0)
    for f in np.flatnonzero(n_cam[:, 2] > 0.0):  # back faces are hidden behind front ones on a closed mesh
        a, b, c = P[F[f]]
        x0, x1 = int(max(np.floor(min(a[0], b[0], c[0])), 0)), int(min(np.ceil(max(a[0], b[0], c[0])), w - 1))
        y0, y1 = int(max(np.floor(min(a[1], b[1], c[1])), 0)), int(min(np.ceil(max(a[1], b[1], c[1])), h - 1))
        if x1 < x0 or y1 < y0:
            continue
        xs, ys = np.meshgrid(np.arange(x0, x1 + 1) + 0.5, np.arange(y0, y1 + 1) + 0.5)
        area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        if abs(area) < 1e-12:
            continue
        wa = ((b[0] - xs) * (c[1] - ys) - (b[1] - ys) * (c[0] - xs)) / area
        wb = ((c[0] - xs) * (a[1] - ys) - (c[1] - ys) * (a[0] - xs)) / area
        wc = 1.0 - wa - wb
        inside = (wa >= -1e-9) & (wb >= -1e-9) & (wc >= -1e-9)
        z = wa * a[2] + wb * b[2] + wc * c[2]
        region = depth[y0:y1 + 1, x0:x1 + 1]
        nearer = inside & (z > region)
        region[nearer] = z[nearer]
        image[y0:y1 + 1, x0:x1 + 1][nearer] = BONE * shade[f]
    return image, depth


def _splat(image, depth, pts: np.ndarray, radius: float, colour: np.ndarray, bias: float,
           hidden_alpha: float = 0.0) -> None:
    """Discs of ``radius`` pixels at projected points; full colour where nothing is nearer, else faint."""
    h, w = depth.shape
    r = int(np.ceil(radius))
    dy, dx = np.mgrid[-r:r + 1, -r:r + 1]
    disc = dx**2 + dy**2 <= radius**2
    dx, dy = dx[disc], dy[disc]
    X = (np.floor(pts[:, 0])[:, None] + dx).astype(int).ravel()
    Y = (np.floor(pts[:, 1])[:, None] + dy).astype(int).ravel()
    Z = np.repeat(pts[:, 2], len(dx))
    ok = (X >= 0) & (X < w) & (Y >= 0) & (Y < h)
    X, Y, Z = X[ok], Y[ok], Z[ok]
    visible = Z >= depth[Y, X] - bias
    image[Y[visible], X[visible]] = colour
    if hidden_alpha > 0:
        hy, hx = Y[~visible], X[~visible]
        image[hy, hx] = (1 - hidden_alpha) * image[hy, hx] + hidden_alpha * colour


def _dense(P: np.ndarray, spacing: float = 0.5) -> np.ndarray:
    """Points along the projected polyline every ``spacing`` pixels."""
    out = [P[:1]]
    for a, b in zip(P[:-1], P[1:]):
        n = max(int(np.ceil(np.hypot(*(b[:2] - a[:2])) / spacing)), 1)
        s = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.append(a + s * (b - a))
    return np.vstack(out)


def render_scene(cache: dict | None, obstacle, result, size: tuple[int, int] = (480, 480)):
    """Draw ``result`` over ``obstacle``; returns (cache, image), image (h, w, 3) uint8.

    The camera and the shaded obstacle are computed at the first call and
    kept in ``cache``; later calls only draw the cable, its contact points
    and its endpoints.
    """
    if cache is None:
        V, F, N = _obstacle_triangles(obstacle)
        cam = _camera(V, result)
        image, depth = _rasterise(cam, size, V, F, N)
        cache = {"camera": cam, "image": image, "depth": depth, "size": size}
    cam, size = cache["camera"], cache["size"]
    image, depth = cache["image"].copy(), cache["depth"]
    bias = 0.02 * cam["radius"]  # the geodesic lies on the faces: it must not hide behind its own surface
    line = _dense(_project(cam, size, result.path_points(obstacle, 48)))
    _splat(image, depth, line, 2.0, CABLE, bias, hidden_alpha=0.35)
    if result.in_contact:
        contacts = np.stack([p for s in result.segments for p in (s.entry.xyz, s.exit.xyz)])
        _splat(image, depth, _project(cam, size, contacts), 5.5, CONTACT, bias, hidden_alpha=0.35)
    _splat(image, depth, _project(cam, size, np.stack([result.origin, result.insertion])), 4.5, ENDPOINT,
           np.inf)
    return cache, np.clip(image, 0, 255).astype(np.uint8)
