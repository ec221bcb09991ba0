"""3D pictures of a scene: obstacles, paths, start and goal, and current arrows (matplotlib)."""

from __future__ import annotations

import uuid
from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from auvbench.envs.obstacles import Cuboid, Sphere, UShape  # noqa: E402
from auvbench.envs.tasks import Scene, Task  # noqa: E402

#: Colours of paths by label, so every figure shows a planner in the same colour.
PATH_COLOURS = {"APF": "tab:red", "MPF-VS": "tab:blue", "PPO": "tab:green", "AUV": "tab:blue"}


def _box_faces(box: Cuboid) -> list[np.ndarray]:
    h = np.asarray(box.half_extents)
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)
    corners = np.asarray(box.center) + (signs * h) @ np.asarray(box.rotation).T
    quads = [
        [0, 1, 3, 2],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 3, 7, 5],
    ]
    return [corners[q] for q in quads]


def draw_scene(
    ax: plt.Axes,
    task: Task,
    scene: Scene,
    paths: Mapping[str, np.ndarray],
    t: float = 0.0,
    arrows: bool = True,
) -> None:
    """Draw ``scene`` and ``paths`` (label -> (T, 3) positions) on a 3D axis (depth down).

    :param ax: a ``projection="3d"`` axis.
    :param task: the task (for the domain box).
    :param scene: the episode's scene.
    :param paths: trajectories by label.
    :param t: time at which the current arrows are drawn, s.
    :param arrows: draw the current at the start depth.
    """
    u, v = np.mgrid[0 : 2 * np.pi : 20j, 0 : np.pi : 12j]
    for ob in scene.obstacles:
        if isinstance(ob, Sphere):
            c, r = np.asarray(ob.center), ob.radius
            ax.plot_surface(
                c[0] + r * np.cos(u) * np.sin(v),
                c[1] + r * np.sin(u) * np.sin(v),
                c[2] + r * np.cos(v),
                color="grey",
                alpha=0.35,
                linewidth=0,
            )
        else:
            boxes = ob.walls if isinstance(ob, UShape) else (ob,)
            faces = [f for b in boxes for f in _box_faces(b)]
            ax.add_collection3d(
                Poly3DCollection(faces, facecolor="grey", edgecolor="k", alpha=0.25, lw=0.3)
            )
    pts = [np.asarray(p) for p in paths.values() if len(p)]
    allp = np.concatenate(pts + [np.array([scene.start, scene.goal])])
    lo, hi = allp.min(0) - 2.0, allp.max(0) + 2.0
    if arrows:
        # The current is horizontal and depth-independent: draw it on the start depth's plane,
        # on a fine grid (the paper's jet is only ~4 m wide), where it is not negligible.
        gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], 25), np.linspace(lo[1], hi[1], 25))
        grid = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, scene.start[2])], 1)
        cur = scene.current.velocity(grid, t)
        keep = np.linalg.norm(cur, axis=1) > 0.05
        if keep.any():
            g, c = grid[keep], cur[keep] * 1.5  # 1.5 m of arrow per m/s
            ax.quiver(g[:, 0], g[:, 1], g[:, 2], c[:, 0], c[:, 1], c[:, 2],
                      color="tab:cyan", alpha=0.7, linewidth=0.7, arrow_length_ratio=0.3,
                      label=f"current at t={t:.0f} s")  # fmt: skip
    for label, p in paths.items():
        p = np.asarray(p)
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=PATH_COLOURS.get(label), lw=1.5, label=label)
    ax.scatter(*scene.start, color="k", marker="o", s=30, label="start")
    ax.scatter(*scene.goal, color="gold", edgecolor="k", marker="*", s=120, label="goal")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(hi[2], lo[2])  # depth increases downwards
    ax.set_xlabel("x north (m)")
    ax.set_ylabel("y east (m)")
    ax.set_zlabel("z depth (m)")
    ax.legend(loc="upper left", fontsize=7)


def plot_paths(
    task: Task,
    scene: Scene,
    paths: Mapping[str, np.ndarray],
    out: str | Path | None = None,
    title: str | None = None,
    t: float = 0.0,
) -> plt.Figure:
    """A figure of ``paths`` in ``scene``; saved atomically to ``out`` if given."""
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    draw_scene(ax, task, scene, paths, t=t)
    ax.set_title(title or task.name)
    ax.view_init(elev=25, azim=-60)
    fig.tight_layout()
    if out is not None:
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        # a name of this call's own: two processes drawing the same figure never share it
        tmp = out.with_name(f".{out.stem}.{uuid.uuid4().hex}.tmp{out.suffix}")
        fig.savefig(tmp, dpi=110)
        tmp.replace(out)
    return fig


def render_rgb(task: Task, scene: Scene, paths: Mapping[str, np.ndarray], t: float) -> np.ndarray:
    """The scene as an (H, W, 3) uint8 image."""
    fig = plot_paths(task, scene, paths, t=t)
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return img
