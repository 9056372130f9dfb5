"""Pictures of a wrapping scene (matplotlib, the ``plot`` extra): the obstacle, the path,
the contact points, as an (H, W, 3) uint8 array for ``render_mode="rgb_array"``."""

from __future__ import annotations

import numpy as np


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError as err:  # pragma: no cover - depends on the installation
        raise ImportError("rendering needs matplotlib: pip install 'wrapsim[plot]'") from err
    return plt


def _obstacle_triangles(obstacle):
    from ..mesh.surface import Surface

    surface = obstacle if isinstance(obstacle, Surface) else obstacle.to_mesh(2)
    return surface.vertices, surface.faces, surface.face_normals


def render_scene(cache: dict | None, obstacle, result, size: tuple[int, int] = (480, 480)):
    """Draw ``result`` over ``obstacle``; returns (cache, image).

    The figure and the shaded obstacle are built once and kept in ``cache``;
    later calls only move the path and the contact points.
    """
    plt = _pyplot()
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    if cache is None:
        V, F, N = _obstacle_triangles(obstacle)
        fig = plt.figure(figsize=(size[1] / 100, size[0] / 100), dpi=100)
        ax = fig.add_subplot(projection="3d")
        light = np.array([0.4, -0.3, 0.85]) / np.linalg.norm([0.4, -0.3, 0.85])
        shade = 0.35 + 0.6 * np.clip(N @ light, 0, 1)
        colours = np.stack([0.85 * shade, 0.8 * shade, 0.7 * shade, np.full(len(F), 1.0)], axis=1)
        ax.add_collection3d(Poly3DCollection(V[F], facecolors=colours, edgecolors="none"))
        centre = V.mean(axis=0)
        radius = max(1.6 * np.linalg.norm(V - centre, axis=1).max(),
                     1.1 * max(np.linalg.norm(result.origin - centre), np.linalg.norm(result.insertion - centre)))
        for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
            setter(c - radius, c + radius)
        ax.set_box_aspect((1, 1, 1))
        ax.set_axis_off()
        path, = ax.plot([], [], [], color="tab:red", linewidth=2.5)
        points, = ax.plot([], [], [], "o", color="tab:blue", markersize=6)
        ends, = ax.plot([], [], [], "s", color="black", markersize=5)
        cache = {"figure": fig, "path": path, "points": points, "ends": ends}
    pts = result.path_points(obstacle, 24)
    cache["path"].set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
    if result.in_contact:
        c = np.stack([result.entry.xyz, result.exit.xyz])
        cache["points"].set_data_3d(c[:, 0], c[:, 1], c[:, 2])
    else:
        cache["points"].set_data_3d([], [], [])
    e = np.stack([result.origin, result.insertion])
    cache["ends"].set_data_3d(e[:, 0], e[:, 1], e[:, 2])
    fig = cache["figure"]
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy()
    return cache, image
